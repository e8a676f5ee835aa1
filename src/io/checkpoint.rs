//! The restart checkpoint: everything needed to go on bit for bit, in one
//! HDF5 file written atomically (temporary file, fsync, rename, fsync of the
//! directory), and read back with every field checked.
//!
//! Layout, units and the schema-version policy: `docs/checkpoint.md`.

use super::h5::{
    brief, check_schema, create, get_attr, get_rows, get_str_attr, get_text, group, open, put_attr,
    put_data, put_str_attr, put_text,
};
use super::out_path::{self, Existing};
use super::{seal, IoError, IoErrorKind};
use crate::config::Config;
use crate::math::{Real, Vec3};
use crate::particles::Particles;
use crate::state::{
    DischargeState, History, PackStats, Pcg64Words, RankLayout, RankSlab, Settling, State,
};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Value of the root attribute `schema` of a checkpoint.
pub const SCHEMA: &str = "silo-checkpoint";

/// The checkpoint layout version this code writes. Raised on any change a
/// reader of the previous version would misread.
pub const SCHEMA_VERSION: u32 = 3;

/// The versions this code reads: 1 stored the recirculation as YAML text
/// under /rng/state; it reads into the same [`DischargeState`]. 3 added
/// `/settling` (a pack still settling), which a version-2 reader would
/// take for a settled bed; without it the layouts of 2 and 3 are the same.
pub const READ_VERSIONS: [u32; 3] = [1, 2, 3];

/// Everything a run needs to continue bit for bit, as plain data.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    /// The full input, as YAML text (`Config::to_yaml`), stored verbatim.
    pub config_yaml: String,
    /// Particles, open-contact springs, neighbour reference positions,
    /// time, step and rebuild count.
    pub state: State,
    /// Time step the state was integrated with, s: the input's `time.dt`
    /// (a checkpoint where they differ is refused; see `restart`).
    pub dt: Real,
    /// The recirculation, once a run has one.
    pub discharge: Option<DischargeState>,
    /// How the bed was packed, when this checkpoint comes from `silo pack`.
    pub pack_stats: Option<PackStats>,
    /// Each rank's layout, when a run on ranks in the list order wrote it.
    pub layout: Option<RankLayout>,
    /// Where a pack stands when it has not come to rest yet (`silo pack`
    /// keeps it on a signal, at its wall-clock interval and at
    /// `packing.max_time`): the state is then at the packing step, in the
    /// packing walls, and only `silo pack --resume` takes it.
    pub settling: Option<Settling>,
}

impl Checkpoint {
    /// A checkpoint of `state` with no recirculation or packing record.
    pub fn new(config_yaml: String, state: State, dt: Real) -> Self {
        Checkpoint {
            config_yaml,
            state,
            dt,
            discharge: None,
            pack_stats: None,
            layout: None,
            settling: None,
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.state.particles.len()
    }

    pub fn is_empty(&self) -> bool {
        self.state.particles.is_empty()
    }
}

/// `<path>.tmp`, next to `path` (same directory, so the rename is atomic).
pub(crate) fn tmp_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".tmp");
    PathBuf::from(s)
}

/// Whether a checkpoint can be written to `path`, found out before the work
/// that makes it (`silo pack -o .` failed only after the whole pack): not a
/// folder, and its `.tmp` file can be created in the folder (and is removed).
pub fn check_writable(path: &Path) -> Result<(), String> {
    if path.is_dir() {
        return Err(format!(
            "{}: is a folder; give the checkpoint's file name",
            path.display()
        ));
    }
    out_path::utf8(path, "output")?;
    if out_path::check_output(path)? == Existing::Regular && !is_checkpoint(path) {
        return Err(format!(
            "{}: exists and is not a silo checkpoint; silo replaces only its own checkpoints: remove it or give another path",
            path.display()
        ));
    }
    let tmp = tmp_path(path);
    match out_path::check_output(&tmp)? {
        Existing::Nothing => {
            out_path::fresh_file(&tmp)
                .map_err(|e| format!("{}: cannot be written: {e}", path.display()))?;
            let _ = std::fs::remove_file(&tmp);
        }
        Existing::Regular => {
            out_path::open_output(&tmp, std::fs::OpenOptions::new().append(true))
                .map_err(|e| format!("{}: cannot be written: {e}", path.display()))?;
        }
    }
    Ok(())
}

/// Whether `path` is an HDF5 file with silo's checkpoint schema (any
/// version): one silo may replace.
fn is_checkpoint(path: &Path) -> bool {
    hdf5::silence_errors(true);
    hdf5::File::open(path)
        .ok()
        .and_then(|f| get_str_attr(&f, "schema").ok())
        .is_some_and(|s| s == SCHEMA)
}

