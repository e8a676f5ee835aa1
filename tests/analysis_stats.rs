//! Moments and the Pearson correlation (paper Eq. 6) on constructed data.

mod analysis_common;
use analysis_common::{gauss, rng};
use silo::analysis::stats::{mean, median, pearson, std_dev};

#[test]
fn moments_of_a_small_exact_case() {
    let x = [1.0, 2.0, 3.0, 4.0];
    assert_eq!(mean(&x), 2.5);
    // Population variance: (2.25 + 0.25 + 0.25 + 2.25) / 4 = 1.25, exact in binary.
    assert_eq!(std_dev(&x), 1.25_f64.sqrt());
    assert_eq!(median(&x), 2.5);
    assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
}

#[test]
fn pearson_of_exact_linear_relations() {
    let a = [1.0, 2.0, 4.0, 8.0];
    let b: Vec<f64> = a.iter().map(|v| 3.0 * v - 1.0).collect();
    let c: Vec<f64> = a.iter().map(|v| -0.5 * v).collect();
    // Exact linear maps: only round-off separates the result from +-1.
    assert!((pearson(&a, &b) - 1.0).abs() < 1e-14);
    assert!((pearson(&a, &c) + 1.0).abs() < 1e-14);
    assert!(
        pearson(&a, &[1.0, 1.0, 1.0, 1.0]).is_nan(),
        "constant series has no correlation"
    );
    assert!(
        pearson(&a, &b[..3]).is_nan(),
        "length mismatch is undefined, not truncated"
    );
}

#[test]
fn constructed_correlation_is_recovered_within_0_02() {
    // b = rho a + sqrt(1 - rho^2) e has correlation rho with a. The estimate has
    // standard error (1 - rho^2) / sqrt(n) <= 1/sqrt(1e5) = 0.003, so 0.02 is
    // more than 6 standard errors: a failure is a bug, not bad luck.
    let n = 100_000;
    for (seed, rho) in [
        (60_u64, 0.49),
        (61, -0.19),
        (62, 0.70),
        (63, 0.0),
        (64, -0.95),
    ] {
        let mut r = rng(seed);
        let a = gauss(&mut r, n);
        let e = gauss(&mut r, n);
        let b: Vec<f64> = (0..n)
            .map(|k| 5.0 + 0.1 * (rho * a[k] + (1.0 - rho * rho).sqrt() * e[k]))
            .collect();
        let est = pearson(&a, &b);
        assert!((est - rho).abs() < 0.02, "rho {rho}: estimate {est}");
    }
}

#[test]
fn detrending_removes_a_straight_line_and_keeps_the_rest() {
    use silo::analysis::stats::detrended;
    let n = 101;
    let wave: Vec<f64> = (0..n)
        .map(|k| (2.0 * std::f64::consts::PI * k as f64 / 20.0).sin())
        .collect();
    let line: Vec<f64> = (0..n).map(|k| 3.0 - 0.25 * k as f64).collect();
    let x: Vec<f64> = wave.iter().zip(&line).map(|(w, l)| w + l).collect();
    let d = detrended(&x);
    // A line alone goes to zero.
    assert!(detrended(&line).iter().all(|v| v.abs() < 1e-12));
    // The wave comes back but for its own (small) least-squares line.
    let wd = detrended(&wave);
    for k in 0..n {
        assert!((d[k] - wd[k]).abs() < 1e-10);
    }
    assert_eq!(detrended(&[5.0]), vec![0.0]);
}
