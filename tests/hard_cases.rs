//! Numerical stability on hard cases (issue: speed against error): fast
//! impacts into corners, an arch over the orifice, a crowded top, a long
//! static hold, a restart in mid-collision, steps at the stability bound.

mod common;
use common::*;
use silo::config::{stability_bound, Config};
use silo::diagnostics::measure;
use silo::io::{read_checkpoint, write_checkpoint};
use silo::math::Vec3;
use silo::restart::{checkpoint_of, resume};
use silo::step::Simulation;

const R: f64 = 0.006;

fn bed(extra: &str, silo: &str, count: usize) -> Config {
    silo_config(silo, count, extra)
}

#[test]
fn ten_m_per_s_into_a_concave_corner_rebounds_without_tunnelling() {
    let cfg = bed(
        "gravity: [0, 0, 0]\n",
        "{width: 0.3, height: 0.3, hopper_angle_deg: 30, orifice_width: 0.06}",
        1,
    );
    let b = Vec3::new(0.0, 75f64.to_radians().cos(), 75f64.to_radians().sin());
    let corner = Vec3::new(0.02, 0.12, 0.0);
    let start = corner + (R + 1e-3) / 75f64.to_radians().sin() * b;
    let mut sim = sim_with(&cfg, vec![start], vec![-10.0 * b]);
    let mut deepest = 0.0f64;
    for _ in 0..3000 {
        sim.advance(1).unwrap();
        let p = sim.particles.pos[0];
        assert!(sim.scene().contains(&p), "left the bed at {p:?}");
        deepest = deepest.max(measure(&sim).max_overlap_d);
    }
    let v = sim.particles.vel[0];
    println!("deepest overlap {deepest:.3} d, rebound {v:?}");
    // Two faces share the load: the overlap stays well below a radius.
    assert!(deepest < 0.5, "overlap {deepest} d");
    assert!(
        v.dot(&b) > 5.0,
        "it must come back out along the bisector: {v:?}"
    );
}

#[test]
fn arch_over_a_narrow_outlet_neither_stalls_the_run_nor_loses_particles() {
    // A 1.7 d slot over a 2 d deep channel: arches form over the channel and
    // removals must wait for a particle to reach the channel floor.
    let cfg = bed(
        "discharge: {rate_per_min: 6000}\n",
        "{width: 0.12, height: 0.3, hopper_angle_deg: 30, orifice_width: 0.02, outlet_channel_depth: 0.024}",
        400,
    );
    let (mut sim, _) = silo::pack::pack(&cfg, |_, _, _| {}).unwrap();
    sim.enable_discharge(&cfg, None).unwrap();
    let steps = 50_000; // 0.5 s: 50 removals due
    sim.advance(steps).unwrap();
    assert_eq!(
        sim.steps_taken(),
        steps,
        "the run must go on while removals wait"
    );
    let (d, _) = sim.recirculation.as_ref().unwrap();
    println!(
        "removed {} of 50 due, inserted {}, queued {}",
        d.removed,
        d.inserted,
        d.queue.len()
    );
    assert!(d.removed <= 50);
    assert_eq!(d.inserted + d.queue.len() as u64, d.removed);
    let mut ids = sim.particles.id.clone();
    ids.sort_unstable();
    assert_eq!(ids, (0..400).collect::<Vec<u32>>(), "a particle was lost");
    for p in &sim.particles.pos {
        assert!(
            sim.scene().contains(p) || p.z > sim.scene().top(),
            "outside the walls: {p:?}"
        );
    }
}

#[test]
fn reinsertion_into_a_crowded_top_queues_and_never_overlaps() {
    // The walls end 11 mm above the settled surface: a particle put back one
    // radius below the top often finds no free place and has to wait.
    let cfg = bed(
        "discharge: {rate_per_min: 6000, insert_tries: 3}\n",
        "{width: 0.12, height: 0.17, hopper_angle_deg: 30, orifice_width: 0.036}",
        400,
    );
    let (mut sim, stats) = silo::pack::pack(&cfg, |_, _, _| {}).unwrap();
    println!("surface at {} m", stats.bed_height);
    sim.enable_discharge(&cfg, None).unwrap();
    let (mut most_queued, mut checked) = (0usize, 0usize);
    let z_in = 0.17 - R;
    for _ in 0..50_000 {
        sim.advance(1).unwrap();
        let (d, _) = sim.recirculation.as_ref().unwrap();
        most_queued = most_queued.max(d.queue.len());
        if sim.last_events().inserted > 0 {
            let p = &sim.particles.pos;
            for (k, x) in p.iter().enumerate().filter(|(_, x)| x.z == z_in) {
                for (j, y) in p.iter().enumerate() {
                    assert!(
                        j == k || (x - y).norm() >= 2.0 * R,
                        "a reinserted particle overlaps"
                    );
                }
                checked += 1;
            }
        }
    }
    let (d, _) = sim.recirculation.as_ref().unwrap();
    println!(
        "removed {}, inserted {}, queued now {}, at most {most_queued}",
        d.removed,
        d.inserted,
        d.queue.len()
    );
    assert!(
        most_queued > 0,
        "the top was not crowded enough to test the queue"
    );
    assert!(checked > 0);
    assert_eq!(d.inserted + d.queue.len() as u64, d.removed, "never lost");
    assert_eq!(sim.particles.len(), 400);
}

