//! Criterion benches of the step's kernels on a small packed bed (400
//! spheres, packed once outside the timing): a whole step, the force
//! evaluation alone (Hookean and Hertzian), a neighbour rebuild, and the log row's exact sums
//! (at a large step a 1 ms row comes every few steps, so its cost is a
//! share of the loop, not a rounding error).

use criterion::{criterion_group, criterion_main, Criterion};
use silo::config::Config;
use silo::step::{Phase, Simulation};
use std::hint::black_box;
use std::time::{Duration, Instant};

fn bed() -> (Config, Simulation) {
    let cfg = Config::from_yaml(
        "geometry:
  depth: 0.04
  silo: {width: 0.12, height: 0.3, hopper_angle_deg: 30, orifice_width: 0.036}
particles: {count: 400, diameter: 0.012, density: 2500}
material: {stiffness: 1.0e4, restitution: 0.9, friction: 0.3}
time: {dt: 1.0e-5, end_time: 1.0}
",
    )
    .expect("bench input is valid");
    let (sim, _) = silo::pack::pack(&cfg, |_, _, _| {}).expect("the bench bed packs");
    (cfg, sim)
}

/// Time `iters` calls of `f` on a one-thread pool (the loop runs inside the
/// pool, as the time loop of `silo` does).
fn on_one_thread(pool: &rayon::ThreadPool, iters: u64, mut f: impl FnMut() + Send) -> Duration {
    pool.install(|| {
        let t0 = Instant::now();
        for _ in 0..iters {
            f();
        }
        t0.elapsed()
    })
}

fn kernels(c: &mut Criterion) {
    let (cfg, packed) = bed();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a one-thread pool");
    let fresh = || {
        Simulation::resume(
            &cfg,
            Phase::Production,
            packed.scene().clone(),
            packed.snapshot(),
        )
    };
    let mut sim = fresh();
    c.bench_function("step (400 settled spheres, 1 thread)", |b| {
        b.iter_custom(|n| on_one_thread(&pool, n, || sim.advance(1).expect("stable")))
    });
    let mut sim = fresh();
    c.bench_function("forces: pairs + walls + sums", |b| {
        b.iter_custom(|n| on_one_thread(&pool, n, || sim.evaluate_forces(black_box(0.0))))
    });
    // The same bed under the Hertzian law (`material.contact_law`): one
    // more square root a contact; the ratio to the line above is its cost.
    let mut hertz_cfg = cfg.clone();
    hertz_cfg.material.contact_law = silo::config::ContactLaw::Hertzian;
    let mut sim = Simulation::resume(
        &hertz_cfg,
        Phase::Production,
        packed.scene().clone(),
        packed.snapshot(),
    );
    c.bench_function("forces: pairs + walls + sums, Hertzian law", |b| {
        b.iter_custom(|n| on_one_thread(&pool, n, || sim.evaluate_forces(black_box(0.0))))
    });
    let mut sim = fresh();
    c.bench_function("neighbour rebuild (grid, pairs, walls, springs)", |b| {
        b.iter_custom(|n| on_one_thread(&pool, n, || sim.rebuild()))
    });
    let mut sim = fresh();
    sim.advance(1).expect("stable");
    c.bench_function("diagnostics: the sums of one log row", |b| {
        b.iter_custom(|n| {
            on_one_thread(&pool, n, || {
                black_box(silo::diagnostics::measure(&sim));
            })
        })
    });
    let terms: Vec<f64> = (1..=100_000)
        .map(|i| (f64::from(i) * 0.618).sin() * 1e-3)
        .collect();
    c.bench_function("exact sum of 1e5 terms", |b| {
        b.iter(|| {
            black_box(
                terms
                    .iter()
                    .copied()
                    .collect::<silo::exact_sum::ExactSum>()
                    .value(),
            )
        })
    });
}

criterion_group!(benches, kernels);
criterion_main!(benches);