/// Write `ck` to `path` atomically: the data goes to `<path>.tmp`, which is
/// closed, sealed (length and CRC-32 in the user block) and fsynced, then renamed over `path`, then the directory is
/// fsynced. Until the rename the previous file under `path` is untouched;
/// a crash leaves at most a stale `<path>.tmp`, which the next write
/// replaces. An inconsistent checkpoint is refused before anything is
/// written.
pub fn write_checkpoint(path: impl AsRef<Path>, ck: &Checkpoint) -> Result<(), IoError> {
    let path = path.as_ref();
    validate(ck).map_err(|m| {
        IoError::new(
            path,
            IoErrorKind::Invalid,
            format!("refusing to write an inconsistent checkpoint: {m}"),
        )
    })?;
    let fail = |m: String| IoError::new(path, IoErrorKind::Write, m);
    let tmp = tmp_path(path);
    // The final name must be a regular file or nothing (the rename would
    // replace a device or a link with the checkpoint).
    out_path::check_output(path).map_err(fail)?;
    // Create the file through the OS first, new and without following a
    // link at its name: its error ("No such file or directory", "Not a
    // directory", ...) is clearer than HDF5's.
    out_path::fresh_file(&tmp).map_err(fail)?;
    let result = (|| {
        hdf5::silence_errors(true);
        write_h5(&tmp, ck).map_err(|e| format!("cannot write {}: {}", tmp.display(), brief(&e)))?;
        seal::seal(&tmp).map_err(|e| format!("cannot seal {}: {e}", tmp.display()))?;
        // HDF5 1.10 can lose a failed write at close and report success (a
        // full disk left holes of zeros in a sealed checkpoint): read the
        // file back from the disk and compare before it replaces anything.
        read_back(&tmp, ck).map_err(|e| {
            format!(
                "{} did not reach the disk intact (is it full?): {e}",
                tmp.display()
            )
        })?;
        std::fs::File::open(&tmp)
            .and_then(|f| f.sync_all())
            .map_err(|e| format!("cannot sync {}: {e}", tmp.display()))?;
        std::fs::rename(&tmp, path)
            .map_err(|e| format!("cannot rename {} to it: {e}", tmp.display()))?;
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        std::fs::File::open(dir)
            .and_then(|d| d.sync_all())
            .map_err(|e| format!("written, but cannot sync directory {}: {e}", dir.display()))
    })();
    if result.is_err() {
        // Best effort: a stale temporary file is harmless, but untidy.
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(fail)
}

/// Read a just-written checkpoint back and compare it with what was
/// written, value for value.
fn read_back(tmp: &Path, ck: &Checkpoint) -> Result<(), String> {
    let back = read_checkpoint(tmp).map_err(|e| e.message)?;
    if back == *ck {
        Ok(())
    } else {
        Err("what reads back differs from what was written".into())
    }
}

/// Recompute the seal (length and CRC-32) of a checkpoint after a
/// deliberate edit with another HDF5 tool (h5py in `r+` mode, for
/// example); `read_checkpoint` refuses an edited file until then. The
/// contents are not checked here: read the file afterwards.
pub fn reseal(path: impl AsRef<Path>) -> Result<(), IoError> {
    let path = path.as_ref();
    let fail = |m: String| IoError::new(path, IoErrorKind::Write, m);
    match seal::check(path) {
        Ok(seal::Seal::Absent) => {
            return Err(IoError::new(
                path,
                IoErrorKind::Foreign,
                "has no silo seal to renew (not written by write_checkpoint)",
            ))
        }
        Ok(seal::Seal::Intact) | Err(_) => {}
    }
    seal::seal(path).map_err(|e| fail(format!("cannot seal: {e}")))?;
    std::fs::File::open(path)
        .and_then(|f| f.sync_all())
        .map_err(|e| fail(format!("cannot sync: {e}")))
}

fn flat(v: &[Vec3]) -> Vec<f64> {
    v.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
}

fn vecs(v: &[f64]) -> Vec<Vec3> {
    v.chunks_exact(3)
        .map(|c| Vec3::new(c[0], c[1], c[2]))
        .collect()
}

fn write_h5(tmp: &Path, ck: &Checkpoint) -> hdf5::Result<()> {
    let file = create(tmp)?;
    {
        let s = &ck.state;
        let p = &s.particles;
        let n = p.len();
        put_str_attr(&file, "schema", SCHEMA)?;
        put_attr(&file, "schema_version", &SCHEMA_VERSION)?;
        put_str_attr(&file, "code_version", env!("CARGO_PKG_VERSION"))?;
        put_attr(&file, "time", &s.time)?;
        put_attr(&file, "step", &s.step)?;
        put_attr(&file, "dt", &ck.dt)?;
        put_attr(&file, "rebuilds", &s.rebuilds)?;
        put_text(&file, "input_yaml", &ck.config_yaml, "1")?;

        let g = file.create_group("particles")?;
        put_data(&g, "id", &p.id, &[n], "1")?;
        put_data(&g, "position", &flat(&p.pos), &[n, 3], "m")?;
        put_data(&g, "velocity", &flat(&p.vel), &[n, 3], "m/s")?;
        put_data(&g, "angular_velocity", &flat(&p.omega), &[n, 3], "rad/s")?;
        put_data(&g, "force", &flat(&p.force), &[n, 3], "N")?;
        put_data(&g, "torque", &flat(&p.torque), &[n, 3], "N m")?;
        put_data(&g, "passes", &p.passes, &[n], "1")?;
        put_data(&g, "reference_position", &flat(&s.ref_pos), &[n, 3], "m")?;

        let g = file.create_group("contacts")?;
        let h = &s.history;
        let ids: Vec<u32> = h.pairs.iter().flat_map(|e| [e.0, e.1]).collect();
        let spring: Vec<Vec3> = h.pairs.iter().map(|e| e.2).collect();
        put_data(&g, "pair_ids", &ids, &[h.pairs.len(), 2], "1")?;
        put_data(&g, "pair_spring", &flat(&spring), &[h.pairs.len(), 3], "m")?;
        let ids: Vec<u32> = h.walls.iter().flat_map(|e| [e.0, e.1]).collect();
        let spring: Vec<Vec3> = h.walls.iter().map(|e| e.2).collect();
        put_data(&g, "wall_ids", &ids, &[h.walls.len(), 2], "1")?;
        put_data(&g, "wall_spring", &flat(&spring), &[h.walls.len(), 3], "m")?;

        if let Some(d) = &ck.discharge {
            let g = file.create_group("discharge")?;
            put_attr(&g, "period", &d.period)?;
            put_attr(&g, "next_removal_time", &d.next_due)?;
            put_attr(&g, "removed", &d.removed)?;
            put_attr(&g, "inserted", &d.inserted)?;
            put_str_attr(
                &g,
                "units",
                "period: s, next_removal_time: s, removed: 1, inserted: 1",
            )?;
            put_data(&g, "queue", &d.queue, &[d.queue.len()], "1")?;
            let words = pcg_words(&d.rng);
            let rng = put_data(&g, "pcg64", &words, &[4], "1")?;
            put_str_attr(&rng, "words", PCG_WORDS)?;
        }

        if let Some(ps) = &ck.pack_stats {
            let g = file.create_group("pack")?;
            for (name, value, _) in pack_fields(ps) {
                put_attr(&g, name, &value)?;
            }
            put_attr(&g, "steps", &ps.steps)?;
            put_str_attr(&g, "units", &pack_units())?;
        }

        if let Some(l) = &ck.layout {
            write_layout(&file, l)?;
        }

        if let Some(st) = &ck.settling {
            let g = file.create_group("settling")?;
            put_attr(&g, "top", &st.top)?;
            if let Some(t) = st.rest_since {
                put_attr(&g, "rest_since", &t)?;
            }
            put_attr(&g, "wall_time", &st.wall_time)?;
            put_str_attr(&g, "units", "top: m, rest_since: s, wall_time: s")?;
        }
    }
    file.flush()?;
    file.close()
}

/// The `/ranks` group: each rank's entries one after the other.
fn write_layout(file: &hdf5::File, l: &RankLayout) -> hdf5::Result<()> {
    let g = file.create_group("ranks")?;
    let k = l.ranks.len();
    put_attr(&g, "axis", &l.axis)?;
    put_attr(&g, "halo", &l.halo)?;
    put_attr(&g, "margin", &l.margin)?;
    put_str_attr(&g, "units", "halo: m, margin: m")?;
    put_data(&g, "bounds", &l.bounds, &[l.bounds.len()], "m")?;
    let per = |f: &dyn Fn(&RankSlab) -> u64| l.ranks.iter().map(f).collect::<Vec<u64>>();
    put_data(&g, "entries", &per(&|r| r.ids.len() as u64), &[k], "1")?;
    put_data(
        &g,
        "first_owned",
        &per(&|r| r.owned.start as u64),
        &[k],
        "1",
    )?;
    put_data(&g, "owned", &per(&|r| r.owned.len() as u64), &[k], "1")?;
    put_data(&g, "rebuilds", &per(&|r| r.rebuilds), &[k], "1")?;
    let ids: Vec<u32> = l.ranks.iter().flat_map(|r| r.ids.iter().copied()).collect();
    let refs: Vec<Vec3> = l
        .ranks
        .iter()
        .flat_map(|r| r.ref_pos.iter().copied())
        .collect();
    let split: Vec<Vec3> = l
        .ranks
        .iter()
        .flat_map(|r| r.split_pos.iter().copied())
        .collect();
    put_data(&g, "id", &ids, &[ids.len()], "1")?;
    put_data(
        &g,
        "reference_position",
        &flat(&refs),
        &[refs.len(), 3],
        "m",
    )?;
    put_data(&g, "split_position", &flat(&split), &[split.len(), 3], "m")?;
    Ok(())
}

/// The `/ranks` group, when there is one; its counts must add up.
fn read_layout(file: &hdf5::File) -> Result<Option<RankLayout>, String> {
    if !file.link_exists("ranks") {
        return Ok(None);
    }
    let g = group(file, "ranks")?;
    let (entries, k) = get_rows::<u64>(&g, "entries", None, None)?;
    let (first_owned, _) = get_rows::<u64>(&g, "first_owned", Some(k), None)?;
    let (owned, _) = get_rows::<u64>(&g, "owned", Some(k), None)?;
    let (rebuilds, _) = get_rows::<u64>(&g, "rebuilds", Some(k), None)?;
    let (bounds, _) = get_rows::<f64>(&g, "bounds", Some(k.saturating_sub(1)), None)?;
    let total = entries
        .iter()
        .try_fold(0usize, |a, &e| a.checked_add(e as usize));
    let held = owned
        .iter()
        .try_fold(0usize, |a, &e| a.checked_add(e as usize));
    let (Some(total), Some(held)) = (total, held) else {
        return Err("ranks/entries or ranks/owned: counts overflow".to_owned());
    };
    let (ids, _) = get_rows::<u32>(&g, "id", Some(total), None)?;
    let (refs, _) = get_rows::<f64>(&g, "reference_position", Some(total), Some(3))?;
    let (split, _) = get_rows::<f64>(&g, "split_position", Some(held), Some(3))?;
    let (refs, split) = (vecs(&refs), vecs(&split));
    let (mut at, mut at_split) = (0, 0);
    let mut ranks = Vec::with_capacity(k);
    for r in 0..k {
        let (e, o, f) = (
            entries[r] as usize,
            owned[r] as usize,
            first_owned[r] as usize,
        );
        if f.checked_add(o).is_none_or(|end| end > e) {
            return Err(format!(
                "ranks: rank {r} owns {o} entries from entry {f} of its {e} (more than it holds)"
            ));
        }
        ranks.push(RankSlab {
            ids: ids[at..at + e].to_vec(),
            owned: f..f + o,
            ref_pos: refs[at..at + e].to_vec(),
            split_pos: split[at_split..at_split + o].to_vec(),
            rebuilds: rebuilds[r],
        });
        at += e;
        at_split += o;
    }
    Ok(Some(RankLayout {
        axis: get_attr(&g, "axis")?,
        bounds,
        halo: get_attr(&g, "halo")?,
        margin: get_attr(&g, "margin")?,
        ranks,
    }))
}

/// A layout's rules: at least two ranks, one axis, bounds ascending, a
/// positive halo and margin, every particle owned by exactly one rank,
/// no rank holding a particle twice or as a ghost of its own, positions
/// finite.
fn validate_layout(l: &RankLayout, n: usize) -> Result<(), String> {
    let k = l.ranks.len();
    if k < 2 {
        return Err(format!("ranks: a layout of {k} ranks (at least 2)"));
    }
    if l.axis > 2 {
        return Err(format!("ranks/axis = {} is not 0, 1 or 2", l.axis));
    }
    if l.bounds.len() != k - 1
        || !l.bounds.iter().all(|b| b.is_finite())
        || l.bounds.windows(2).any(|w| w[0] > w[1])
    {
        return Err(format!(
            "ranks/bounds: {} ranks need {} finite ascending bounds, got {:?}",
            k,
            k - 1,
            l.bounds
        ));
    }
    for (name, v) in [("halo", l.halo), ("margin", l.margin)] {
        if !(v > 0.0 && v.is_finite()) {
            return Err(format!("ranks/{name} = {v} m is not a positive length"));
        }
    }
    let mut owner = vec![usize::MAX; n];
    let mut seen = vec![usize::MAX; n];
    for (r, slab) in l.ranks.iter().enumerate() {
        let (o, e) = (&slab.owned, slab.ids.len());
        if o.start > o.end
            || o.end > e
            || slab.ref_pos.len() != e
            || slab.split_pos.len() != o.len()
        {
            return Err(format!(
                "ranks: rank {r} holds {e} ids with {} reference positions, owns entries {}..{} with {} split positions",
                slab.ref_pos.len(),
                o.start,
                o.end,
                slab.split_pos.len()
            ));
        }
        for (e, &id) in slab.ids.iter().enumerate() {
            let i = id as usize;
            if i >= n {
                return Err(format!(
                    "ranks: rank {r} holds id {id}, not a particle (ids are below {n})"
                ));
            }
            if seen[i] == r {
                return Err(format!("ranks: rank {r} holds id {id} twice"));
            }
            seen[i] = r;
            if slab.owned.contains(&e) {
                if owner[i] != usize::MAX {
                    return Err(format!(
                        "ranks: id {id} is owned by ranks {} and {r}",
                        owner[i]
                    ));
                }
                owner[i] = r;
            }
        }
        let finite = |v: &[Vec3]| v.iter().all(|x| x.iter().all(|c| c.is_finite()));
        if !finite(&slab.ref_pos) || !finite(&slab.split_pos) {
            return Err(format!("ranks: rank {r} has a position that is not finite"));
        }
    }
    if let Some(id) = owner.iter().position(|&o| o == usize::MAX) {
        return Err(format!("ranks: particle id {id} is owned by no rank"));
    }
    for (r, slab) in l.ranks.iter().enumerate() {
        if let Some((_, id)) = slab
            .ids
            .iter()
            .enumerate()
            .find(|&(e, &id)| !slab.owned.contains(&e) && owner[id as usize] == r)
        {
            return Err(format!(
                "ranks: rank {r} holds id {id} as a ghost of its own"
            ));
        }
    }
    Ok(())
}

/// The real-valued fields of `PackStats`: name, value, unit.
fn pack_fields(ps: &PackStats) -> [(&'static str, f64, &'static str); 6] {
    [
        ("bulk_fraction", ps.bulk_fraction, "1"),
        ("bed_height", ps.bed_height, "m"),
        ("coordination", ps.coordination, "1"),
        ("max_overlap_d", ps.max_overlap_d, "1"),
        ("settle_time", ps.settle_time, "s"),
        ("wall_time", ps.wall_time, "s"),
    ]
}

fn pack_units() -> String {
    let mut s: Vec<String> = pack_fields(&PackStats::default())
        .iter()
        .map(|(n, _, u)| format!("{n}: {u}"))
        .collect();
    s.push("steps: 1".to_owned());
    s.join(", ")
}

/// Read and check a checkpoint. Each failure is one line naming the file
/// and the problem: not HDF5, truncated or damaged, another schema, another
/// schema version, a missing field, a wrong type or shape, inconsistent
/// contents (ids not a permutation of 0..N, contacts naming particles that
/// do not exist, an input that does not parse).
pub fn read_checkpoint(path: impl AsRef<Path>) -> Result<Checkpoint, IoError> {
    let path = path.as_ref();
    let file = open(path)?;
    let version = check_schema(path, &file, SCHEMA, &READ_VERSIONS)?;
    let ck = read_h5(&file, version).map_err(|m| IoError::new(path, IoErrorKind::Invalid, m))?;
    validate(&ck).map_err(|m| IoError::new(path, IoErrorKind::Invalid, m))?;
    Ok(ck)
}

/// How the four u64 of `/discharge/pcg64` make the generator's two 128-bit
/// words.
const PCG_WORDS: &str = "state high, state low, increment high, increment low";

fn pcg_words(w: &Pcg64Words) -> [u64; 4] {
    let halves = |x: u128| [(x >> 64) as u64, x as u64];
    let (s, i) = (halves(w.state), halves(w.increment));
    [s[0], s[1], i[0], i[1]]
}

fn pcg_of(words: &[u64]) -> Pcg64Words {
    let word = |hi: u64, lo: u64| ((hi as u128) << 64) | lo as u128;
    Pcg64Words {
        state: word(words[0], words[1]),
        increment: word(words[2], words[3]),
    }
}

/// Version 2's `/discharge` group, when there is one.
fn read_discharge(file: &hdf5::File) -> Result<Option<DischargeState>, String> {
    if !file.link_exists("discharge") {
        return Ok(None);
    }
    let g = group(file, "discharge")?;
    let (words, _) = get_rows::<u64>(&g, "pcg64", Some(4), None)?;
    Ok(Some(DischargeState {
        period: get_attr(&g, "period")?,
        next_due: get_attr(&g, "next_removal_time")?,
        removed: get_attr(&g, "removed")?,
        inserted: get_attr(&g, "inserted")?,
        queue: get_rows::<u32>(&g, "queue", None, None)?.0,
        rng: pcg_of(&words),
    }))
}

/// Version 1's recirculation: YAML text under /rng/state (empty: none),
/// in the serde form of the `Discharge` of that time.
fn read_discharge_v1(file: &hdf5::File) -> Result<Option<DischargeState>, String> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Words {
        state: u128,
        increment: u128,
    }
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct V1 {
        period: f64,
        next_due: f64,
        removed: u64,
        inserted: u64,
        queue: Vec<u32>,
        rng: Words,
    }
    let g = group(file, "rng")?;
    let bytes = get_rows::<u8>(&g, "state", None, None)?.0;
    if bytes.is_empty() {
        return Ok(None);
    }
    let text = std::str::from_utf8(&bytes)
        .map_err(|e| format!("rng/state (version 1 recirculation) is not UTF-8 text: {e}"))?;
    let v: V1 = serde_yaml::from_str(text)
        .map_err(|e| format!("rng/state (version 1 recirculation): {e}"))?;
    Ok(Some(DischargeState {
        period: v.period,
        next_due: v.next_due,
        removed: v.removed,
        inserted: v.inserted,
        queue: v.queue,
        rng: Pcg64Words {
            state: v.rng.state,
            increment: v.rng.increment,
        },
    }))
}

