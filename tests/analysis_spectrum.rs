//! Spectral analysis against constructed series: a sinusoid in noise, white
//! noise, and the FFT fast paths against the naive O(n^2) oracles.

mod analysis_common;
use analysis_common::{gauss, rng, twice_integrated};
use silo::analysis::spectrum::{
    acf, acf_naive, ccf, ccf_naive, fundamental, periodogram, periodogram_naive,
    white_noise_threshold, PeakSpec,
};

const DT: f64 = 0.01;
const N: usize = 10_000; // 100 s, the paper's stationary window; bins of 0.01 Hz

#[test]
fn sinusoid_at_0122_hz_in_noise_is_found_within_one_bin_and_evident() {
    let noise = gauss(&mut rng(122), N);
    let x: Vec<f64> = (0..N)
        .map(|k| 0.5 * (2.0 * std::f64::consts::PI * 0.122 * k as f64 * DT).sin() + noise[k])
        .collect();
    let s = periodogram(&x, DT);
    let f = fundamental(&s, &PeakSpec::default()).expect("band is not empty");
    // One bin: the frequency grid is k / (n dt); 0.122 Hz falls between bins.
    assert!((f.freq - 0.122).abs() <= s.df, "f* = {} Hz", f.freq);
    assert!((f.period - 1.0 / 0.122).abs() < 1.0, "T* = {}", f.period);
    // Expected prominence ~ A^2 n / (4 sigma^2) ln2 ~ 400 with sinc loss; the white-noise
    // 1 % level is ~19: demand 5x that so a real regression (leakage, wrong
    // normalisation of the background) fails.
    assert!(f.evident);
    assert!(
        f.prominence > 5.0 * f.threshold,
        "prominence {}",
        f.prominence
    );
}

#[test]
fn white_noise_has_no_evident_fundamental() {
    for seed in [1_u64, 2, 3, 4, 5] {
        let x = gauss(&mut rng(seed), N);
        let s = periodogram(&x, DT);
        let f = fundamental(&s, &PeakSpec::default()).expect("band is not empty");
        // The threshold is the 1 % false-alarm level; these five seeds are below it.
        assert!(
            !f.evident,
            "seed {seed}: prominence {} > {}",
            f.prominence, f.threshold
        );
        // And not close to it by accident of one bin: expected max ~ (ln M + 0.58)/ln 2 ~ 13.
        assert!(
            f.prominence < 0.9 * f.threshold,
            "seed {seed}: {}",
            f.prominence
        );
    }
}

#[test]
fn white_noise_threshold_matches_its_formula() {
    // ln(100 M) / ln 2 for M = 5000 bins: 13.12 / 0.693 = 18.93.
    assert!((white_noise_threshold(5000) - 18.93).abs() < 0.01);
}

#[test]
fn acf_of_white_noise_is_close_to_a_delta() {
    let x = gauss(&mut rng(7), N);
    let r = acf(&x);
    assert_eq!(r.len(), N);
    assert!((r[0] - 1.0).abs() < 1e-12, "rho(0) = {}", r[0]);
    // rho(k) for k >= 1 has standard error 1/sqrt(N) = 0.01; 5 standard errors
    // over 200 lags is exceeded with probability ~1e-4.
    let worst = r[1..200].iter().map(|v| v.abs()).fold(0.0, f64::max);
    assert!(worst < 0.05, "max |rho(k>0)| = {worst}");
}

#[test]
fn acf_fft_matches_direct_sum() {
    // Odd and prime lengths exercise RustFFT's mixed-radix and Bluestein paths.
    for n in [1_usize, 2, 17, 500, 997] {
        let x = gauss(&mut rng(n as u64), n);
        let (a, b) = (acf(&x), acf_naive(&x));
        for k in 0..n {
            // Round-off of an FFT of length ~2n on O(1) data: ~1e-15 n log n.
            assert!(
                (a[k] - b[k]).abs() < 1e-10,
                "n {n} lag {k}: {} vs {}",
                a[k],
                b[k]
            );
        }
    }
}

