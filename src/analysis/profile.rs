//! Radial profiles of the mean vertical velocity in a revolved vessel
//! (`silo-tools profile`; docs/analysis.md): v_z(r) in horizontal slabs
//! at chosen heights, averaged over a window of frames, as in the mean
//! velocity profiles of Rycroft et al., Phys. Rev. E 74, 021306 (2006).
//!
//! r is the distance of a sphere's centre from the vessel's axis (the z
//! axis of a revolved vessel, docs/input.md). A slab at height z holds the
//! spheres with |z_i - z| <= thickness/2. Its r range [0, R] is cut into
//! bins of equal width (the default: the wall's layering shows at the
//! same resolution at every r) or of equal area (edges R sqrt(k/n): each
//! bin holds about as many spheres, so the error bars are alike). A bin's
//! value in one frame is the plain mean of its spheres' v_z (momentum over
//! mass, all spheres having one mass); the profile is the mean of those
//! over the frames, and its error bar the frames' standard deviation over
//! sqrt(frames): frames closer together than the flow's correlation time
//! make it too small. With `batches` K the error bar is instead that of K
//! consecutive batches of the window's frames (the batch means' standard
//! deviation over sqrt(K)), which holds while a batch is longer than the
//! correlation time: the error bar a comparison with another study needs.
//!
//! Normalised, each profile is divided by its slab's mean vertical
//! velocity <v_z>, the area-weighted mean of the bins (sum A_k v_k / sum
//! A_k, the flux through the slab over its area; negative in a drain), so
//! that plug flow reads 1 at every r whatever the drain rate; the error
//! bars are divided by |<v_z>|.
//!
//! Given the spheres' diameter, each bin also gets its solid fraction: the
//! volume of the spheres inside the bin's ring of the slab (each sphere
//! cut exactly by the two cylinders and the two planes, not counted by its
//! centre) over the ring's volume, averaged over the frames with the same
//! error bar. It is a coarse-grained fraction, the same quantity in the
//! bulk as Rycroft et al.'s from Voronoi volumes; at the wall, where a bin
//! narrower than a sphere resolves the layering, the two estimators differ.

use super::error::{AnalysisError, Result};
use super::field::{check_finite, create, write_err};
use super::stats::{mean, sample_std_dev};
use serde::Serialize;
use std::io::Write;
use std::path::Path;

/// How the r bins are cut.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Binning {
    /// Equal width R / n.
    Width,
    /// Equal area pi R^2 / n: edges R sqrt(k / n).
    Area,
}

/// The `profile` command's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileSpec {
    /// Slab centre heights, m.
    pub heights: Vec<f64>,
    /// Slab thickness, m.
    pub thickness: f64,
    /// Number of r bins.
    pub bins: usize,
    pub binning: Binning,
    /// Outer radius R of the bins, m (the vessel's radius).
    pub radius: f64,
    /// First and last frame time used, s (default: all frames).
    pub from: Option<f64>,
    pub to: Option<f64>,
    /// Divide each profile by its slab's (downward) mean vertical velocity.
    pub normalise: bool,
    /// The spheres' diameter, m: with it, each bin's solid fraction.
    pub diameter: Option<f64>,
    /// Error bars from this many consecutive batches of frames (batch
    /// means) instead of from frame to frame.
    pub batches: Option<usize>,
}

impl ProfileSpec {
    fn check(&self) -> Result<()> {
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if self.heights.is_empty() {
            return Err(AnalysisError::new("give at least one --height, m"));
        }
        if let Some(z) = self.heights.iter().find(|z| !z.is_finite()) {
            return Err(AnalysisError::new(format!(
                "--height must be a finite height in m, got {z}"
            )));
        }
        if !positive(self.thickness) {
            return Err(AnalysisError::new(format!(
                "--thickness must be > 0 m, got {}",
                self.thickness
            )));
        }
        if !positive(self.radius) {
            return Err(AnalysisError::new(format!(
                "--radius must be > 0 m, got {}",
                self.radius
            )));
        }
        if let Some(d) = self.diameter.filter(|&d| !positive(d)) {
            return Err(AnalysisError::new(format!(
                "--diameter must be > 0 m, got {d}"
            )));
        }
        if let Some(k) = self.batches.filter(|&k| !(2..=10_000).contains(&k)) {
            return Err(AnalysisError::new(format!(
                "--batches must lie in 2..=10000 (batch means need two batches), got {k}"
            )));
        }
        if self.bins == 0 || self.bins > 10_000 {
            return Err(AnalysisError::new(format!(
                "--bins must lie in 1..=10000, got {}",
                self.bins
            )));
        }
        for (name, t) in [("--from", self.from), ("--to", self.to)] {
            if let Some(t) = t.filter(|t| !t.is_finite()) {
                return Err(AnalysisError::new(format!(
                    "{name} must be a finite time in s, got {t}"
                )));
            }
        }
        if let (Some(a), Some(b)) = (self.from, self.to) {
            if b < a {
                return Err(AnalysisError::new(format!(
                    "--to {b} s is before --from {a} s"
                )));
            }
        }
        Ok(())
    }

