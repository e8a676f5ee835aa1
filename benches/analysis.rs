//! Speed of `silo-tools spectra` on the size the issue names: a 200 s log
//! sampled every 1e-3 s (200 001 rows, all 14 columns), target under 2 s.
//!
//! The log is built and written outside the timed region; the timed part is
//! what the command does: read the file, parse it, window, derivatives,
//! correlations, ACF and spectra by FFT, fundamentals, regime.
//! Run: `cargo bench --bench analysis`.

use criterion::{criterion_group, criterion_main, Criterion};
use rand::{RngExt, SeedableRng};
use silo::analysis::report::{analyse, SpectraSpec};
use silo::analysis::series::{read_log, WindowSpec};
use std::fmt::Write;
use std::hint::black_box;

fn paper_sized_log() -> String {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(200);
    let mut s = String::from("# silo 0.1.0\n# rate_per_min=600\n# dt=1e-5\n");
    s.push_str("t,mean_force,mean_force_pp,mean_force_wall,mean_speed,ke_trans,ke_rot,contacts_pp,contacts_wall,max_overlap_d,removed,inserted,queued,rebuilds\n");
    for k in 0..=200_000_u32 {
        let t = f64::from(k) * 1e-3;
        let f = 2.0
            + 0.05 * (2.0 * std::f64::consts::PI * 0.122 * t).sin()
            + 0.01 * (rng.random::<f64>() - 0.5);
        let v = 0.002 + 5e-4 * (rng.random::<f64>() - 0.5);
        let _ = writeln!(
            s,
            "{t:.3},{f:.9e},{f:.9e},{:.9e},{v:.9e},{:.9e},{:.9e},71500,2100,{:.6e},{},{},0,{}",
            0.1 * f,
            0.5 * v * v,
            0.01 * v * v,
            1e-3,
            k / 100,
            k / 100,
            k / 1000
        );
    }
    s
}

fn bench(c: &mut Criterion) {
    let dir = std::env::temp_dir().join("silo-bench-analysis");
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("log.csv");
    std::fs::write(&path, paper_sized_log()).expect("write bench log");
    let mut g = c.benchmark_group("spectra_200s_log_1ms");
    g.sample_size(20);
    g.bench_function("read_and_analyse_window_t_gt_100", |b| {
        b.iter(|| {
            let log = read_log(black_box(&path)).expect("bench log parses");
            black_box(analyse(&log, &SpectraSpec::default()).expect("analysis runs"));
        })
    });
    let whole = SpectraSpec {
        window: WindowSpec {
            from: 0.0,
            ..WindowSpec::default()
        },
        ..SpectraSpec::default()
    };
    g.bench_function("read_and_analyse_whole_log", |b| {
        b.iter(|| {
            let log = read_log(black_box(&path)).expect("bench log parses");
            black_box(analyse(&log, &whole).expect("analysis runs"));
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
