//! `describe`: what a silo HDF5 file holds, as a few lines of text, for
//! `silo info FILE.h5`. Knows checkpoints and frames files.

use super::checkpoint::{check_schema, read_checkpoint, SCHEMA, SCHEMA_VERSION};
use super::frames::{FRAMES_SCHEMA, FRAMES_VERSION};
use super::h5::{get_attr, get_rows, get_str_attr, open};
use super::{IoError, IoErrorKind};
use std::fmt::Write;
use std::path::Path;

/// A summary of a checkpoint (schema, versions, time, step, dt, particles,
/// contacts, schedule, packing) or of a frames file (frame count, first and
/// last time, particles). Errors as [`read_checkpoint`] does.
pub fn describe(path: impl AsRef<Path>) -> Result<String, IoError> {
    let path = path.as_ref();
    let file = open(path)?;
    let schema = if file
        .attr_names()
        .unwrap_or_default()
        .iter()
        .any(|a| a == "schema")
    {
        get_str_attr(&file, "schema").ok()
    } else {
        None
    };
    match schema.as_deref() {
        Some(FRAMES_SCHEMA) => {
            check_schema(path, &file, FRAMES_SCHEMA, FRAMES_VERSION)?;
            describe_frames(&file).map_err(|m| IoError::new(path, IoErrorKind::Invalid, m))
        }
        _ => {
            drop(file);
            describe_checkpoint(path)
        }
    }
}

fn describe_checkpoint(path: &Path) -> Result<String, IoError> {
    let ck = read_checkpoint(path)?;
    let file = open(path)?;
    let code: String = get_str_attr(&file, "code_version").unwrap_or_else(|_| "?".to_owned());
    let s = &ck.state;
    let mut o = String::new();
    let _ = writeln!(o, "{}: silo checkpoint", path.display());
    let _ = writeln!(
        o,
        "  schema            {SCHEMA} version {SCHEMA_VERSION}, written by silo {code}"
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
    let _ = writeln!(o, "  rng state         {} bytes", ck.rng_state.len());
    if ck.extra_f64.is_empty() && ck.extra_u64.is_empty() {
        let _ = writeln!(o, "  discharge         (no schedule state)");
    }
    for (k, v) in &ck.extra_f64 {
        let _ = writeln!(o, "  discharge         {k} = {v}");
    }
    for (k, v) in &ck.extra_u64 {
        let _ = writeln!(o, "  discharge         {k} = {v}");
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
        None => {
            let _ = writeln!(o, "  pack              (not a packing checkpoint)");
        }
    }
    let _ = writeln!(
        o,
        "  input             {} lines of YAML",
        ck.config_yaml.lines().count()
    );
    Ok(o)
}

fn describe_frames(file: &hdf5::File) -> Result<String, String> {
    let mut frames: Vec<String> = file
        .member_names()
        .map_err(|e| format!("cannot list the frames: {e}"))?
        .into_iter()
        .filter(|m| m.starts_with("frame_"))
        .collect();
    frames.sort();
    let mut o = String::new();
    let _ = writeln!(o, "{}: silo frames", file.filename());
    let _ = writeln!(
        o,
        "  schema            {FRAMES_SCHEMA} version {FRAMES_VERSION}"
    );
    let _ = writeln!(o, "  frames            {}", frames.len());
    let (Some(first), Some(last)) = (frames.first(), frames.last()) else {
        return Ok(o);
    };
    let open = |name: &str| {
        file.group(name)
            .map_err(|e| format!("cannot open frame group {name}: {e}"))
    };
    let (g0, g1) = (open(first)?, open(last)?);
    let (t0, t1): (f64, f64) = (get_attr(&g0, "time")?, get_attr(&g1, "time")?);
    let (s0, s1): (u64, u64) = (get_attr(&g0, "step")?, get_attr(&g1, "step")?);
    let n = get_rows::<u64>(&g0, "id", None, None)?.1;
    let _ = writeln!(o, "  first             t = {t0} s (step {s0}, {first})");
    let _ = writeln!(o, "  last              t = {t1} s (step {s1}, {last})");
    let _ = writeln!(o, "  particles         {n}");
    Ok(o)
}
