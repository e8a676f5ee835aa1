//! Import of a LIGGGHTS/LAMMPS text dump (`write_dump ... custom id type x y
//! z ...`): positions (and velocities when present) of a bed settled by
//! another code, so that both codes can be timed on the very same bed.

use crate::math::Vec3;
use std::path::Path;

/// Positions and velocities of a dump, ordered by the dump's atom id.
pub fn read_dump(path: &Path) -> Result<(Vec<Vec3>, Vec<Vec3>), String> {
    let e = |m: String| format!("{}: {m}", path.display());
    let text = super::read_text(path, super::MAX_LOG_BYTES)?;
    let mut lines = text.lines().enumerate();
    let cols: Vec<&str> = loop {
        match lines.next() {
            None => return Err(e("no `ITEM: ATOMS` line: not a LAMMPS/LIGGGHTS dump".into())),
            Some((_, l)) if l.starts_with("ITEM: ATOMS") => {
                break l["ITEM: ATOMS".len()..].split_whitespace().collect()
            }
            Some(_) => {}
        }
    };
    let col = |name: &str| cols.iter().position(|&c| c == name);
    let (Some(id), Some(x), Some(y), Some(z)) = (col("id"), col("x"), col("y"), col("z")) else {
        return Err(e(format!(
            "the ATOMS columns {cols:?} lack one of id, x, y, z"
        )));
    };
    let v = match (col("vx"), col("vy"), col("vz")) {
        (Some(a), Some(b), Some(c)) => Some([a, b, c]),
        _ => None,
    };
    let mut rows: Vec<(u64, Vec3, Vec3, usize)> = Vec::new();
    for (n, l) in lines {
        if l.starts_with("ITEM:") {
            break; // a second snapshot: the first one is taken
        }
        let f: Vec<&str> = l.split_whitespace().collect();
        if f.len() < cols.len() {
            return Err(e(format!(
                "line {}: {} columns, expected {}",
                n + 1,
                f.len(),
                cols.len()
            )));
        }
        let num = |k: usize| -> Result<f64, String> {
            f[k].parse::<f64>().map_err(|_| {
                e(format!(
                    "line {}: `{}` in column {} is not a number",
                    n + 1,
                    f[k],
                    cols[k]
                ))
            })
        };
        let pos = Vec3::new(num(x)?, num(y)?, num(z)?);
        let vel = match v {
            Some([a, b, c]) => Vec3::new(num(a)?, num(b)?, num(c)?),
            None => Vec3::zeros(),
        };
        let i = f[id]
            .parse::<u64>()
            .map_err(|_| e(format!("line {}: id `{}` is not an integer", n + 1, f[id])))?;
        if let Some(k) = (0..3).find(|&k| !(pos[k].is_finite() && vel[k].is_finite())) {
            return Err(e(format!(
                "line {}: atom id {i}: {} is not a finite number",
                n + 1,
                ["x", "y", "z"][k]
            )));
        }
        rows.push((i, pos, vel, n + 1));
    }
    if rows.is_empty() {
        return Err(e("no atoms".into()));
    }
    rows.sort_by_key(|r| (r.0, r.3));
    // Two atoms of one id: one would be dropped or both kept as different
    // particles, silently.
    if let Some(w) = rows.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(e(format!(
            "line {}: atom id {} appears twice (first on line {})",
            w[1].3, w[1].0, w[0].3
        )));
    }
    Ok((
        rows.iter().map(|r| r.1).collect(),
        rows.iter().map(|r| r.2).collect(),
    ))
}
