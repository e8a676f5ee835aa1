//! The smoothed spectrum's fundamental test (`multitaper::detect`): it finds a
//! weak, jittered period in red noise that the raw periodogram's highest bin
//! does not show, and on red noise without one it fires no more often than
//! its stated false-alarm rate.

mod analysis_common;
use analysis_common::{gauss, rng, twice_integrated};
use silo::analysis::multitaper::{detect, sine_multitaper, DEFAULT_TAPERS};
use silo::analysis::spectrum::{fundamental, periodogram, PeakSpec, DEFAULT_MIN_BIN};

const DT: f64 = 1e-3;

/// AR(1) red noise x_k = phi x_{k-1} + e_k with unit-variance e.
fn red(seed: u64, n: usize, phi: f64) -> Vec<f64> {
    let e = gauss(&mut rng(seed), n);
    let mut x = 0.0;
    e.iter()
        .map(|v| {
            x = phi * x + v;
            x
        })
        .collect()
}

/// A period of `period` s whose phase diffuses (relative jitter `jitter` a
/// cycle), as the removal waves of a discharging bed do.
fn jittered(seed: u64, n: usize, period: f64, jitter: f64, amp: f64) -> Vec<f64> {
    let w = gauss(&mut rng(seed), n);
    let omega = 2.0 * std::f64::consts::PI / period;
    // Phase random walk with variance (2 pi jitter)^2 per period.
    let step = 2.0 * std::f64::consts::PI * jitter * (DT / period).sqrt();
    let mut phase = 0.0;
    w.iter()
        .map(|v| {
            phase += omega * DT + step * v;
            amp * phase.sin()
        })
        .collect()
}

fn test_band(n: usize) -> (usize, usize) {
    (DEFAULT_MIN_BIN, n / 2)
}

#[test]
fn a_weak_jittered_period_in_red_noise_is_found_where_the_raw_peak_is_not_evident() {
    // 30 s at 1 ms, like 10-40 s of the paper bed at 6000/min: a 0.3 s
    // period with 5 % jitter a cycle, amplitude 5, in AR(1) red noise of
    // standard deviation 10.
    let n = 30_000;
    let mut found = 0;
    let mut raw_evident = 0;
    let seeds = 10;
    for seed in 0..seeds {
        let r = red(100 + seed, n, 0.995);
        let p = jittered(200 + seed, n, 0.3, 0.05, 5.0);
        let x: Vec<f64> = r.iter().zip(&p).map(|(a, b)| a + b).collect();
        let (lo, hi) = test_band(n);
        let mt = sine_multitaper(&x, DT, DEFAULT_TAPERS);
        let d = detect(&mt, DEFAULT_TAPERS, lo, hi, 0.01).unwrap();
        let raw = fundamental(&periodogram(&x, DT), &PeakSpec::default()).unwrap();
        if d.evident {
            found += 1;
            assert!(
                (d.freq - 1.0 / 0.3).abs() <= 2.0 * d.resolution + 0.05,
                "seed {seed}: f* = {} Hz +- {}",
                d.freq,
                d.resolution
            );
        }
        if raw.evident {
            raw_evident += 1;
        }
        eprintln!(
            "seed {seed}: smoothed f* {:.3} ratio {:.2} / {:.2} p {:.1e}; raw f* {:.3} prominence {:.1} / {:.1}",
            d.freq, d.ratio, d.threshold, d.p_value, raw.freq, raw.prominence, raw.threshold
        );
    }
    // Measured: 9 of 10 found, the raw bin evident in 2 (7 and 1 with an
    // amplitude of 4; 8 tapers found 8 and 4).
    assert!(
        found >= 8,
        "smoothed test found the period in {found} of {seeds}"
    );
    assert!(
        raw_evident <= 4,
        "the raw highest bin was already evident in {raw_evident} of {seeds}: the case is not weak"
    );
}

#[test]
fn red_noise_alone_fires_at_most_at_the_stated_false_alarm_rate() {
    // 200 series at a 5 % global false-alarm rate: about 10 alarms expected
    // at most (the test is conservative on a falling spectrum); more than 22
    // is below 0.1 % likely if the rate were right.
    let n = 16_384;
    let alpha = 0.05;
    for phi in [0.9, 0.995] {
        let mut alarms = 0;
        for seed in 0..200 {
            let x = red(1000 + seed, n, phi);
            let (lo, hi) = test_band(n);
            let mt = sine_multitaper(&x, DT, DEFAULT_TAPERS);
            let d = detect(&mt, DEFAULT_TAPERS, lo, hi, alpha).unwrap();
            if d.evident {
                alarms += 1;
            }
        }
        assert!(alarms <= 22, "phi {phi}: {alarms} alarms in 200");
    }
}

#[test]
fn a_steep_spectrum_without_a_line_holds_no_evident_fundamental() {
    // Twice-integrated white noise, S ~ 1/f^4: the tapers' leakage and the
    // steep slope must not make a line.
    let n = 20_000;
    for seed in 0..20 {
        let x = twice_integrated(500 + seed, n);
        let (lo, hi) = test_band(n);
        let mt = sine_multitaper(&x, DT, DEFAULT_TAPERS);
        let d = detect(&mt, DEFAULT_TAPERS, lo, hi, 0.01).unwrap();
        assert!(
            !d.evident,
            "seed {seed}: f* {} ratio {} > {}",
            d.freq, d.ratio, d.threshold
        );
    }
}

#[test]
fn a_clean_line_is_placed_within_its_resolution() {
    let n = 100_000;
    let f0 = 0.122;
    let noise = gauss(&mut rng(7), n);
    let x: Vec<f64> = (0..n)
        .map(|k| (2.0 * std::f64::consts::PI * f0 * k as f64 * DT).sin() + 0.5 * noise[k])
        .collect();
    let mt = sine_multitaper(&x, DT, DEFAULT_TAPERS);
    let d = detect(&mt, DEFAULT_TAPERS, DEFAULT_MIN_BIN, n / 2, 0.01).unwrap();
    assert!(d.evident);
    assert!(
        (d.freq - f0).abs() <= d.resolution,
        "{} +- {}",
        d.freq,
        d.resolution
    );
    assert_eq!(d.dof, 2.0 * DEFAULT_TAPERS as f64);
}