fn read_h5(file: &hdf5::File, version: u32) -> Result<Checkpoint, String> {
    let time: f64 = get_attr(file, "time")?;
    let step: u64 = get_attr(file, "step")?;
    let dt: f64 = get_attr(file, "dt")?;
    let rebuilds: u64 = get_attr(file, "rebuilds")?;
    let config_yaml = get_text(file, "input_yaml")?;

    let g = group(file, "particles")?;
    let (id, n) = get_rows::<u32>(&g, "id", None, None)?;
    let v3 = |name: &str| get_rows::<f64>(&g, name, Some(n), Some(3)).map(|(v, _)| vecs(&v));
    let particles = Particles {
        pos: v3("position")?,
        vel: v3("velocity")?,
        omega: v3("angular_velocity")?,
        force: v3("force")?,
        torque: v3("torque")?,
        passes: get_rows::<u32>(&g, "passes", Some(n), None)?.0,
        id,
    };
    let ref_pos = v3("reference_position")?;

    let g = group(file, "contacts")?;
    let (ids, np) = get_rows::<u32>(&g, "pair_ids", None, Some(2))?;
    let (spring, _) = get_rows::<f64>(&g, "pair_spring", Some(np), Some(3))?;
    let pairs = ids
        .chunks_exact(2)
        .zip(vecs(&spring))
        .map(|(a, s)| (a[0], a[1], s))
        .collect();
    let (ids, nw) = get_rows::<u32>(&g, "wall_ids", None, Some(2))?;
    let (spring, _) = get_rows::<f64>(&g, "wall_spring", Some(nw), Some(3))?;
    let walls = ids
        .chunks_exact(2)
        .zip(vecs(&spring))
        .map(|(a, s)| (a[0], a[1], s))
        .collect();

    let settling = read_settling(file)?;
    if settling.is_some() && version < 3 {
        return Err(format!(
            "a /settling group in a schema-{version} file (it came with version 3)"
        ));
    }
    let discharge = if version == 1 {
        read_discharge_v1(file)?
    } else {
        read_discharge(file)?
    };

    let pack_stats = if file.link_exists("pack") {
        let g = group(file, "pack")?;
        Some(PackStats {
            bulk_fraction: get_attr(&g, "bulk_fraction")?,
            bed_height: get_attr(&g, "bed_height")?,
            coordination: get_attr(&g, "coordination")?,
            max_overlap_d: get_attr(&g, "max_overlap_d")?,
            settle_time: get_attr(&g, "settle_time")?,
            wall_time: get_attr(&g, "wall_time")?,
            steps: get_attr(&g, "steps")?,
        })
    } else {
        None
    };

    Ok(Checkpoint {
        config_yaml,
        state: State {
            particles,
            ref_pos,
            history: History { pairs, walls },
            time,
            step,
            rebuilds,
        },
        dt,
        discharge,
        pack_stats,
        layout: read_layout(file)?,
        settling,
    })
}

