//! A run that goes bad stops with a diagnostic naming the particle, the step
//! and the time, and leaves the last good checkpoint as it was.

use silo::config::Config;
use silo::io::{read_checkpoint, write_checkpoint, Checkpoint};
use silo::math::Vec3;
use std::process::Command;

const BED: &str = "geometry:
  depth: 0.04
  silo: {width: 0.12, height: 0.3, hopper_angle_deg: 30, orifice_width: 0.036}
particles: {count: 300, diameter: 0.012, density: 2500}
material: {stiffness: 1.0e4, restitution: 0.9, friction: 0.3}
time: {dt: 1.0e-5, end_time: 0.1}
output: {checkpoint_interval: 0.05}
seed: 2
";

#[test]
fn nan_state_stops_the_step_naming_the_particle() {
    let cfg = Config::from_yaml(BED).unwrap();
    let (mut sim, _) = silo::pack::pack(&cfg, |_, _, _| {}).unwrap();
    sim.advance(10).unwrap();
    let k = 17;
    sim.particles.vel[k] = Vec3::new(f64::NAN, 0.0, 0.0);
    let id = sim.particles.id[k];
    let err = sim.advance(1).unwrap_err().to_string();
    assert!(err.contains(&format!("particle id {id}")), "{err}");
    assert!(
        err.contains("step 10") && err.contains("non-finite"),
        "{err}"
    );
}

/// `silo run --restart start -o out --overwrite` (a new run into the
/// folder of another: the good checkpoint there is what must survive).
fn run_into(start: &std::path::Path, out: &std::path::Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_silo"))
        .args([
            "run",
            "--restart",
            start.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--overwrite",
        ])
        .output()
        .unwrap()
}

#[test]
fn overlap_above_the_limit_stops_the_run_and_keeps_the_checkpoint() {
    let dir = std::env::temp_dir().join(format!("silo-unstable-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("run")).unwrap();
    let cfg = Config::from_yaml(BED).unwrap();
    let (bed, _) = silo::pack::pack(&cfg, |_, _, _| {}).unwrap();
    // The last good checkpoint of the run directory...
    let good = dir.join("run/checkpoint.h5");
    write_checkpoint(&good, &silo::restart::checkpoint_of(&cfg, &bed)).unwrap();
    let before = std::fs::read(&good).unwrap();
    // ...and a start where two particles are driven into each other at
    // 30 m/s: their overlap passes 10 % of d within the first log interval.
    let mut bad = bed.snapshot();
    let p = &mut bad.particles;
    let (a, b) = (0usize, 1usize);
    let n = (p.pos[b] - p.pos[a]).normalize();
    p.pos[b] = p.pos[a] + 0.0125 * n;
    p.vel[a] = 30.0 * n;
    p.vel[b] = -30.0 * n;
    let (ida, idb) = (p.id[a], p.id[b]);
    let start = dir.join("bad.h5");
    write_checkpoint(&start, &Checkpoint::new(cfg.to_yaml(), bad, cfg.time.dt)).unwrap();
    let out = run_into(&start, &dir.join("run"));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "unstable: exit status 3: {err}");
    assert!(
        err.contains("unstable at step") && err.contains("t = "),
        "{err}"
    );
    assert!(
        err.contains(&format!("particle id {ida}")) || err.contains(&format!("particle id {idb}")),
        "{err}"
    );
    assert!(err.contains("last good checkpoint"), "{err}");
    assert_eq!(
        std::fs::read(&good).unwrap(),
        before,
        "the last good checkpoint changed"
    );
    assert!(read_checkpoint(&good).is_ok());
    // Into a fresh folder there is no checkpoint to keep, and the message
    // must not claim one (it used to).
    let fresh = dir.join("fresh");
    let out = run_into(&start, &fresh);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(!fresh.join("checkpoint.h5").exists());
    assert!(
        !err.contains("last good checkpoint") && err.contains("no checkpoint was written yet"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