#[test]
fn periodogram_fft_matches_direct_dft_and_parseval() {
    for n in [16_usize, 101, 600, 997] {
        let x = gauss(&mut rng(1000 + n as u64), n);
        let (a, b) = (periodogram(&x, DT), periodogram_naive(&x, DT));
        assert_eq!(a.power.len(), b.power.len());
        let scale = a.power.iter().cloned().fold(0.0, f64::max);
        for k in 0..a.power.len() {
            assert!(
                (a.power[k] - b.power[k]).abs() < 1e-10 * scale,
                "n {n} bin {k}: {} vs {}",
                a.power[k],
                b.power[k]
            );
        }
        // Parseval: sum over all n two-sided bins of S df equals the variance.
        // One-sided storage: bins 1..ceil(n/2)-1 count twice (and Nyquist once for even n).
        let mut total = 0.0;
        for (k, p) in a.power.iter().enumerate() {
            let twice = k > 0 && !(n % 2 == 0 && k == n / 2);
            total += if twice { 2.0 * p } else { *p };
        }
        let var = a.variance;
        assert!(
            (total * a.df - var).abs() < 1e-10 * var,
            "n {n}: {} vs {var}",
            total * a.df
        );
    }
}

#[test]
fn spectrum_is_fourier_transform_of_the_biased_acf() {
    // Paper Eq. 11: S = FT of C. For the biased ACF, sum over lags -(n-1)..(n-1)
    // of C(k) e^{-2 pi i f k dt} dt equals the periodogram exactly.
    let n = 256;
    let x = gauss(&mut rng(11), n);
    let r = acf_naive(&x);
    let s = periodogram(&x, DT);
    for bin in [1_usize, 5, 40, 128] {
        let f = s.freq(bin);
        let mut sum = r[0];
        for (k, c) in r.iter().enumerate().skip(1) {
            sum += 2.0 * c * (2.0 * std::f64::consts::PI * f * k as f64 * DT).cos();
        }
        let from_acf = sum * DT * s.variance;
        assert!(
            (from_acf - s.power[bin]).abs() < 1e-10 * s.power[bin].max(1e-300) + 1e-14,
            "bin {bin}"
        );
    }
}

#[test]
fn band_limits_are_respected() {
    let noise = gauss(&mut rng(3), N);
    let x: Vec<f64> = (0..N)
        .map(|k| (2.0 * std::f64::consts::PI * 0.122 * k as f64 * DT).sin() + 0.3 * noise[k])
        .collect();
    let s = periodogram(&x, DT);
    let spec = PeakSpec {
        f_min: Some(1.0),
        ..PeakSpec::default()
    };
    let f = fundamental(&s, &spec).expect("band is not empty");
    assert!(f.freq >= 1.0, "f* = {} below f_min", f.freq);
    assert!(!f.evident, "noise above 1 Hz should hold no fundamental");
}

#[test]
fn steep_red_spectrum_without_a_line_has_no_evident_fundamental() {
    // Twice-integrated white noise has S ~ 1/f^4 with no line. The highest bin
    // in the band is then at its low edge; a background taken only above it
    // would make that edge look like a peak. Several seeds, since this guards
    // a systematic bias rather than a rare fluctuation.
    for seed in [40_u64, 41, 42, 43] {
        let x = twice_integrated(seed, N);
        let s = periodogram(&x, DT);
        for f_min in [None, Some(0.5), Some(5.0)] {
            // A band starting on the slope puts the highest bin at its edge.
            let spec = PeakSpec {
                f_min,
                ..PeakSpec::default()
            };
            let f = fundamental(&s, &spec).expect("band is not empty");
            assert!(
                !f.evident,
                "seed {seed} f_min {f_min:?}: f* {} prominence {} > {}",
                f.freq, f.prominence, f.threshold
            );
            // The left side is the higher one on a falling spectrum: prominence ~ 1 or less,
            // far below any threshold, rather than merely below 22.
            assert!(
                f.prominence < 5.0,
                "seed {seed} f_min {f_min:?}: prominence {}",
                f.prominence
            );
        }
    }
}