    /// The bin edges in r, m, from 0 to R.
    pub fn edges(&self) -> Vec<f64> {
        let n = self.bins as f64;
        (0..=self.bins)
            .map(|k| match self.binning {
                Binning::Width => self.radius * k as f64 / n,
                Binning::Area => self.radius * (k as f64 / n).sqrt(),
            })
            .collect()
    }
}

/// One r bin of one slab over the frames.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ProfileBin {
    /// Inner and outer radius, m.
    pub r_lo: f64,
    pub r_hi: f64,
    /// Mean vertical velocity, m/s (normalised: over the slab's mean
    /// vertical velocity, 1 for plug flow); NaN when no frame had a sphere
    /// in the bin.
    pub vz: f64,
    /// Its error bar: the frames' standard deviation over sqrt(frames),
    /// or with `batches` K the K batch means' over sqrt(K); NaN with fewer
    /// than two frames (or than K).
    pub err: f64,
    /// Frames that had a sphere in the bin.
    pub frames: usize,
    /// Spheres counted over those frames.
    pub samples: usize,
    /// Solid fraction of the bin's ring of the slab, the mean over every
    /// frame of the window (empty ones count 0); NaN without a diameter.
    pub solid_fraction: f64,
    /// Its error bar, as `err`.
    pub solid_fraction_err: f64,
}

/// One slab's profile.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Profile {
    /// Slab centre, m.
    pub z: f64,
    /// The slab's mean vertical velocity, m/s (area-weighted over the bins
    /// that have spheres); negative for a drain.
    pub mean_vz: f64,
    /// Whether `bins` are divided by `mean_vz`.
    pub normalised: bool,
    pub bins: Vec<ProfileBin>,
}

/// The profiles of `frames` (id, position, velocity per frame): the pure
/// part of [`profiles`], testable on made-up frames.
pub fn profiles_of(frames: &[super::field::Frame], spec: &ProfileSpec) -> Result<Vec<Profile>> {
    spec.check()?;
    let edges = spec.edges();
    let nb = spec.bins;
    let half = 0.5 * spec.thickness;
    let mut out = Vec::new();
    for &z in &spec.heights {
        // Per bin: its value in each frame that had a sphere in it, and the
        // spheres counted. The frame values are kept for a two-pass
        // variance: the one-pass sum of squares cancels to 1e-8 of v_z.
        let mut acc: Vec<(Vec<f64>, usize)> = vec![(Vec::new(), 0); nb];
        // Per bin, its solid fraction in each frame.
        let mut fractions: Vec<Vec<f64>> = vec![Vec::new(); nb];
        for f in frames {
            if let Some(d) = spec.diameter {
                let filled = ring_volumes(&f.position, 0.5 * d, &edges, z - half, z + half);
                for (k, v) in filled.iter().enumerate() {
                    let ring = std::f64::consts::PI
                        * (edges[k + 1] * edges[k + 1] - edges[k] * edges[k])
                        * spec.thickness;
                    fractions[k].push(v / ring);
                }
            }
            let mut sum = vec![(0.0f64, 0usize); nb];
            for (p, v) in f.position.iter().zip(&f.velocity) {
                if (p[2] - z).abs() > half {
                    continue;
                }
                let r = p[0].hypot(p[1]);
                if r > spec.radius {
                    continue;
                }
                // The first edge above r; r = R falls in the last bin.
                let k = edges[1..].partition_point(|&e| e <= r).min(nb - 1);
                sum[k].0 += v[2];
                sum[k].1 += 1;
            }
            for (a, (s, n)) in acc.iter_mut().zip(sum) {
                if n > 0 {
                    a.0.push(s / n as f64);
                    a.1 += n;
                }
            }
        }
        let mut bins: Vec<ProfileBin> = acc
            .iter()
            .enumerate()
            .map(|(k, (values, ns))| {
                let nf = values.len();
                let (mean, err) = over_frames(values, spec.batches);
                let (solid_fraction, solid_fraction_err) = over_frames(&fractions[k], spec.batches);
                ProfileBin {
                    r_lo: edges[k],
                    r_hi: edges[k + 1],
                    vz: mean,
                    err,
                    frames: nf,
                    samples: *ns,
                    solid_fraction,
                    solid_fraction_err,
                }
            })
            .collect();
        let (mut flux, mut area) = (0.0, 0.0);
        for b in bins.iter().filter(|b| b.frames > 0) {
            let a = b.r_hi * b.r_hi - b.r_lo * b.r_lo;
            flux += a * b.vz;
            area += a;
        }
        let mean_vz = if area > 0.0 { flux / area } else { f64::NAN };
        if spec.normalise {
            if mean_vz.is_nan() || mean_vz >= 0.0 {
                return Err(AnalysisError::new(format!(
                    "--normalise: the slab at z = {z} m has mean vertical velocity {mean_vz} m/s, not downward: nothing to normalise by"
                )));
            }
            for b in &mut bins {
                b.vz /= mean_vz;
                b.err /= -mean_vz;
            }
        }
        out.push(Profile {
            z,
            mean_vz,
            normalised: spec.normalise,
            bins,
        });
    }
    Ok(out)
}

