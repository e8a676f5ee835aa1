//! `describe`: what a silo HDF5 file holds, as a few lines of text, for
//! `silo info FILE.h5`. Knows checkpoints and frames files.

use super::checkpoint::{read_checkpoint, SCHEMA};
use super::frames::{open_frames, FramesFile, FRAMES_SCHEMA, FRAMES_VERSION};
use super::h5::{get_attr, get_str_attr, open};
use super::{IoError, IoErrorKind};
use std::fmt::Write;
use std::path::Path;

/// A summary of a checkpoint (schema, versions, time, step, dt, particles,
/// contacts, schedule, packing) or of a frames file (frame count, first and
/// last time, particles, depth). Errors as [`read_checkpoint`] and
/// [`open_frames`] do: a file that is not a frames file is read as a
/// checkpoint.
pub fn describe(path: impl AsRef<Path>) -> Result<String, IoError> {
    let path = path.as_ref();
    match open_frames(path) {
        Ok(frames) => Ok(describe_frames(&frames)),
        Err(e) if e.kind == IoErrorKind::Foreign => describe_checkpoint(path),
        Err(e) => Err(e),
    }
}

fn describe_checkpoint(path: &Path) -> Result<String, IoError> {
    let ck = read_checkpoint(path)?;
    let file = open(path)?;
    let code: String = get_str_attr(&file, "code_version").unwrap_or_else(|_| "?".to_owned());
    let version: u32 = get_attr(&file, "schema_version").unwrap_or_default();
    let s = &ck.state;
    let mut o = String::new();
    let _ = writeln!(o, "{}: silo checkpoint", path.display());
    let _ = writeln!(
        o,
        "  schema            {SCHEMA} version {version}, written by silo {code}"
    );
    let _ = writeln!(o, "  time              {} s", s.time);
    let _ = writeln!(o, "  step              {}", s.step);
    let _ = writeln!(o, "  dt                {} s", ck.dt);
    let _ = writeln!(o, "  particles         {}", ck.len());
    let passes: u64 = s.particles.passes.iter().map(|&p| p as u64).sum();
    let _ = writeln!(o, "  orifice passes    {passes}");
    let _ = writeln!(
        o,
        "  open contacts     {} particle-particle, {} particle-wall",
        s.history.pairs.len(),
        s.history.walls.len()
    );
    let _ = writeln!(o, "  neighbour builds  {}", s.rebuilds);
    match &ck.discharge {
        Some(d) => {
            let _ = writeln!(
                o,
                "  recirculation     one removal every {} s, next at {} s",
                d.period, d.next_due
            );
            let _ = writeln!(
                o,
                "                    {} removed, {} put back, {} queued",
                d.removed,
                d.inserted,
                d.queue.len()
            );
        }
        None => {
            let _ = writeln!(o, "  recirculation     (none yet)");
        }
    }
    match &ck.pack_stats {
        Some(p) => {
            let _ = writeln!(
                o,
                "  pack              bulk fraction {:.4}, bed height {:.4} m, coordination {:.3}, max overlap {:.2e} d",
                p.bulk_fraction, p.bed_height, p.coordination, p.max_overlap_d
            );
            let _ = writeln!(
                o,
                "                    settled in {:.3} s simulated ({} steps), {:.1} s wall",
                p.settle_time, p.steps, p.wall_time
            );
        }
        None => match &ck.settling {
            Some(st) => {
                let rest = match st.rest_since {
                    Some(t) => format!("under the rest speeds since {t} s"),
                    None => "not under the rest speeds".to_owned(),
                };
                let _ = writeln!(
                    o,
                    "  pack              still settling ({rest}), in walls up to z = {} m, {:.1} s wall so far: go on with silo pack --resume {}",
                    st.top,
                    st.wall_time,
                    path.display()
                );
            }
            None => {
                let _ = writeln!(o, "  pack              (not a packing checkpoint)");
            }
        },
    }
    if let Some(l) = &ck.layout {
        let list = |f: &dyn Fn(&crate::state::RankSlab) -> usize| {
            l.ranks
                .iter()
                .map(|r| f(r).to_string())
                .collect::<Vec<_>>()
                .join("/")
        };
        let _ = writeln!(
            o,
            "  rank layout       {} ranks along {} in the list order (a restart on {} ranks continues it bit for bit): owned {}, ghosts {}",
            l.ranks.len(),
            ["x", "y", "z"][l.axis as usize],
            l.ranks.len(),
            list(&|r| r.owned.len()),
            list(&|r| r.ids.len() - r.owned.len())
        );
    }
    let _ = writeln!(
        o,
        "  input             {} lines of YAML",
        ck.config_yaml.lines().count()
    );
    Ok(o)
}

fn describe_frames(f: &FramesFile) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "{}: silo frames", f.path().display());
    let _ = writeln!(
        o,
        "  schema            {FRAMES_SCHEMA} version {FRAMES_VERSION}"
    );
    let _ = writeln!(o, "  frames            {}", f.frames.len());
    if let (Some(first), Some(last)) = (f.frames.first(), f.frames.last()) {
        let (t0, s0, n0) = (first.time, first.step, &first.name);
        let (t1, s1, n1) = (last.time, last.step, &last.name);
        let _ = writeln!(o, "  first             t = {t0} s (step {s0}, {n0})");
        let _ = writeln!(o, "  last              t = {t1} s (step {s1}, {n1})");
        let _ = writeln!(o, "  particles         {}", first.particles);
    }
    for d in &f.damaged {
        let _ = writeln!(o, "  damaged           {d}: not read");
    }
    let _ = writeln!(
        o,
        "  x extent          {} m (an extruded bed's depth; a revolved vessel's diameter)",
        f.depth
    );
    o
}