/// The `/settling` group, when there is one (version 3).
fn read_settling(file: &hdf5::File) -> Result<Option<Settling>, String> {
    if !file.link_exists("settling") {
        return Ok(None);
    }
    let g = group(file, "settling")?;
    let rest_since = if g.attr("rest_since").is_ok() {
        Some(get_attr(&g, "rest_since")?)
    } else {
        None
    };
    Ok(Some(Settling {
        top: get_attr(&g, "top")?,
        rest_since,
        wall_time: get_attr(&g, "wall_time")?,
    }))
}

/// Every consistency rule a checkpoint obeys (checked on write and read).
fn validate(ck: &Checkpoint) -> Result<(), String> {
    let s = &ck.state;
    let p = &s.particles;
    let n = p.len();
    let lens = [
        ("position", p.pos.len()),
        ("velocity", p.vel.len()),
        ("angular_velocity", p.omega.len()),
        ("force", p.force.len()),
        ("torque", p.torque.len()),
        ("passes", p.passes.len()),
        ("reference_position", s.ref_pos.len()),
    ];
    for (name, len) in lens {
        if len != n {
            return Err(format!("{name} has {len} rows for {n} particle ids"));
        }
    }
    let mut seen = vec![false; n];
    for (k, &id) in p.id.iter().enumerate() {
        match seen.get_mut(id as usize) {
            Some(s) if !*s => *s = true,
            Some(_) => {
                return Err(format!(
                    "particle ids are not a permutation of 0..{n}: id {id} appears twice (row {k})"
                ))
            }
            None => {
                return Err(format!(
                "particle ids are not a permutation of 0..{n}: id {id} at row {k} is out of range"
            ))
            }
        }
    }
    // A state that is not finite cannot be run on (it would stop at its
    // first step): refused by field and particle, before any work.
    for (name, v) in [
        ("position", &p.pos),
        ("velocity", &p.vel),
        ("angular_velocity", &p.omega),
        ("reference_position", &s.ref_pos),
    ] {
        if let Some(k) = v.iter().position(|x| !x.iter().all(|c| c.is_finite())) {
            let x = v[k];
            return Err(format!(
                "particles/{name} of particle id {} is not finite: ({}, {}, {})",
                p.id[k], x.x, x.y, x.z
            ));
        }
    }
    let h = &s.history;
    let mut springs = h.pairs.iter().chain(&h.walls);
    if let Some(e) = springs.find(|e| !e.2.iter().all(|c| c.is_finite())) {
        return Err(format!(
            "contacts: the spring of the contact ({}, {}) is not finite",
            e.0, e.1
        ));
    }
    if !(ck.dt.is_finite() && ck.dt > 0.0) {
        return Err(format!("dt = {} s is not a positive number", ck.dt));
    }
    if !s.time.is_finite() {
        return Err(format!("time = {} s is not finite", s.time));
    }
    let cfg = Config::from_yaml(&ck.config_yaml)
        .map_err(|e| format!("input_yaml is not a valid input: {e}"))?;
    if let Some(st) = &ck.settling {
        validate_settling(ck, st, &cfg)?;
    } else if ck.dt != cfg.time.dt {
        return Err(format!(
            "dt = {} s differs from the input's time.dt = {} s (a run steps at the input's dt)",
            ck.dt, cfg.time.dt
        ));
    }
    if ck.discharge.is_none()
        && ck.settling.is_none()
        && s.step > 0
        && cfg.discharge.rate_per_min > 0.0
    {
        // Every run of a discharging input stores its recirculation; only
        // a packed bed (step 0) has none yet.
        return Err(format!(
            "the group /discharge is missing: a run at step {} of an input that discharges ({} a minute) stores its recirculation there",
            s.step, cfg.discharge.rate_per_min
        ));
    }
    if cfg.particles.count != n {
        return Err(format!(
            "{n} particles stored, but the input says particles.count = {}",
            cfg.particles.count
        ));
    }
    if s.step > MAX_STEP {
        return Err(format!(
            "step = {} is above 2^53 (the step counter's exact range)",
            s.step
        ));
    }
    let scene = cfg
        .scene()
        .map_err(|e| format!("input_yaml does not describe a scene: {e}"))?;
    // A pack still settling lies in its packing walls.
    let scene = match &ck.settling {
        Some(st) => scene.with_top(st.top),
        None => scene,
    };
    let features = scene.features.len();
    check_inside(ck, &cfg, &scene)?;
    let h = &s.history;
    for (k, w) in h.pairs.windows(2).enumerate() {
        if (w[0].0, w[0].1) >= (w[1].0, w[1].1) {
            return Err(format!(
                "contacts/pair_ids not sorted and unique at row {}",
                k + 1
            ));
        }
    }
    if let Some((k, e)) = h
        .pairs
        .iter()
        .enumerate()
        .find(|(_, e)| !(e.0 < e.1 && (e.1 as usize) < n))
    {
        return Err(format!(
            "contacts/pair_ids row {k} = ({}, {}): ids must be lower, higher, below {n}",
            e.0, e.1
        ));
    }
    for (k, w) in h.walls.windows(2).enumerate() {
        if (w[0].0, w[0].1) >= (w[1].0, w[1].1) {
            return Err(format!(
                "contacts/wall_ids not sorted and unique at row {}",
                k + 1
            ));
        }
    }
    if let Some((k, e)) = h
        .walls
        .iter()
        .enumerate()
        .find(|(_, e)| !((e.0 as usize) < n && (e.1 as usize) < features))
    {
        return Err(format!(
            "contacts/wall_ids row {k} = ({}, {}): particle id must be below {n} and wall feature below {features}",
            e.0, e.1
        ));
    }
    if let Some(d) = &ck.discharge {
        validate_discharge(d, n)?;
    }
    if let Some(l) = &ck.layout {
        if cfg.sum_order != crate::config::SumOrder::List {
            return Err(format!(
                "ranks: a rank layout belongs to a run in the list order, but the stored input says sum_order: {}",
                cfg.sum_order.name()
            ));
        }
        validate_layout(l, n)?;
    }
    Ok(())
}

