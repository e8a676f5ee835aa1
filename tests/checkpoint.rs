//! The checkpoint file: a bit-exact round trip of the whole state, a restart
//! from the file that continues bit for bit, one clear one-line refusal per
//! kind of bad file, and atomic writes that never damage the previous file.

mod common;

use silo::config::Config;
use silo::io::{
    describe, read_checkpoint, reseal, write_checkpoint, Checkpoint, IoError, IoErrorKind,
};
use silo::math::Vec3;
use silo::pack::pack;
use silo::state::{DischargeState, Pcg64Words};
use silo::step::{Phase, Simulation};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The 400-particle bed of tests/settled_bed.rs.
fn small_bed(seed: u64) -> Config {
    common::silo_config(common::SMALL_SILO, 400, &format!("seed: {seed}\n"))
}

/// A fresh, empty directory for one test.
fn scratch_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("silo-ckpt-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A checkpoint of a packed bed that has run 300 more steps (so velocities,
/// forces and springs are all non-trivial), with every optional part filled.
fn packed() -> &'static Checkpoint {
    static CK: OnceLock<Checkpoint> = OnceLock::new();
    CK.get_or_init(|| {
        let cfg = small_bed(3);
        let (mut sim, stats) = pack(&cfg, |_, _, _| {}).unwrap();
        sim.advance(300).unwrap();
        let mut ck = Checkpoint::new(cfg.to_yaml(), sim.snapshot(), sim.dt());
        ck.discharge = Some(discharge_of(&ck));
        ck.pack_stats = Some(stats);
        assert!(!ck.state.history.pairs.is_empty() && !ck.state.history.walls.is_empty());
        ck
    })
}

/// A recirculation state with every word in use: two ids queued, both
/// halves of both 128-bit generator words non-zero.
fn discharge_of(ck: &Checkpoint) -> DischargeState {
    DischargeState {
        period: 0.01,
        next_due: 0.1,
        removed: 7,
        inserted: 5,
        queue: vec![ck.state.particles.id[3], ck.state.particles.id[11]],
        rng: Pcg64Words {
            state: (0x0123_4567_89ab_cdef << 64) | 0xfedc_ba98_7654_3210,
            increment: (0xdead_beef << 64) | 0x1357_9bdf,
        },
    }
}

fn v3bits(v: &[Vec3]) -> Vec<u64> {
    v.iter()
        .flat_map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
        .collect()
}

/// Every field of a checkpoint as bits, by name.
fn fields(ck: &Checkpoint) -> Vec<(&'static str, Vec<u64>)> {
    let s = &ck.state;
    let p = &s.particles;
    let h = &s.history;
    let ids = |e: &[(u32, u32, Vec3)]| -> Vec<u64> {
        e.iter().flat_map(|e| [e.0 as u64, e.1 as u64]).collect()
    };
    let springs =
        |e: &[(u32, u32, Vec3)]| -> Vec<u64> { v3bits(&e.iter().map(|e| e.2).collect::<Vec<_>>()) };
    let ps = ck.pack_stats.map(|p| {
        vec![
            p.bulk_fraction.to_bits(),
            p.bed_height.to_bits(),
            p.coordination.to_bits(),
            p.max_overlap_d.to_bits(),
            p.settle_time.to_bits(),
            p.wall_time.to_bits(),
            p.steps,
        ]
    });
    vec![
        (
            "config_yaml",
            ck.config_yaml.bytes().map(u64::from).collect(),
        ),
        ("time", vec![s.time.to_bits()]),
        ("step", vec![s.step]),
        ("rebuilds", vec![s.rebuilds]),
        ("dt", vec![ck.dt.to_bits()]),
        ("id", p.id.iter().map(|&v| v as u64).collect()),
        ("position", v3bits(&p.pos)),
        ("velocity", v3bits(&p.vel)),
        ("angular_velocity", v3bits(&p.omega)),
        ("force", v3bits(&p.force)),
        ("torque", v3bits(&p.torque)),
        ("passes", p.passes.iter().map(|&v| v as u64).collect()),
        ("reference_position", v3bits(&s.ref_pos)),
        ("pair_ids", ids(&h.pairs)),
        ("pair_spring", springs(&h.pairs)),
        ("wall_ids", ids(&h.walls)),
        ("wall_spring", springs(&h.walls)),
        (
            "discharge",
            ck.discharge.as_ref().map_or(vec![u64::MAX], |d| {
                let words = |x: u128| [(x >> 64) as u64, x as u64];
                [
                    d.period.to_bits(),
                    d.next_due.to_bits(),
                    d.removed,
                    d.inserted,
                ]
                .into_iter()
                .chain(d.queue.iter().map(|&id| id as u64))
                .chain(words(d.rng.state))
                .chain(words(d.rng.increment))
                .collect()
            }),
        ),
        ("pack_stats", ps.unwrap_or_else(|| vec![u64::MAX; 1])),
    ]
}