#[test]
fn background_sides_are_the_octave_medians_less_the_guard_bins() {
    use silo::analysis::spectrum::{background_sides, Spectrum};
    // S_k = k makes each median the middle bin index of its side.
    let s = Spectrum {
        df: 0.01,
        power: (0..100).map(|k| k as f64).collect(),
        variance: 1.0,
    };
    // k = 20: left bins 10..=17 (median 13.5), right 23..=40 (median 31.5).
    assert_eq!(background_sides(&s, 20), (Some(13.5), Some(31.5)));
    // k = 6: left min(3, 1) = 1 ..= 3 (median 2), right 9 ..= 12 (median 10.5).
    assert_eq!(background_sides(&s, 6), (Some(2.0), Some(10.5)));
    // k = 2: no room on the left; k = 98: the right side would start at bin 101, past bin 99.
    assert_eq!(background_sides(&s, 2).0, None);
    assert_eq!(background_sides(&s, 98).1, None);
}

#[test]
fn ccf_matches_the_direct_sum() {
    for n in [2_usize, 17, 500, 997] {
        let a = gauss(&mut rng(n as u64), n);
        let b = gauss(&mut rng(n as u64 + 1000), n);
        for m in [0, 1, n / 3, n - 1, n + 5] {
            let (f, d) = (ccf(&a, &b, m), ccf_naive(&a, &b, m));
            assert_eq!(f.len(), 2 * m.min(n - 1) + 1);
            for (k, (x, y)) in f.iter().zip(&d).enumerate() {
                assert!((x - y).abs() < 1e-10, "n {n} m {m} index {k}: {x} vs {y}");
            }
        }
    }
    // A series with itself: the ACF, mirrored.
    let x = gauss(&mut rng(3), 300);
    let (c, r) = (ccf(&x, &x, 40), acf(&x));
    for l in 0..=40 {
        assert!((c[40 + l] - r[l]).abs() < 1e-12 && (c[40 - l] - r[l]).abs() < 1e-12);
    }
}

#[test]
fn the_force_speed_ccf_finds_the_lags_it_was_built_with() {
    // <V> red noise; <F> falls 0.2 s after <V> rises and comes back, at
    // half the size, 0.8 s after: lowest at L = +0.2 s, highest at +0.8 s.
    let n = 20_000;
    let e = gauss(&mut rng(8), n);
    let mut b = vec![0.0; n];
    for i in 1..n {
        b[i] = 0.5 * b[i - 1] + e[i];
    }
    let force: Vec<f64> = (0..n)
        .map(|i| 10.0 - b[i.saturating_sub(20)] + 0.5 * b[i.saturating_sub(80)])
        .collect();
    let speed: Vec<f64> = b.iter().map(|v| 1.0 + 0.1 * v).collect();
    let t = analysis_common::times(n, DT);
    let text = analysis_common::log_text(&[], &t, &force, &speed);
    let log = silo::analysis::series::parse_log(&text, "built").unwrap();
    let spec = silo::analysis::report::SpectraSpec {
        ccf_max_lag: 1.5,
        ..Default::default()
    };
    let c = silo::analysis::report::analyse(&log, &spec)
        .unwrap()
        .report
        .force_speed_ccf;
    assert!((c.lowest.lag - 0.2).abs() < 1e-9, "{c:?}");
    assert!((c.highest.lag - 0.8).abs() < 1e-9, "{c:?}");
    // -1 / sqrt(1.25) and 0.5 / sqrt(1.25), within the estimate's noise.
    assert!((c.lowest.value + 0.894).abs() < 0.03, "{c:?}");
    assert!((c.highest.value - 0.447).abs() < 0.03, "{c:?}");
    assert_eq!(c.lowest.subwindow_lags, vec![0.2; 4]);
    assert!((c.max_lag - 1.5).abs() < 1e-9);
}
