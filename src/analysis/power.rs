//! How strong a line the fundamental test would find: its detection power.
//!
//! "No line evident" is only a statement about a flow when the test could
//! have found one. The power here is measured on the run's own series, not
//! on an idealised noise: a sine A sin(2 pi f t + phi) is added to the
//! window, the smoothed spectrum is made and tested exactly as `spectra`
//! does, and the line counts as found when the test calls a fundamental
//! evident within its resolution of f (`Detection::covers`). The detectable share of the variance
//! is the smallest A^2 / 2 / var(x) found at `level` of `phases` equally
//! spaced phases, bracketed by bisection in log A^2.
//!
//! The tapered transforms are linear in the series, so the sine's are made
//! once (its sine and cosine parts) and only summed with the run's for each
//! amplitude and phase: the same spectrum as `sine_multitaper` of the sum,
//! without an FFT per trial.

use super::multitaper::detect;
use super::report::SpectraSpec;
use super::spectrum::{side_medians, Spectrum};
use super::stats::mean;
use rustfft::{num_complex::Complex, FftPlanner};
use serde::Serialize;

/// The detection power at one frequency.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LinePower {
    /// Frequency of the injected sine, Hz.
    pub freq: f64,
    /// Smallest share of the series' variance (A^2 / 2 / var) that the test
    /// finds; None when even a sine holding the whole variance is not found
    /// (f outside the band, or beside a stronger line).
    pub fraction: Option<f64>,
    /// The test's own statistic at f on the run's series, nothing added:
    /// the smoothed spectrum's highest bin within the resolution of f over
    /// its background (the ratio `spectra` tests its fundamental by). None
    /// outside the band.
    pub ratio: Option<f64>,
    /// Phases tried, and the share of them at which it must be found.
    pub phases: usize,
    pub level: f64,
}

/// Bisection steps in ln(A^2): the share to a factor e^(ln(1e6) / 2^10),
/// 1.4 %, at the end. Each step is a full test per phase, over the whole
/// band: on a 1 ms log searched to its Nyquist frequency that is seconds a
/// series, on the declared 9 Hz band a fraction of one.
const STEPS: usize = 10;

/// Smallest share searched: a line this weak is below any spectrum's noise.
const FRACTION_FLOOR: f64 = 1e-6;