/// The mean of per-frame values (in frame order) and its error bar: the
/// frames' standard deviation over sqrt(frames), or with `batches` K that
/// of the means of K consecutive batches (sizes within one of each other)
/// over sqrt(K). NaN for no frame; the error NaN for one frame, or for
/// fewer than two frames a batch (smaller batches would bring back the
/// frame-to-frame spread the batches are there to replace).
pub fn over_frames(values: &[f64], batches: Option<usize>) -> (f64, f64) {
    let n = values.len();
    match (n, batches) {
        (0, _) => (f64::NAN, f64::NAN),
        (1, _) => (values[0], f64::NAN),
        (n, None) => (mean(values), sample_std_dev(values) / (n as f64).sqrt()),
        (n, Some(k)) if n < 2 * k => (mean(values), f64::NAN),
        (n, Some(k)) => {
            let cut = |i: usize| i * n / k;
            let means: Vec<f64> = (0..k).map(|i| mean(&values[cut(i)..cut(i + 1)])).collect();
            (mean(values), sample_std_dev(&means) / (k as f64).sqrt())
        }
    }
}

/// Points of the midpoint rule across a sphere's height: the cut area is
/// continuous with kinks where a circle of the sphere turns tangent to a
/// cylinder, so the rule converges as 1/n^2; 256 points put a sphere's
/// volume in a ring within about 1e-5 of it.
const SLICES: usize = 256;

/// The area of a disk of radius `q` whose centre is `s` from the axis,
/// inside the circle of radius `rho` about the axis (two circles' lens).
pub fn disk_in_circle(q: f64, s: f64, rho: f64) -> f64 {
    use std::f64::consts::PI;
    if q <= 0.0 || rho <= 0.0 || s >= q + rho {
        return 0.0;
    }
    if s <= (rho - q).abs() {
        let m = q.min(rho);
        return PI * m * m;
    }
    let c = |a: f64, b: f64| {
        ((s * s + a * a - b * b) / (2.0 * s * a))
            .clamp(-1.0, 1.0)
            .acos()
    };
    let k = (-s + q + rho) * (s + q - rho) * (s - q + rho) * (s + q + rho);
    q * q * c(q, rho) + rho * rho * c(rho, q) - 0.5 * k.max(0.0).sqrt()
}

/// The volume of each sphere of radius `a` at `centres` inside each ring
/// `edges[k]..edges[k + 1]` (in r about the z axis) between the planes
/// z = `z_lo` and `z_hi`, summed over the spheres: per sphere, the midpoint
/// rule over its height inside the planes of its horizontal disks' areas in
/// each circle of `edges`, the ring the difference of its two circles.
pub fn ring_volumes(centres: &[[f64; 3]], a: f64, edges: &[f64], z_lo: f64, z_hi: f64) -> Vec<f64> {
    let nb = edges.len() - 1;
    let mut out = vec![0.0; nb];
    let r_max = edges[nb];
    let mut inside = vec![0.0; nb + 1];
    for c in centres {
        let (lo, hi) = ((c[2] - a).max(z_lo), (c[2] + a).min(z_hi));
        let s = c[0].hypot(c[1]);
        if hi <= lo || s - a >= r_max {
            continue;
        }
        // The circles up to s - a miss the sphere: skip them.
        let first = edges.partition_point(|&e| e <= s - a);
        let h = (hi - lo) / SLICES as f64;
        inside.fill(0.0);
        for i in 0..SLICES {
            let dz = lo + (i as f64 + 0.5) * h - c[2];
            let q2 = a * a - dz * dz;
            if q2 <= 0.0 {
                continue;
            }
            let q = q2.sqrt();
            let whole = std::f64::consts::PI * q2;
            for (e, v) in edges.iter().zip(inside.iter_mut()).skip(first) {
                if *e >= s + q {
                    *v += whole * h;
                } else {
                    *v += disk_in_circle(q, s, *e) * h;
                }
            }
        }
        for k in 0..nb {
            out[k] += inside[k + 1] - inside[k];
        }
    }
    out
}