/// The rules of a settling checkpoint (`/settling`): the packing step, a
/// packing top at or above the input's, no recirculation and no pack
/// record yet.
fn validate_settling(ck: &Checkpoint, st: &Settling, cfg: &Config) -> Result<(), String> {
    if ck.dt != cfg.packing.dt {
        return Err(format!(
            "dt = {} s differs from the input's packing.dt = {} s (a pack still settling steps at the packing step)",
            ck.dt, cfg.packing.dt
        ));
    }
    let top = cfg
        .scene()
        .map_err(|e| format!("input_yaml does not describe a scene: {e}"))?
        .top();
    if !(st.top.is_finite() && st.top >= top) {
        return Err(format!(
            "settling/top = {} m is not at or above the input's top z = {top} m",
            st.top
        ));
    }
    let look = cfg.packing.look_steps();
    if !ck.state.step.is_multiple_of(look) {
        return Err(format!(
            "step = {} is not at a look at the speeds (every {look} steps of packing.dt): a settling state is kept only there",
            ck.state.step
        ));
    }
    if let Some(t) = st.rest_since {
        if !(t.is_finite() && t >= 0.0 && t <= ck.state.time) {
            return Err(format!(
                "settling/rest_since = {t} s is not a time at or before the state's {} s",
                ck.state.time
            ));
        }
    }
    if !(st.wall_time.is_finite() && st.wall_time >= 0.0) {
        return Err(format!(
            "settling/wall_time = {} s is not a time",
            st.wall_time
        ));
    }
    if ck.discharge.is_some() || ck.pack_stats.is_some() || ck.layout.is_some() {
        return Err(
            "a pack still settling (/settling) has no /discharge, /pack or /ranks group yet".into(),
        );
    }
    Ok(())
}

