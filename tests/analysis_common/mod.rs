//! Constructed series and logs with known answers, shared by the analysis tests.
#![allow(dead_code)] // each test file uses a different subset of these helpers

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

/// Seeded generator, one named seed per use so failures reproduce.
pub fn rng(seed: u64) -> Pcg64 {
    Pcg64::seed_from_u64(seed)
}

/// Standard normal deviates by Box-Muller (rand_distr is not a dependency).
pub fn gauss(rng: &mut Pcg64, n: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(n + 1);
    while out.len() < n {
        let u1: f64 = 1.0 - rng.random::<f64>();
        let u2: f64 = rng.random::<f64>();
        let r = (-2.0 * u1.ln()).sqrt();
        let a = 2.0 * std::f64::consts::PI * u2;
        out.push(r * a.cos());
        out.push(r * a.sin());
    }
    out.truncate(n);
    out
}

/// A scalar log in the core's format: comments, full header, one row per sample.
pub fn log_text(comments: &[&str], t: &[f64], force: &[f64], speed: &[f64]) -> String {
    let mut s = String::new();
    for c in comments {
        s.push_str(&format!("# {c}\n"));
    }
    s.push_str("t,mean_force,mean_force_pp,mean_force_wall,mean_speed,ke_trans,ke_rot,contacts_pp,contacts_wall,max_overlap_d,removed,inserted,queued,rebuilds\n");
    for k in 0..t.len() {
        s.push_str(&format!(
            "{},{:e},{:e},0,{:e},0,0,0,0,0,0,0,0,0\n",
            t[k], force[k], force[k], speed[k]
        ));
    }
    s
}

/// Uniform times k dt, k = 0 .. n-1 (multiplied, not accumulated, to avoid drift).
pub fn times(n: usize, dt: f64) -> Vec<f64> {
    (0..n).map(|k| k as f64 * dt).collect()
}