/// Read the frames of `path` in the window and take their profiles.
/// Returns them with the number of frames used.
pub fn profiles(
    path: &Path,
    spec: &ProfileSpec,
    mut note: impl FnMut(&str),
) -> Result<(Vec<Profile>, usize)> {
    spec.check()?;
    let ff = crate::io::frames::open_frames(path)?;
    for d in &ff.damaged {
        note(&format!("{}: damaged frame {d}: skipped", path.display()));
    }
    let inside = |t: f64| spec.from.is_none_or(|a| t >= a) && spec.to.is_none_or(|b| t <= b);
    let mut frames = Vec::new();
    for info in ff.frames.iter().filter(|f| inside(f.time)) {
        let f = ff.read(info)?;
        check_finite(&f, path)?;
        frames.push(f);
    }
    if frames.is_empty() {
        return Err(AnalysisError::new(format!(
            "{}: no frame in the window ({} in the file, t = {} .. {} s)",
            path.display(),
            ff.frames.len(),
            ff.frames.first().map_or(f64::NAN, |f| f.time),
            ff.frames.last().map_or(f64::NAN, |f| f.time)
        )));
    }
    let p = profiles_of(&frames, spec)?;
    Ok((p, frames.len()))
}

/// The printed table: one block per slab.
pub fn profile_table(p: &[Profile], frames: usize, spec: &ProfileSpec) -> String {
    let mut s = format!(
        "mean vertical velocity v_z(r){} over {frames} frames, slabs {} m thick, {} bins of equal {} to R = {} m; error: {}\n",
        spec.diameter.map_or(String::new(), |d| format!(
            " and solid fraction (spheres of {d} m cut by each ring)"
        )),
        spec.thickness,
        spec.bins,
        match spec.binning {
            Binning::Width => "width",
            Binning::Area => "area",
        },
        spec.radius,
        match spec.batches {
            Some(k) => format!("the spread of {k} batches of frames / sqrt({k})"),
            None => "frames' spread / sqrt(frames)".to_owned(),
        }
    );
    for prof in p {
        s += &format!(
            "\nz = {} m, slab mean v_z = {:.5e} m/s{}\n",
            prof.z,
            prof.mean_vz,
            if prof.normalised {
                ", v_z / mean v_z:"
            } else {
                ", v_z in m/s:"
            }
        );
        let with_fraction = spec.diameter.is_some();
        let rows: Vec<Vec<String>> = prof
            .bins
            .iter()
            .map(|b| {
                let mut row = vec![
                    format!("{:.4}", b.r_lo),
                    format!("{:.4}", b.r_hi),
                    format!("{:.5e}", b.vz),
                    format!("{:.2e}", b.err),
                    b.frames.to_string(),
                    b.samples.to_string(),
                ];
                if with_fraction {
                    row.push(format!("{:.4}", b.solid_fraction));
                    row.push(format!("{:.1e}", b.solid_fraction_err));
                }
                row
            })
            .collect();
        let mut heads = vec!["r_lo_m", "r_hi_m", "vz", "+-", "frames", "spheres"];
        if with_fraction {
            heads.extend(["solid_fraction", "+-"]);
        }
        s += &super::table::aligned(&heads, &rows);
    }
    s
}

/// The profiles as CSV, one row per slab and bin.
pub fn write_profile_csv(p: &[Profile], path: &Path) -> Result<()> {
    let mut w = create(path)?;
    let e = write_err(path);
    writeln!(
        w,
        "z_m,r_lo_m,r_hi_m,vz,vz_err,normalised,slab_mean_vz,frames,spheres,solid_fraction,solid_fraction_err"
    )
    .map_err(&e)?;
    for prof in p {
        for b in &prof.bins {
            writeln!(
                w,
                "{:e},{:e},{:e},{:e},{:e},{},{:e},{},{},{:e},{:e}",
                prof.z,
                b.r_lo,
                b.r_hi,
                b.vz,
                b.err,
                prof.normalised,
                prof.mean_vz,
                b.frames,
                b.samples,
                b.solid_fraction,
                b.solid_fraction_err
            )
            .map_err(&e)?;
        }
    }
    w.flush().map_err(&e)
}