/// Largest step a checkpoint may hold: the clock counts steps exactly in
/// an f64 up to 2^53, and a step near 2^64 wrapped to "after 0 steps".
pub const MAX_STEP: u64 = 1 << 53;

/// How far above the top of the walls a particle of a stored state may be,
/// in particle diameters (the bed has no lid; a thrown particle falls back).
pub const ABOVE_TOP_DIAMETERS: f64 = 10.0;

/// Every particle of a stored state inside the walls of its input (those
/// queued for reinsertion are parked far above and exempt): a particle
/// 100 m above the silo used to be resumed silently.
fn check_inside(ck: &Checkpoint, cfg: &Config, scene: &crate::scene::Scene) -> Result<(), String> {
    let p = &ck.state.particles;
    let queued: std::collections::HashSet<u32> = ck
        .discharge
        .as_ref()
        .map(|d| d.queue.iter().copied().collect())
        .unwrap_or_default();
    let d = cfg.particles.diameter;
    let top = scene.top();
    let lid = top + ABOVE_TOP_DIAMETERS * d;
    for (k, x) in p.pos.iter().enumerate() {
        if queued.contains(&p.id[k]) {
            continue;
        }
        // Above the top, the walls' cross-section just below it.
        let below = crate::math::Vec3::new(x.x, x.y, x.z.min(top - 0.5 * d));
        if !(x.z <= lid && scene.contains(&below)) {
            return Err(format!(
                "particle id {} at ({}, {}, {}) m is outside the walls of the stored input (up to {ABOVE_TOP_DIAMETERS} diameters above the top z = {} m are allowed)",
                p.id[k],
                crate::config::num(x.x),
                crate::config::num(x.y),
                crate::config::num(x.z),
                crate::config::num(top)
            ));
        }
    }
    Ok(())
}