/// Fails naming the first field and element that differ.
fn assert_same_bits(a: &Checkpoint, b: &Checkpoint) {
    for ((name, x), (_, y)) in fields(a).into_iter().zip(fields(b)) {
        assert_eq!(x.len(), y.len(), "field {name}: lengths differ");
        if let Some(k) = (0..x.len()).find(|&k| x[k] != y[k]) {
            panic!(
                "field {name} differs first at element {k}: {:#x} vs {:#x}",
                x[k], y[k]
            );
        }
    }
}

#[test]
fn write_then_read_gives_the_same_bits_of_every_field() {
    let dir = scratch_dir("roundtrip");
    let path = dir.join("pack.h5");
    let ck = packed();
    let t0 = std::time::Instant::now();
    write_checkpoint(&path, ck).unwrap();
    let wrote = t0.elapsed();
    let size = std::fs::metadata(&path).unwrap().len();
    println!(
        "400-particle checkpoint: {size} bytes, written in {:.2} ms",
        wrote.as_secs_f64() * 1e3
    );
    assert!(
        !dir.join("pack.h5.tmp").exists(),
        "temporary file left over"
    );
    let back = read_checkpoint(&path).unwrap();
    assert_same_bits(ck, &back);
    assert_eq!(&back, ck);
    // To look at the file with h5dump or h5py: SILO_TEST_KEEP=DIR.
    if let Some(keep) = std::env::var_os("SILO_TEST_KEEP") {
        std::fs::copy(&path, Path::new(&keep).join("pack.h5")).unwrap();
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_checkpoint_with_no_contacts_rng_or_schedule_round_trips() {
    // Zero-row datasets (no open contacts, no RNG bytes) must work.
    let dir = scratch_dir("empty-parts");
    let cfg = Config::from_yaml(
        "geometry:
  depth: 0.04
  profile: [[0.0, 0.3], [0.0, 0.0], [0.3, 0.0], [0.3, 0.3]]
particles: {count: 2, diameter: 0.012, density: 2500}
material: {stiffness: 1.0e4, restitution: 0.9, friction: 0.3}
time: {dt: 1.0e-5, end_time: 1.0}
",
    )
    .unwrap();
    let p = silo::particles::Particles::at_rest(vec![
        Vec3::new(0.02, 0.1, 0.1),
        Vec3::new(0.02, 0.2, 0.1),
    ]);
    let sim = Simulation::new(&cfg, Phase::Production, cfg.scene().unwrap(), p);
    let ck = Checkpoint::new(cfg.to_yaml(), sim.snapshot(), sim.dt());
    assert!(ck.state.history.pairs.is_empty() && ck.state.history.walls.is_empty());
    let path = dir.join("c.h5");
    write_checkpoint(&path, &ck).unwrap();
    let back = read_checkpoint(&path).unwrap();
    assert_same_bits(&ck, &back);
    assert_eq!(back.pack_stats, None);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// First particle and field where two simulations differ, if any.
fn first_difference(a: &Simulation, b: &Simulation) -> Option<String> {
    let (p, q) = (&a.particles, &b.particles);
    for k in 0..p.len() {
        for (name, x, y) in [
            ("position", p.pos[k], q.pos[k]),
            ("velocity", p.vel[k], q.vel[k]),
            ("angular_velocity", p.omega[k], q.omega[k]),
            ("force", p.force[k], q.force[k]),
            ("torque", p.torque[k], q.torque[k]),
        ] {
            if v3bits(&[x]) != v3bits(&[y]) || p.id[k] != q.id[k] {
                return Some(format!(
                    "particle index {k} (ids {} / {}): {name} {x:?} vs {y:?}",
                    p.id[k], q.id[k]
                ));
            }
        }
    }
    (a.snapshot().history != b.snapshot().history).then(|| "contact springs differ".into())
}

#[test]
fn resuming_from_the_file_continues_bit_for_bit() {
    let dir = scratch_dir("resume");
    let path = dir.join("checkpoint.h5");
    let cfg = small_bed(4);
    let (mut sim, _) = pack(&cfg, |_, _, _| {}).unwrap();
    // Stir the bed so the continuation has motion, contacts opening and
    // closing, and neighbour rebuilds to get right.
    for (k, v) in sim.particles.vel.iter_mut().enumerate() {
        *v += Vec3::new(0.0, 0.3 * (k as f64).sin(), 0.5);
    }
    sim.advance(500).unwrap();
    write_checkpoint(&path, &silo::restart::checkpoint_of(&cfg, &sim)).unwrap();
    let (cfg2, mut resumed) =
        silo::restart::resume(read_checkpoint(&path).unwrap(), None, None).unwrap();
    assert_eq!(cfg2.to_yaml(), cfg.to_yaml());
    let builds = sim.rebuilds();
    sim.advance(2000).unwrap();
    resumed.advance(2000).unwrap();
    assert!(
        sim.rebuilds() > builds,
        "the continuation should rebuild lists"
    );
    assert_eq!(sim.steps_taken(), resumed.steps_taken());
    assert_eq!(sim.time().to_bits(), resumed.time().to_bits());
    assert_eq!(sim.rebuilds(), resumed.rebuilds());
    if let Some(d) = first_difference(&sim, &resumed) {
        panic!("restart from file diverged after 2000 steps: {d}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Reading `path` fails with `kind`, in one line that names the file and
/// contains every one of `words`.
fn assert_refused(path: &Path, kind: IoErrorKind, words: &[&str]) -> IoError {
    let e = match read_checkpoint(path) {
        Ok(_) => panic!("{} was accepted", path.display()),
        Err(e) => e,
    };
    let msg = e.to_string();
    println!("{msg}");
    assert_eq!(e.kind, kind, "{msg}");
    assert!(!msg.contains('\n'), "not one line: {msg:?}");
    assert!(msg.contains(&path.display().to_string()), "{msg}");
    for w in words {
        assert!(msg.contains(w), "expected {w:?} in: {msg}");
    }
    // `describe` refuses the same file the same way.
    assert!(describe(path).is_err());
    e
}

#[test]
fn files_that_are_not_hdf5_are_refused() {
    let dir = scratch_dir("not-hdf5");
    let text = dir.join("input.yaml");
    std::fs::write(&text, "geometry:\n  depth: 0.04\n").unwrap();
    assert_refused(&text, IoErrorKind::NotHdf5, &["not an HDF5 file"]);
    let noise = dir.join("noise.h5");
    let mut x: u64 = 0x9e3779b97f4a7c15;
    let bytes: Vec<u8> = (0..5000)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x as u8
        })
        .collect();
    std::fs::write(&noise, bytes).unwrap();
    assert_refused(&noise, IoErrorKind::NotHdf5, &["not an HDF5 file"]);
    let empty = dir.join("empty.h5");
    std::fs::write(&empty, b"").unwrap();
    assert_refused(&empty, IoErrorKind::NotHdf5, &["empty"]);
    let missing = dir.join("missing.h5");
    assert_refused(&missing, IoErrorKind::NotFound, &["cannot open"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn truncated_checkpoints_are_refused_cleanly() {
    let dir = scratch_dir("truncated");
    let good = dir.join("good.h5");
    write_checkpoint(&good, packed()).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let half = dir.join("half.h5");
    std::fs::write(&half, &bytes[..bytes.len() / 2]).unwrap();
    assert_refused(&half, IoErrorKind::Damaged, &["truncated", "bytes"]);
    // With the seal wiped, the HDF5 library itself notices the truncation.
    let mut unsealed = bytes[..bytes.len() / 2].to_vec();
    unsealed[..512].fill(0);
    let cut = dir.join("unsealed-half.h5");
    std::fs::write(&cut, &unsealed).unwrap();
    assert_refused(
        &cut,
        IoErrorKind::Damaged,
        &["damaged or truncated HDF5 file", "truncated"],
    );
    // Cut at many other places too: never a panic or an abort, always a
    // clean error (the cut may leave only the signature, or most of it).
    for frac in [0.001, 0.01, 0.1, 0.25, 0.4, 0.6, 0.75, 0.9, 0.99, 0.9999] {
        let cut = dir.join(format!("cut-{frac}.h5"));
        let len = ((bytes.len() as f64 * frac) as usize).max(1);
        std::fs::write(&cut, &bytes[..len]).unwrap();
        let e = read_checkpoint(&cut).expect_err("a cut file was accepted");
        assert!(e.to_string().contains(&cut.display().to_string()));
        assert!(!e.to_string().contains('\n'));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn damaged_checkpoints_are_refused_before_the_hdf5_library_reads_them() {
    // Damage to unchecked HDF5 structures (a string's heap entry, say) can
    // crash the library; the seal's CRC-32 refuses such a file first. Flip
    // 16 bytes at offsets all through the file: every flip is refused,
    // except in the seal's first line, which turns the seal off and leaves
    // the (intact) HDF5 data to be read as it is.
    let dir = scratch_dir("damaged");
    let good = dir.join("good.h5");
    write_checkpoint(&good, packed()).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let bad = dir.join("bad.h5");
    let mut refused = 0;
    for at in (0..bytes.len()).step_by(251) {
        let mut b = bytes.clone();
        for x in b.iter_mut().skip(at).take(16) {
            *x ^= 0xa5;
        }
        std::fs::write(&bad, &b).unwrap();
        match read_checkpoint(&bad) {
            Err(e) => {
                assert_eq!(e.kind, IoErrorKind::Damaged, "flip at {at}: {e}");
                refused += 1;
            }
            Ok(ck) => {
                assert!(at < 12, "flip at byte {at} was accepted");
                assert_same_bits(packed(), &ck);
            }
        }
    }
    assert!(refused > 100, "{refused}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Write a good checkpoint to `name` in `dir`, then let `edit` change it
/// with the HDF5 library directly.
fn edited(dir: &Path, name: &str, edit: impl FnOnce(&hdf5::File)) -> PathBuf {
    let path = dir.join(name);
    write_checkpoint(&path, packed()).unwrap();
    let f = hdf5::File::open_rw(&path).unwrap();
    edit(&f);
    f.close().unwrap();
    // Unsealed, the edit is refused as damage before anything else.
    let e = read_checkpoint(&path).unwrap_err();
    assert_eq!(e.kind, IoErrorKind::Damaged, "{e}");
    assert!(
        e.to_string().contains("changed after it was written"),
        "{e}"
    );
    reseal(&path).unwrap();
    path
}

fn set_str_attr(f: &hdf5::Location, name: &str, value: &str) {
    let _ = f.delete_attr(name);
    let v: hdf5::types::VarLenUnicode = value.parse().unwrap();
    f.new_attr::<hdf5::types::VarLenUnicode>()
        .shape(())
        .create(name)
        .unwrap()
        .write_scalar(&v)
        .unwrap();
}

fn set_schema_version(f: &hdf5::File, version: u32) {
    f.delete_attr("schema_version").unwrap();
    f.new_attr::<u32>()
        .shape(())
        .create("schema_version")
        .unwrap()
        .write_scalar(&version)
        .unwrap();
}

#[test]
fn foreign_hdf5_files_and_other_schema_versions_are_refused() {
    let dir = scratch_dir("foreign");
    let plain = dir.join("plain.h5");
    {
        let f = hdf5::File::create(&plain).unwrap();
        f.new_dataset::<f64>().shape(10).create("data").unwrap();
    }
    assert_refused(
        &plain,
        IoErrorKind::Foreign,
        &["not a silo-checkpoint file", "schema"],
    );
    let other = edited(&dir, "other.h5", |f| {
        set_str_attr(f, "schema", "something-else")
    });
    assert_refused(
        &other,
        IoErrorKind::Foreign,
        &["something-else", "silo-checkpoint"],
    );
    let v99 = edited(&dir, "v99.h5", |f| {
        set_schema_version(f, 99);
    });
    assert_refused(
        &v99,
        IoErrorKind::Version,
        &["version 99", "reads versions 1, 2, 3"],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Replace dataset `name` of group `g` with `data` of `shape`.
fn replace<T: hdf5::H5Type>(f: &hdf5::File, g: &str, name: &str, data: &[T], shape: &[usize]) {
    let g = f.group(g).unwrap();
    g.unlink(name).unwrap();
    let ds = g.new_dataset::<T>().shape(shape).create(name).unwrap();
    ds.write_raw(data).unwrap();
}

#[test]
fn inconsistent_checkpoints_are_refused_naming_the_problem() {
    let dir = scratch_dir("inconsistent");
    let ck = packed();
    let n = ck.len();
    let flat = |v: &[Vec3]| -> Vec<f64> { v.iter().flat_map(|p| [p.x, p.y, p.z]).collect() };

    let p = edited(&dir, "pos-nx2.h5", |f| {
        let pos = flat(&ck.state.particles.pos);
        replace(f, "particles", "position", &pos[..2 * n], &[n, 2]);
    });
    assert_refused(
        &p,
        IoErrorKind::Invalid,
        &["/particles/position", "[400, 2]", "[400, 3]"],
    );

    let p = edited(&dir, "vel-short.h5", |f| {
        let v = flat(&ck.state.particles.vel);
        replace(f, "particles", "velocity", &v[..3 * (n - 1)], &[n - 1, 3]);
    });
    assert_refused(
        &p,
        IoErrorKind::Invalid,
        &["/particles/velocity", "[399, 3]"],
    );

    let p = edited(&dir, "pos-f32.h5", |f| {
        let pos: Vec<f32> = flat(&ck.state.particles.pos)
            .iter()
            .map(|&v| v as f32)
            .collect();
        replace(f, "particles", "position", &pos, &[n, 3]);
    });
    assert_refused(
        &p,
        IoErrorKind::Invalid,
        &["/particles/position", "expected f64"],
    );

    let p = edited(&dir, "dup-id.h5", |f| {
        let mut id = ck.state.particles.id.clone();
        id[5] = id[6];
        replace(f, "particles", "id", &id, &[n]);
    });
    assert_refused(
        &p,
        IoErrorKind::Invalid,
        &["not a permutation of 0..400", "twice"],
    );

    let p = edited(&dir, "big-id.h5", |f| {
        let mut id = ck.state.particles.id.clone();
        id[0] = 400;
        replace(f, "particles", "id", &id, &[n]);
    });
    assert_refused(
        &p,
        IoErrorKind::Invalid,
        &["not a permutation", "out of range"],
    );

    let p = edited(&dir, "no-torque.h5", |f| {
        f.group("particles").unwrap().unlink("torque").unwrap();
    });
    assert_refused(
        &p,
        IoErrorKind::Invalid,
        &["missing dataset /particles/torque"],
    );

    let p = edited(&dir, "spring-rows.h5", |f| {
        replace(f, "contacts", "pair_spring", &[0.0f64; 3], &[1, 3]);
    });
    assert_refused(&p, IoErrorKind::Invalid, &["/contacts/pair_spring"]);

    let p = edited(&dir, "pair-out-of-range.h5", |f| {
        let h = &ck.state.history;
        let mut ids: Vec<u32> = h.pairs.iter().flat_map(|e| [e.0, e.1]).collect();
        let last = ids.len() - 1;
        ids[last] = 1000;
        replace(f, "contacts", "pair_ids", &ids, &[h.pairs.len(), 2]);
    });
    assert_refused(&p, IoErrorKind::Invalid, &["contacts/pair_ids", "1000"]);

    let p = edited(&dir, "bad-feature.h5", |f| {
        let h = &ck.state.history;
        let mut ids: Vec<u32> = h.walls.iter().flat_map(|e| [e.0, e.1]).collect();
        let last = ids.len() - 1;
        ids[last] = 77;
        replace(f, "contacts", "wall_ids", &ids, &[h.walls.len(), 2]);
    });
    assert_refused(
        &p,
        IoErrorKind::Invalid,
        &["contacts/wall_ids", "wall feature"],
    );

    let p = edited(&dir, "bad-yaml.h5", |f| {
        f.unlink("input_yaml").unwrap();
        let v: hdf5::types::VarLenUnicode = "particles: {count: -1}".parse().unwrap();
        f.new_dataset::<hdf5::types::VarLenUnicode>()
            .shape(())
            .create("input_yaml")
            .unwrap()
            .write_scalar(&v)
            .unwrap();
    });
    assert_refused(
        &p,
        IoErrorKind::Invalid,
        &["input_yaml is not a valid input"],
    );

    let p = edited(&dir, "no-time.h5", |f| f.delete_attr("time").unwrap());
    assert_refused(&p, IoErrorKind::Invalid, &["no attribute `time`"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_version_1_checkpoint_reads_into_the_same_state() {
    // Version 1 kept the recirculation as the YAML text of its serde form
    // under /rng/state (with copies of some scalars as /discharge
    // attributes); runs started before version 2 resume from such files.
    let dir = scratch_dir("v1");
    let ck = packed();
    let d = ck.discharge.as_ref().unwrap();
    let p = edited(&dir, "v1.h5", |f| {
        set_schema_version(f, 1);
        f.unlink("discharge").unwrap();
        let g = f.create_group("discharge").unwrap();
        let a = g.new_attr::<u64>().shape(()).create("removed").unwrap();
        a.write_scalar(&d.removed).unwrap();
        let yaml = format!(
            "period: {}\nnext_due: {}\nremoved: {}\ninserted: {}\nqueue: [{}, {}]\nrng:\n  state: {}\n  increment: {}\n",
            d.period, d.next_due, d.removed, d.inserted, d.queue[0], d.queue[1], d.rng.state, d.rng.increment
        );
        let g = f.create_group("rng").unwrap();
        let ds = g
            .new_dataset::<u8>()
            .shape(yaml.len())
            .create("state")
            .unwrap();
        ds.write_raw(yaml.as_bytes()).unwrap();
    });
    let back = read_checkpoint(&p).unwrap();
    assert_same_bits(ck, &back);
    assert!(describe(&p).unwrap().contains("silo-checkpoint version 1"));

    // A version 1 file of a run that had no recirculation: an empty text.
    let p = edited(&dir, "v1-none.h5", |f| {
        set_schema_version(f, 1);
        f.unlink("discharge").unwrap();
        f.create_group("discharge").unwrap();
        let g = f.create_group("rng").unwrap();
        g.new_dataset::<u8>().shape(0).create("state").unwrap();
    });
    assert_eq!(read_checkpoint(&p).unwrap().discharge, None);

    let p = edited(&dir, "v1-bad.h5", |f| {
        set_schema_version(f, 1);
        let g = f.create_group("rng").unwrap();
        let ds = g.new_dataset::<u8>().shape(9).create("state").unwrap();
        ds.write_raw(b"period: x").unwrap();
    });
    assert_refused(&p, IoErrorKind::Invalid, &["rng/state", "version 1"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_recirculation_states_and_a_foreign_dt_are_refused() {
    let dir = scratch_dir("discharge");
    let p = edited(&dir, "queued-twice.h5", |f| {
        let q = packed().discharge.as_ref().unwrap().queue[0];
        replace(f, "discharge", "queue", &[q, q], &[2]);
    });
    assert_refused(&p, IoErrorKind::Invalid, &["discharge/queue", "twice"]);
    let p = edited(&dir, "queued-ghost.h5", |f| {
        replace(f, "discharge", "queue", &[400u32], &[1]);
    });
    assert_refused(
        &p,
        IoErrorKind::Invalid,
        &["discharge/queue", "not a particle"],
    );
    let p = edited(&dir, "even.h5", |f| {
        replace(f, "discharge", "pcg64", &[1u64, 2, 3, 4], &[4]);
    });
    assert_refused(&p, IoErrorKind::Invalid, &["pcg64", "even"]);
    let p = edited(&dir, "no-words.h5", |f| {
        f.group("discharge").unwrap().unlink("pcg64").unwrap();
    });
    assert_refused(&p, IoErrorKind::Invalid, &["/discharge/pcg64"]);
    let p = edited(&dir, "dt.h5", |f| {
        f.delete_attr("dt").unwrap();
        let a = f.new_attr::<f64>().shape(()).create("dt").unwrap();
        a.write_scalar(&2e-5f64).unwrap();
    });
    assert_refused(&p, IoErrorKind::Invalid, &["dt = 0.00002 s", "time.dt"]);
    // Refused before anything is written, too.
    let mut ck = packed().clone();
    ck.dt *= 2.0;
    let e = write_checkpoint(dir.join("w.h5"), &ck).unwrap_err();
    assert!(e.to_string().contains("time.dt"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_leftover_temporary_file_from_a_crash_changes_nothing() {
    let dir = scratch_dir("stale-tmp");
    let path = dir.join("checkpoint.h5");
    let tmp = dir.join("checkpoint.h5.tmp");
    write_checkpoint(&path, packed()).unwrap();
    // A crash mid-write leaves half a file under the temporary name only.
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&tmp, &bytes[..bytes.len() / 2]).unwrap();
    assert_same_bits(packed(), &read_checkpoint(&path).unwrap());
    // The next write replaces it and leaves nothing behind.
    let mut later = packed().clone();
    later.state.step += 1;
    write_checkpoint(&path, &later).unwrap();
    assert!(!tmp.exists());
    assert_eq!(read_checkpoint(&path).unwrap().state.step, later.state.step);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failed_write_reports_why_and_keeps_the_previous_checkpoint() {
    let dir = scratch_dir("failed-write");
    let path = dir.join("checkpoint.h5");
    write_checkpoint(&path, packed()).unwrap();
    let before = std::fs::read(&path).unwrap();
    let mut newer = packed().clone();
    newer.state.step += 10;

    // The temporary name is blocked (tests run as root, so permissions
    // would not stop the write): the write fails before touching `path`.
    let tmp = dir.join("checkpoint.h5.tmp");
    std::fs::create_dir(&tmp).unwrap();
    let e = write_checkpoint(&path, &newer).unwrap_err();
    println!("{e}");
    assert_eq!(e.kind, IoErrorKind::Write);
    assert!(e.to_string().contains(&path.display().to_string()), "{e}");
    assert!(e.to_string().contains("cannot create"), "{e}");
    assert_eq!(std::fs::read(&path).unwrap(), before);
    assert_same_bits(packed(), &read_checkpoint(&path).unwrap());
    std::fs::remove_dir(&tmp).unwrap();

    // An inconsistent state is refused before anything is written.
    let mut broken = newer.clone();
    broken.state.particles.vel.pop();
    let e = write_checkpoint(&path, &broken).unwrap_err();
    println!("{e}");
    assert_eq!(e.kind, IoErrorKind::Invalid);
    assert!(e.to_string().contains("velocity has 399 rows"), "{e}");
    assert_eq!(std::fs::read(&path).unwrap(), before);
    assert!(!tmp.exists());

    // A directory that does not exist, and a "directory" that is a file.
    let nodir = dir.join("no-such-dir").join("checkpoint.h5");
    let e = write_checkpoint(&nodir, &newer).unwrap_err();
    println!("{e}");
    assert!(e.to_string().contains("No such file or directory"), "{e}");
    assert!(e.to_string().contains(&nodir.display().to_string()), "{e}");
    let under_file = path.join("checkpoint.h5");
    let e = write_checkpoint(&under_file, &newer).unwrap_err();
    println!("{e}");
    assert!(e.to_string().contains("Not a directory"), "{e}");
    assert_same_bits(packed(), &read_checkpoint(&path).unwrap());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn describe_summarises_checkpoints_and_frames_files() {
    let dir = scratch_dir("describe");
    let path = dir.join("pack.h5");
    write_checkpoint(&path, packed()).unwrap();
    let text = describe(&path).unwrap();
    println!("{text}");
    for w in [
        "silo-checkpoint version 3",
        "particles         400",
        "particle-particle",
        "bulk fraction",
        "one removal every 0.01 s, next at 0.1 s",
        "7 removed, 5 put back, 2 queued",
    ] {
        assert!(text.contains(w), "expected {w:?} in:\n{text}");
    }

    // A frames file as the frames writer lays it out (schema in docs/checkpoint.md).
    let frames = dir.join("frames.h5");
    {
        let f = hdf5::File::create(&frames).unwrap();
        set_str_attr(&f, "schema", "silo-frames");
        f.new_attr::<u32>()
            .shape(())
            .create("schema_version")
            .unwrap()
            .write_scalar(&1u32)
            .unwrap();
        let a = f.new_attr::<f64>().shape(()).create("depth").unwrap();
        a.write_scalar(&0.04f64).unwrap();
        for (k, (t, s)) in [(0.1f64, 10_000u64), (0.2, 20_000), (0.3, 30_000)]
            .into_iter()
            .enumerate()
        {
            let g = f.create_group(&format!("frame_{k:06}")).unwrap();
            let a = g.new_attr::<f64>().shape(()).create("time").unwrap();
            a.write_scalar(&t).unwrap();
            let a = g.new_attr::<u64>().shape(()).create("step").unwrap();
            a.write_scalar(&s).unwrap();
            let ds = g.new_dataset::<u64>().shape(5).create("id").unwrap();
            ds.write_raw(&[0u64, 1, 2, 3, 4]).unwrap();
        }
    }
    let text = describe(&frames).unwrap();
    println!("{text}");
    for w in [
        "silo frames",
        "frames            3",
        "t = 0.1 s",
        "t = 0.3 s",
        "particles         5",
        "x extent          0.04 m (an extruded bed's depth",
    ] {
        assert!(text.contains(w), "expected {w:?} in:\n{text}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Issue 17 item 15: a checkpoint with a particle 100 m above the silo was
/// resumed silently (those queued for reinsertion are parked up there and
/// pass), and a `step` near 2^64 wrapped to a run "after 0 steps".
#[test]
fn particles_outside_the_walls_and_huge_steps_are_refused() {
    let dir = scratch_dir("outside");
    let ck = packed();
    let flat = |v: &[Vec3]| -> Vec<f64> { v.iter().flat_map(|p| [p.x, p.y, p.z]).collect() };
    let mut pos = flat(&ck.state.particles.pos);
    pos[2] += 100.0;
    let id = ck.state.particles.id[0];
    let p = edited(&dir, "above.h5", |f| {
        replace(f, "particles", "position", &pos, &[ck.len(), 3]);
    });
    assert_refused(
        &p,
        IoErrorKind::Invalid,
        &[&format!("particle id {id} at "), "outside the walls"],
    );
    // A queued particle may be parked there.
    let mut parked = flat(&ck.state.particles.pos);
    parked[3 * 3 + 2] += 100.0;
    let p = edited(&dir, "parked.h5", |f| {
        replace(f, "particles", "position", &parked, &[ck.len(), 3]);
    });
    assert!(read_checkpoint(&p).is_ok());
    let p = edited(&dir, "step.h5", |f| {
        f.delete_attr("step").unwrap();
        let a = f.new_attr::<u64>().shape(()).create("step").unwrap();
        a.write_scalar(&(u64::MAX - 5)).unwrap();
    });
    assert_refused(
        &p,
        IoErrorKind::Invalid,
        &["step = 18446744073709551610 is above 2^53"],
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
