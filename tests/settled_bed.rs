//! A bed settled under gravity with no discharge stays at rest, and packing
//! is deterministic for a seed.

mod common;

use silo::diagnostics::measure;

fn small_bed(seed: u64) -> silo::config::Config {
    common::silo_config(
        common::SMALL_SILO,
        400,
        &format!("packing: {{rest_mean_speed: 2.0e-5, rest_max_speed: 1.0e-3}}\nseed: {seed}\n"),
    )
}

#[test]
fn settled_bed_stays_at_rest() {
    let cfg = small_bed(3);
    let (mut sim, stats) = silo::pack::pack(&cfg, |_, _, _| {}).unwrap();
    println!("{stats:?}");
    // A random loose-to-dense packing of frictional spheres: solid fraction
    // between random loose (0.55 less wall loss) and random close (0.64),
    // 4 to 6 contacts per particle.
    assert!(
        stats.bulk_fraction > 0.5 && stats.bulk_fraction < 0.64,
        "{stats:?}"
    );
    assert!(
        stats.coordination > 3.5 && stats.coordination < 6.0,
        "{stats:?}"
    );
    // Overlaps: with k_n = 1e4 N/m the bed's own weight gives a median near
    // 0.1 % of d and a tail of force chains at ~10x the median, so 1 % of d
    // cannot hold at this stiffness; 2 % bounds this 0.16 m bed.
    assert!(stats.max_overlap_d < 0.02, "{stats:?}");
    assert!(
        stats.bed_height > 0.1 && stats.bed_height < 0.2,
        "{stats:?}"
    );
    let mut speeds = Vec::new();
    for _ in 0..30 {
        sim.advance(1000).unwrap();
        speeds.push(measure(&sim).mean_speed);
    }
    println!("mean speeds every 0.01 s: {speeds:?}");
    // Issue's bound: the mean speed decays below 1e-5 m/s and stays there
    // (here: over the last 0.15 s of 0.3 s of production steps).
    assert!(speeds[15..].iter().all(|&v| v < 1e-5), "{speeds:?}");
    for p in &sim.particles.pos {
        assert!(
            sim.scene().contains(p),
            "particle outside the walls at {p:?}"
        );
    }
}