#[test]
fn static_bed_held_ten_seconds_neither_drifts_nor_heats() {
    let cfg = bed(
        "packing: {rest_mean_speed: 2.0e-5, rest_max_speed: 1.0e-3}\n",
        "{width: 0.12, height: 0.3, hopper_angle_deg: 30, orifice_width: 0.036}",
        300,
    );
    let (mut sim, _) = silo::pack::pack(&cfg, |_, _, _| {}).unwrap();
    let com = |s: &Simulation| s.particles.pos.iter().sum::<Vec3>() / s.particles.len() as f64;
    let c0 = com(&sim);
    let e0 = measure(&sim).total_energy();
    let mut hottest = 0.0f64;
    for _ in 0..100 {
        sim.advance(10_000).unwrap();
        hottest = hottest.max(measure(&sim).mean_speed);
    }
    let drift = (com(&sim) - c0).norm();
    let de = measure(&sim).total_energy() - e0;
    println!("10 s: centre of mass moved {drift:.3e} m, energy changed {de:.3e} J, hottest mean speed {hottest:.3e} m/s");
    // Creep of a settled bed: under a micrometre in 10 s; the energy can only
    // fall (damping), never rise; the mean speed stays at the noise floor.
    assert!(drift < 1e-6, "drift {drift}");
    assert!(de <= 1e-9, "the bed heated up by {de} J");
    assert!(hottest < 2e-5, "mean speed reached {hottest}");
}

#[test]
fn restart_in_the_middle_of_a_collision_continues_bit_for_bit() {
    let dir = std::env::temp_dir().join(format!("silo-midcollision-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = box_config(0.05, 0.2, 0.2, 0.9, 0.3, [0.0, 0.0, -9.81], 2);
    let start = || {
        sim_with(
            &cfg,
            vec![
                Vec3::new(0.025, 0.1, 0.05),
                Vec3::new(0.025, 0.1112, 0.0555),
            ],
            vec![Vec3::new(0.0, 0.4, 0.1), Vec3::new(0.0, -0.3, 0.0)],
        )
    };
    let mut straight = start();
    straight.advance(600).unwrap();
    let mut first = start();
    let mut n = 0;
    // Stop while the pair is in contact with a stretched tangential spring.
    while first.lists.pairs.iter().all(|s| s.spring == Vec3::zeros()) || n < 30 {
        first.advance(1).unwrap();
        n += 1;
        assert!(n < 500, "no collision");
    }
    assert!(first
        .contact_forces
        .pair_force
        .iter()
        .any(|f| f.force != Vec3::zeros()));
    let path = dir.join("mid.h5");
    write_checkpoint(&path, &checkpoint_of(&cfg, &first)).unwrap();
    let (_, mut resumed) = resume(read_checkpoint(&path).unwrap(), None, None).unwrap();
    resumed.advance(600 - n).unwrap();
    let bits = |s: &Simulation| -> Vec<u64> {
        let p = &s.particles;
        p.pos
            .iter()
            .chain(&p.vel)
            .chain(&p.omega)
            .flat_map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
            .collect()
    };
    assert_eq!(bits(&straight), bits(&resumed));
    assert_eq!(
        straight.lists.history(&straight.particles.id),
        resumed.lists.history(&resumed.particles.id)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn steps_just_below_the_bound_are_stable_and_just_above_are_refused() {
    let cfg = box_config(0.05, 0.2, 0.2, 0.9, 0.3, [0.0; 3], 2);
    let bound = stability_bound(&cfg).dt_max;
    // Just below: an oblique binary collision at 0.95 of the bound stays
    // finite and bounded (it rebounds, slower than it came).
    let mut c = cfg.clone();
    c.time.dt = 0.95 * bound;
    assert!(c.validate().is_ok());
    let mut sim = sim_with(
        &c,
        vec![Vec3::new(0.025, 0.1, 0.1), Vec3::new(0.025, 0.1121, 0.101)],
        vec![Vec3::new(0.0, 0.5, 0.0), Vec3::new(0.0, -0.5, 0.0)],
    );
    for _ in 0..200 {
        sim.advance(1).unwrap();
    }
    let speed: f64 = sim.particles.vel.iter().map(|v| v.norm()).sum();
    assert!(
        speed.is_finite() && speed > 0.1 && speed <= 1.0 + 1e-9,
        "speeds {speed}"
    );
    // Just above: refused, naming both numbers.
    let text = format!(
        "geometry:\n  depth: 0.05\n  profile: [[0.0, 0.2], [0.0, 0.0], [0.2, 0.0], [0.2, 0.2]]\nparticles: {{count: 2, diameter: 0.012, density: 2500}}\nmaterial: {{stiffness: 1.0e4, restitution: 0.9, friction: 0.3}}\ntime: {{dt: {}, end_time: 1.0}}\n",
        1.01 * bound
    );
    let e = Config::from_yaml(&text).unwrap_err().to_string();
    assert!(
        e.contains("above the stability bound") && e.contains(&format!("{:.4e}", bound)),
        "{e}"
    );
}