/// The recirculation's rules: a schedule, ids of particles that exist,
/// each queued once, no more queued than removed, an odd PCG increment.
fn validate_discharge(d: &DischargeState, n: usize) -> Result<(), String> {
    if d.period.is_nan() || d.period <= 0.0 {
        return Err(format!(
            "discharge/period = {} s is not a positive time",
            d.period
        ));
    }
    if !d.next_due.is_finite() && d.period.is_finite() {
        return Err(format!(
            "discharge/next_removal_time = {} s is not finite",
            d.next_due
        ));
    }
    if d.inserted > d.removed || d.queue.len() as u64 > d.removed {
        return Err(format!(
            "discharge counters: {} removed, {} inserted, {} queued (more put back or waiting than removed)",
            d.removed,
            d.inserted,
            d.queue.len()
        ));
    }
    let mut queued = vec![false; n];
    for (k, &id) in d.queue.iter().enumerate() {
        match queued.get_mut(id as usize) {
            Some(q) if !*q => *q = true,
            Some(_) => return Err(format!("discharge/queue row {k}: id {id} is queued twice")),
            None => {
                return Err(format!(
                    "discharge/queue row {k}: id {id} is not a particle (ids are below {n})"
                ))
            }
        }
    }
    if d.rng.increment.is_multiple_of(2) {
        return Err("discharge/pcg64: the increment is even (a PCG increment is odd)".to_owned());
    }
    Ok(())
}