/// The detection power of `spec`'s line test (its tapers, band and
/// false-alarm rate) on the series `x` sampled every `dt`, at each
/// frequency of `freqs`.
pub fn detection_power(
    x: &[f64],
    dt: f64,
    spec: &SpectraSpec,
    freqs: &[f64],
    phases: usize,
    level: f64,
) -> Vec<LinePower> {
    let (tapers, band, false_alarm) = (spec.tapers, &spec.peak, spec.false_alarm);
    let n = x.len();
    let k_max = tapers.max(1);
    let mut planner = FftPlanner::new();
    let fft = planner.plan_fft_forward(n.max(1));
    let norm = (2.0 / (n as f64 + 1.0)).sqrt();
    let tapered = |y: &[f64]| -> Vec<Vec<Complex<f64>>> {
        let m = mean(y);
        (1..=k_max)
            .map(|k| {
                let w = std::f64::consts::PI * k as f64 / (n as f64 + 1.0);
                let mut b: Vec<Complex<f64>> = y
                    .iter()
                    .enumerate()
                    .map(|(i, v)| Complex::new(norm * (w * (i as f64 + 1.0)).sin() * (v - m), 0.0))
                    .collect();
                fft.process(&mut b);
                b
            })
            .collect()
    };
    let base = tapered(x);
    let var = {
        let m = mean(x);
        x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n.max(1) as f64
    };
    let bins = n / 2 + 1;
    let df = 1.0 / (n as f64 * dt);
    let (k_lo, k_hi) = band.bins(df, bins);
    // The test reads no bin above an octave over the band (its upper
    // background) and a few guards: the spectrum is made up to there.
    let guard = tapers.max(1) + 1;
    let bins = bins.min(2 * k_hi + 4 * guard + 8);
    let spectrum_of = |a: f64, b: f64, ts: &[Vec<Complex<f64>>], tc: &[Vec<Complex<f64>>]| {
        let mut power = vec![0.0; bins];
        for k in 0..k_max {
            let x = &base[k];
            if ts.is_empty() {
                for (j, q) in power.iter_mut().enumerate() {
                    *q += x[j].norm_sqr();
                }
            } else {
                let (s, c) = (&ts[k], &tc[k]);
                for (j, q) in power.iter_mut().enumerate() {
                    *q += (x[j] + s[j] * a + c[j] * b).norm_sqr();
                }
            }
        }
        let scale = dt / k_max as f64;
        power.iter_mut().for_each(|q| *q *= scale);
        Spectrum {
            df,
            power,
            variance: var,
        }
    };
    let own = spectrum_of(0.0, 0.0, &[], &[]);
    freqs
        .iter()
        .map(|&f| {
            let ratio = ratio_at(&own, f, guard, k_lo, k_hi);
            let omega = 2.0 * std::f64::consts::PI * f * dt;
            let sin: Vec<f64> = (0..n).map(|i| (omega * i as f64).sin()).collect();
            let cos: Vec<f64> = (0..n).map(|i| (omega * i as f64).cos()).collect();
            let (ts, tc) = (tapered(&sin), tapered(&cos));
            let found_at = |fraction: f64| -> bool {
                let amp = (2.0 * fraction * var).sqrt();
                let need = (level * phases as f64).ceil() as usize;
                let mut found = 0;
                for p in 0..phases {
                    let phi = 2.0 * std::f64::consts::PI * p as f64 / phases as f64;
                    let (a, b) = (amp * phi.cos(), amp * phi.sin());
                    let s = spectrum_of(a, b, &ts, &tc);
                    if detect(&s, tapers, k_lo, k_hi, false_alarm)
                        .is_some_and(|d| d.evident && d.covers(f))
                    {
                        found += 1;
                        if found >= need {
                            return true;
                        }
                    }
                    if found + (phases - p - 1) < need {
                        return false;
                    }
                }
                found >= need
            };
            let fraction = if n < 2 || var <= 0.0 || !found_at(1.0) {
                None
            } else if found_at(FRACTION_FLOOR) {
                Some(FRACTION_FLOOR)
            } else {
                let (mut lo, mut hi) = (FRACTION_FLOOR.ln(), 0.0f64);
                for _ in 0..STEPS {
                    let mid = 0.5 * (lo + hi);
                    if found_at(mid.exp()) {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                Some(hi.exp())
            };
            LinePower {
                freq: f,
                fraction,
                ratio,
                phases,
                level,
            }
        })
        .collect()
}

/// The smoothed spectrum's highest bin within the resolution (guard / 2
/// bins) of `f`, over the higher of its side medians; None outside the
/// band [k_lo, k_hi] or without a background on both sides.
fn ratio_at(s: &Spectrum, f: f64, guard: usize, k_lo: usize, k_hi: usize) -> Option<f64> {
    let centre = (f / s.df).round() as usize;
    if centre < k_lo || centre > k_hi {
        return None;
    }
    let half = guard / 2;
    let lo = centre.saturating_sub(half).max(1);
    let hi = (centre + half).min(s.power.len().checked_sub(1)?);
    let k = (lo..=hi).max_by(|&a, &b| s.power[a].total_cmp(&s.power[b]))?;
    match side_medians(s, k, guard) {
        (Some(l), Some(r)) if l.max(r) > 0.0 => Some(s.power[k] / l.max(r)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::multitaper::sine_multitaper;
    use crate::analysis::spectrum::PeakSpec;

    fn test_of(band: PeakSpec) -> SpectraSpec {
        SpectraSpec {
            peak: band,
            ..SpectraSpec::default()
        }
    }

    /// Deterministic white noise of unit variance (a sum of 12 uniforms).
    fn noise(n: usize, seed: u64) -> Vec<f64> {
        let mut state = seed;
        (0..n)
            .map(|_| {
                (0..12)
                    .map(|_| {
                        state = state
                            .wrapping_mul(6364136223846793005)
                            .wrapping_add(1442695040888963407);
                        (state >> 11) as f64 / (1u64 << 53) as f64
                    })
                    .sum::<f64>()
                    - 6.0
            })
            .collect()
    }

    #[test]
    fn the_summed_transforms_are_the_multitaper_of_the_sum() {
        // The shortcut must give the very spectrum `spectra` would test: a
        // line found by it is found by `sine_multitaper` + `detect`.
        let (n, dt, f) = (4000, 0.01, 3.3);
        let x = noise(n, 7);
        // A band well under Nyquist: the shortcut's spectrum stops above it.
        let band = PeakSpec {
            f_min: None,
            f_max: Some(8.0),
            min_prominence: None,
        };
        let p = detection_power(&x, dt, &test_of(band), &[f], 10, 0.9)[0];
        let q = p.fraction.unwrap();
        let var = crate::analysis::stats::variance(&x);
        let test = |fraction: f64, phi: f64| {
            let amp = (2.0 * fraction * var).sqrt();
            let y: Vec<f64> = x
                .iter()
                .enumerate()
                .map(|(i, v)| {
                    v + amp * (2.0 * std::f64::consts::PI * f * dt * i as f64 + phi).sin()
                })
                .collect();
            let s = sine_multitaper(&y, dt, 5);
            let (lo, hi) = band.bins(s.df, s.power.len());
            detect(&s, 5, lo, hi, 0.01).is_some_and(|d| d.evident && d.covers(f))
        };
        // 9 of 10 phases at 1.2 q (the variance is about 1), few at q / 2.
        let at = |fraction: f64| {
            (0..10)
                .filter(|&p| test(fraction, 2.0 * std::f64::consts::PI * p as f64 / 10.0))
                .count()
        };
        assert!(at(1.2 * q) >= 9, "{} at 1.2 q = {}", at(1.2 * q), 1.2 * q);
        // Without the sine, the statistic at f is the noise's: under the line.
        let s = sine_multitaper(&x, dt, 5);
        let (lo, hi) = band.bins(s.df, s.power.len());
        let threshold = detect(&s, 5, lo, hi, 0.01).unwrap().threshold;
        assert!(p.ratio.unwrap() > 0.0 && p.ratio.unwrap() < threshold);
        assert!(at(0.5 * q) < 9, "{} at q / 2 = {}", at(0.5 * q), 0.5 * q);
    }

    #[test]
    fn the_power_follows_the_chi_square_threshold_on_white_noise() {
        // White noise of variance 1 sampled every dt has S = dt. A sine of
        // share q (A^2 = 2 q) on a bin adds dt A^2 |H_k(0)|^2 / 4 to taper
        // k's estimate, with |H_k(0)|^2 = 8 (N + 1) / (pi k)^2 for odd k and
        // 0 for even k; the mean over K tapers is then S (1 + q N c), with
        // c = 4 sum_{odd k <= K} k^-2 / (pi^2 K). The test finds it when
        // 1 + q N c passes its threshold r: q = (r - 1) / (N c). The
        // measured share (9 of 10 phases, over an octave-median background)
        // must lie within a factor 2 of that.
        let (n, dt) = (20_000, 0.005);
        let x = noise(n, 11);
        let band = PeakSpec {
            f_min: None,
            f_max: Some(10.0),
            min_prominence: None,
        };
        let p = detection_power(&x, dt, &test_of(band), &[2.0, 7.0], 10, 0.9);
        let s = sine_multitaper(&x, dt, 5);
        let (lo, hi) = band.bins(s.df, s.power.len());
        let r = detect(&s, 5, lo, hi, 0.01).unwrap().threshold;
        let odd: f64 = [1.0f64, 3.0, 5.0].iter().map(|k| 1.0 / (k * k)).sum();
        let c = 4.0 * odd / (std::f64::consts::PI.powi(2) * 5.0);
        let expect = (r - 1.0) / (n as f64 * c);
        for lp in &p {
            let q = lp.fraction.unwrap();
            assert!(
                q > expect / 2.0 && q < expect * 2.0,
                "{} Hz: {q} against {expect}",
                lp.freq
            );
        }
        // Twice as long a window finds a line of about half the share, on
        // average over frequencies (at one, the noise's own phase there
        // helps or hinders the sine).
        let freqs: Vec<f64> = (0..8).map(|k| 1.13 + 0.97 * k as f64).collect();
        let mean_share = |x: &[f64]| {
            let p = detection_power(x, dt, &test_of(band), &freqs, 10, 0.9);
            p.iter().map(|lp| lp.fraction.unwrap().ln()).sum::<f64>() / p.len() as f64
        };
        let ratio = (mean_share(&x) - mean_share(&noise(2 * n, 11))).exp();
        assert!(ratio > 1.5 && ratio < 2.7, "{ratio}");
    }

    #[test]
    fn a_frequency_outside_the_band_is_never_found() {
        let x = noise(4000, 3);
        let band = PeakSpec {
            f_min: None,
            f_max: Some(5.0),
            min_prominence: None,
        };
        let p = detection_power(&x, 0.01, &test_of(band), &[20.0], 10, 0.9);
        assert_eq!((p[0].fraction, p[0].ratio), (None, None));
    }
}