#[test]
fn packing_is_deterministic_for_a_seed_and_differs_between_seeds() {
    let a = silo::pack::pack(&small_bed(5), |_, _, _| {}).unwrap().0;
    let b = silo::pack::pack(&small_bed(5), |_, _, _| {}).unwrap().0;
    let c = silo::pack::pack(&small_bed(6), |_, _, _| {}).unwrap().0;
    let bits = |s: &silo::step::Simulation| -> Vec<u64> {
        s.particles
            .pos
            .iter()
            .flat_map(|p| p.iter().map(|v| v.to_bits()).collect::<Vec<_>>())
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_ne!(bits(&a), bits(&c));
}

/// `small_bed(3)`'s scene `copies` times as deep with `copies` times the
/// spheres (and `diameter`).
fn deep_bed(copies: usize, count: usize, diameter: f64) -> silo::config::Config {
    let mut cfg = small_bed(3);
    cfg.geometry.depth = cfg.geometry.depth.map(|d| d * copies as f64);
    cfg.particles.count = count;
    cfg.particles.diameter = diameter;
    cfg
}

#[test]
fn a_tiled_bed_repeats_a_settled_bed_through_the_depth_and_comes_to_rest() {
    let cfg = small_bed(3);
    let (bed, _) = silo::pack::pack(&cfg, |_, _, _| {}).unwrap();
    let dir = std::env::temp_dir().join(format!("silo-tile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let src = dir.join("bed.h5");
    silo::io::write_checkpoint(&src, &silo::restart::checkpoint_of(&cfg, &bed)).unwrap();
    let input = dir.join("deep.yaml");
    let deep = deep_bed(3, 1200, 0.012);
    // The tiled spheres start in grid order: copies that touch across an
    // inner plane are 400 apart in the tiling, and the chunk arrays laid
    // out for them reach across those 400.
    let start = silo::pack::start_tiled(&deep, &input, &src).unwrap();
    let mut tiled = start.snapshot();
    let mut order: Vec<u32> = (0..1200).collect();
    order.sort_by_key(|&k| tiled.particles.id[k as usize]);
    tiled
        .particles
        .permute(&order, &mut silo::particles::PermuteScratch::default());
    tiled.ref_pos = order.iter().map(|&k| tiled.ref_pos[k as usize]).collect();
    let as_tiled = silo::step::Simulation::resume(
        &deep,
        silo::step::Phase::Packing,
        start.scene().clone(),
        tiled,
    );
    let in_cell_order = |s: &silo::step::Simulation| {
        let cells = &s.lists.grid.cell_of;
        cells.len() == 1200 && cells.windows(2).all(|w| w[0] <= w[1])
    };
    assert!(in_cell_order(&start) && !in_cell_order(&as_tiled));
    let (entries, tiled_entries) = (
        start.contact_forces.chunk_sums.sums.len(),
        as_tiled.contact_forces.chunk_sums.sums.len(),
    );
    println!("chunk arrays: {entries} entries in grid order, {tiled_entries} as tiled");
    assert!(entries < tiled_entries, "{entries} against {tiled_entries}");
    let (mut sim, stats) = silo::pack::pack_tiled(&deep, &input, &src, |_, _, _| {}).unwrap();
    println!("{stats:?}");
    // Every id once, every sphere inside the deep bed's walls.
    let mut ids = sim.particles.id.clone();
    ids.sort_unstable();
    assert_eq!(ids, (0..1200).collect::<Vec<u32>>());
    for p in &sim.particles.pos {
        assert!(sim.scene().contains(p), "outside the walls at {p:?}");
    }
    // Without the inner planes' friction the deep bed sits no looser and no
    // higher than the source bed, and still a random packing.
    let source = silo::pack::bed_stats(&bed);
    assert!(
        stats.bulk_fraction >= source.bulk_fraction - 0.005 && stats.bulk_fraction < 0.64,
        "{stats:?} {source:?}"
    );
    assert!(
        stats.bed_height <= source.bed_height + 1e-3,
        "{stats:?} {source:?}"
    );
    assert!(
        stats.coordination > 3.5 && stats.coordination < 6.0,
        "{stats:?}"
    );
    // Spheres of every copy cross the old inner planes only by settling,
    // not wholesale: each copy's mean x stays inside its own third.
    let d = cfg.geometry.depth.expect("an extruded bed");
    for k in 0..3u32 {
        let xs: Vec<f64> = (0..sim.particles.len())
            .filter(|&i| sim.particles.id[i] / 400 == k)
            .map(|i| sim.particles.pos[i].x)
            .collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        assert!(
            (mean - (k as f64 + 0.5) * d).abs() < 0.25 * d,
            "copy {k}: mean x {mean}"
        );
    }
    // And it is at rest: production steps keep it so.
    for _ in 0..10 {
        sim.advance(1000).unwrap();
    }
    assert!(
        measure(&sim).mean_speed < 1e-4,
        "{}",
        measure(&sim).mean_speed
    );
    // What does not tile is refused, naming the field.
    for (bad, why) in [
        (
            deep_bed(3, 1100, 0.012),
            "particles.count 1100 is not 3 copies of the 400",
        ),
        (deep_bed(3, 1200, 0.010), "`particles.diameter` differs"),
        (
            {
                let mut c = deep_bed(3, 1200, 0.012);
                c.geometry.depth = Some(2.5 * d);
                c
            },
            "not a whole multiple",
        ),
    ] {
        let e = silo::pack::start_tiled(&bad, &input, &src).err().unwrap();
        assert!(e.contains(why), "{e}");
    }
    // A run's checkpoint (recirculating) is not a settled bed.
    let (flowing, mut run) =
        silo::restart::resume(silo::restart::checkpoint_of(&cfg, &bed), Some(6000.0), None)
            .unwrap();
    run.advance(10).unwrap();
    let ran = dir.join("run.h5");
    silo::io::write_checkpoint(&ran, &silo::restart::checkpoint_of(&flowing, &run)).unwrap();
    let e = silo::pack::start_tiled(&deep, &input, &ran).err().unwrap();
    assert!(e.contains("a production checkpoint"), "{e}");
    let e = silo::pack::start_tiled(&deep, &input, &input)
        .err()
        .unwrap();
    assert!(e.contains("deep.yaml"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `packing.drag_time`: a sphere falling clear of everything loses speed
/// as the discrete drag says, v after K chunks of n steps = -g n dt (f +
/// f^2 + ... + f^K) with f = exp(-n dt / tau), and nears the terminal
/// speed g tau; the settle gives up at `max_time` with the bed kept.
#[test]
fn a_drag_while_settling_caps_a_free_fall_at_g_tau() {
    use silo::math::Vec3;
    use silo::particles::Particles;
    use silo::step::{Phase, Simulation};
    let (tau, dt): (f64, f64) = (0.05, 5.0e-5);
    let cfg = common::silo_config(
        common::SMALL_SILO,
        1,
        &format!("packing: {{dt: {dt}, drag_time: {tau}, max_time: 0.3}}\n"),
    );
    // Walls raised to 20 m: 0.31 s of fall at under 0.5 m/s touches nothing.
    let scene = cfg.scene().unwrap().with_top(20.0);
    let start = Particles::at_rest(vec![Vec3::new(0.02, 0.06, 10.0)]);
    let mut sim = Simulation::new(&cfg, Phase::Packing, scene, start);
    let mut at = silo::state::Settling::fresh(&sim, std::time::Instant::now());
    let failed = silo::pack::settle(
        &cfg,
        &mut sim,
        &mut at,
        |_, _, _| {},
        &mut silo::pack::KeepNothing,
    );
    // Not at rest, and the message says which sphere and where.
    let e = failed
        .expect_err("a falling sphere is not at rest")
        .to_string();
    assert!(
        e.contains("packing.max_time = 0.3 s")
            && e.contains("the fastest, id 0, at 4.77")
            && e.contains("r = 0.0632 m from the z axis, touching 0 spheres and 0 walls")
            && e.contains("1 spheres above packing.rest_max_speed = 0.01 m/s, 1 of the 1 fastest touching nothing"),
        "{e}"
    );
    let steps = sim.steps_taken();
    let n = (tau / (20.0 * dt)).floor() as u64;
    assert_eq!(steps % n, 0, "{steps} steps in chunks of {n}");
    let chunks = (steps / n) as i32;
    let f = (-(n as f64) * dt / tau).exp();
    let g = 9.81;
    let expected = -g * n as f64 * dt * f * (1.0 - f.powi(chunks)) / (1.0 - f);
    let v = sim.particles.vel[0];
    println!(
        "{steps} steps: v_z = {} m/s, the discrete drag's {expected}, g tau = {}",
        v.z,
        g * tau
    );
    assert!(((v.z - expected) / expected).abs() < 1e-9);
    assert!(v.x == 0.0 && v.y == 0.0);
    assert!((v.z.abs() - g * tau).abs() < 0.03 * g * tau, "near g tau");
}
