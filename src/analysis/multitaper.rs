//! A smoothed power spectrum and a calibrated test for a fundamental in it.
//!
//! The raw periodogram ([`super::spectrum::periodogram`]) has two degrees of
//! freedom per bin: each bin scatters exponentially about the true spectrum,
//! and a quasi-periodic signal, whose period jitters from cycle to cycle (the
//! flow's removal waves do), spreads its power over many bins, none of which
//! then stands out. Averaging tapered periodograms trades resolution for
//! stability.
//!
//! The estimate here is the sine multitaper of Riedel and Sidorenko (1995):
//! the mean of K periodograms of the mean-removed series under the orthogonal
//! tapers h_k(n) = sqrt(2 / (N + 1)) sin(pi k (n + 1) / (N + 1)), k = 1 .. K.
//! Each bin then has 2K degrees of freedom, and the resolution is about
//! +-(K + 1) / 2 bins of the raw grid (the estimate stays on that grid, so it
//! can be drawn over the periodogram). Its scale is the periodogram's: for
//! white noise of variance s^2 both have mean s^2 dt.
//!
//! The test ([`detect`]): a fundamental is evident when the smoothed spectrum
//! at its highest local excess stands above the local background by more
//! than smooth noise would reach anywhere in the band with probability
//! `false_alarm`. Under a spectrum that is smooth over the background's
//! octave, 2K S_mt(f) / S(f) follows chi-square with 2K degrees of freedom,
//! and the band holds about M = bins / (K + 1) independent cells, so the
//! threshold on the ratio is the chi-square quantile at 1 - false_alarm / M
//! over 2K (Bonferroni: the global false-alarm rate is at most
//! `false_alarm`). The background is the higher of the medians of the
//! smoothed spectrum an octave below and above, without the K + 1 bins
//! either side that the peak itself leaks into: on a falling (red) spectrum
//! that makes the test conservative. The tests check the rate on red noise
//! and the detection of a weak, jittered period in it.

use super::spectrum::{side_medians, Spectrum};
use super::stats::mean;
use rustfft::{num_complex::Complex, FftPlanner};
use serde::Serialize;

/// Tapers of the default estimate: 10 degrees of freedom per bin, a
/// resolution of about +-3 bins (+-0.03 Hz on a 100 s window). On a
/// jittered period in red noise (tests/analysis_detection.rs) 5 tapers
/// found 9 of 10 and 8 tapers 8 of 10; 3 tapers did as well as 5 but with
/// heavier tails for the band's other bins.
pub const DEFAULT_TAPERS: usize = 5;

/// Default global false-alarm probability of the detection test.
pub const DEFAULT_FALSE_ALARM: f64 = 0.01;

/// The sine-multitaper spectrum of `x` sampled every `dt`, on the grid of
/// the periodogram (f_j = j / (N dt), j = 0 .. N/2), same units.
pub fn sine_multitaper(x: &[f64], dt: f64, tapers: usize) -> Spectrum {
    let n = x.len();
    let m = mean(x);
    let bins = n / 2 + 1;
    let mut power = vec![0.0; bins];
    let variance = if n > 0 {
        x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n as f64
    } else {
        0.0
    };
    let k_max = tapers.max(1);
    if n > 0 {
        let fft = FftPlanner::new().plan_fft_forward(n);
        let norm = (2.0 / (n as f64 + 1.0)).sqrt();
        let mut buf = vec![Complex::new(0.0, 0.0); n];
        for k in 1..=k_max {
            let w = std::f64::consts::PI * k as f64 / (n as f64 + 1.0);
            for (i, (b, v)) in buf.iter_mut().zip(x).enumerate() {
                *b = Complex::new(norm * (w * (i as f64 + 1.0)).sin() * (v - m), 0.0);
            }
            fft.process(&mut buf);
            for (p, c) in power.iter_mut().zip(&buf) {
                *p += c.norm_sqr();
            }
        }
        let scale = dt / k_max as f64;
        power.iter_mut().for_each(|p| *p *= scale);
    }
    Spectrum {
        df: 1.0 / (n as f64 * dt),
        power,
        variance,
    }
}

/// The outcome of [`detect`]: the candidate fundamental and its test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Detection {
    /// Frequency of the candidate, f*, Hz.
    pub freq: f64,
    /// T* = 1 / f*, s.
    pub period: f64,
    /// Bin of f* on the periodogram's grid.
    pub bin: usize,
    /// +-(K + 1) / 2 bins in Hz: how well the estimate places f*.
    pub resolution: f64,
    /// S_mt(f*) / background.
    pub ratio: f64,
    /// Higher of the two octave-side medians of S_mt, guard bins left out.
    pub background: f64,
    /// Ratio that smooth noise exceeds somewhere in the band with
    /// probability `false_alarm`.
    pub threshold: f64,
    /// The global false-alarm probability asked for.
    pub false_alarm: f64,
    /// Global p-value of the ratio: min(1, M P(chi2_2K / 2K > ratio)).
    pub p_value: f64,
    /// Degrees of freedom per bin, 2K.
    pub dof: f64,
    /// Independent cells searched, M = band bins / (K + 1).
    pub cells: f64,
    /// ratio > threshold.
    pub evident: bool,
}

impl Detection {
    /// Whether the candidate stands for a line at `f`, Hz: within the
    /// estimate's resolution of it, plus half a bin, since f need not lie on
    /// the grid (the smoothed line is a plateau of K + 1 bins about the bin
    /// nearest f, and noise sets which of them is highest).
    pub fn covers(&self, f: f64) -> bool {
        let half_bin = if self.bin > 0 {
            0.5 * self.freq / self.bin as f64
        } else {
            0.0
        };
        (self.freq - f).abs() <= self.resolution + half_bin
    }
}

/// Local maxima given the exact test, ranked by their coarse excess.
const CANDIDATES: usize = 24;

/// Octave medians of a spectrum on a grid of eighth octaves, interpolated
/// in log-log: a cheap local level to rank candidates by.
struct CoarseBackground {
    /// (log bin, log median) at the grid points.
    grid: Vec<(f64, f64)>,
}

impl CoarseBackground {
    /// `reach`: the least half-width of a median window, bins (several
    /// resolutions, so that a line does not fill the window it is judged by).
    fn new(s: &Spectrum, k_lo: usize, k_hi: usize, reach: usize) -> Self {
        let last = s.power.len() - 1;
        let mut grid = Vec::new();
        let mut scratch = Vec::new();
        let mut g = k_lo.max(1) as f64;
        loop {
            let lo = ((g / std::f64::consts::SQRT_2).floor() as usize)
                .min((g as usize).saturating_sub(reach))
                .max(1);
            let hi = ((g * std::f64::consts::SQRT_2).ceil() as usize)
                .max(g as usize + reach)
                .min(last);
            scratch.clear();
            scratch.extend_from_slice(&s.power[lo..=hi]);
            let m = median_in_place(&mut scratch);
            if m > 0.0 {
                grid.push((g.ln(), m.ln()));
            }
            if g >= k_hi as f64 {
                break;
            }
            g *= 2f64.powf(0.125);
        }
        CoarseBackground { grid }
    }

    fn at(&self, k: usize) -> f64 {
        let x = (k as f64).ln();
        let g = &self.grid;
        match g.iter().position(|&(gx, _)| gx >= x) {
            _ if g.is_empty() => 1.0,
            Some(0) => g[0].1.exp(),
            None => g[g.len() - 1].1.exp(),
            Some(j) => {
                let ((x0, y0), (x1, y1)) = (g[j - 1], g[j]);
                (y0 + (y1 - y0) * (x - x0) / (x1 - x0)).exp()
            }
        }
    }
}

/// Median by selection (reorders `v`); NaN when empty.
fn median_in_place(v: &mut [f64]) -> f64 {
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    let (_, &mut hi, _) = v.select_nth_unstable_by(n / 2, |a, b| a.total_cmp(b));
    if n % 2 == 1 {
        hi
    } else {
        let lo = v[..n / 2].iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lo + hi)
    }
}

/// Upper-tail probability P(chi2_nu / nu > r).
fn chi2_tail(r: f64, nu: f64) -> f64 {
    puruspe::gammq(0.5 * nu, 0.5 * nu * r)
}

/// The ratio r with P(chi2_nu / nu > r) = p.
fn chi2_ratio_quantile(p: f64, nu: f64) -> f64 {
    // P(a, x) = 1 - p  =>  x = invgammp(1 - p, a); r = 2 x / nu.
    2.0 * puruspe::invgammp(1.0 - p, 0.5 * nu) / nu
}

/// Finds the strongest local excess of the smoothed spectrum `s` (made with
/// `tapers` tapers) in bins [k_lo, k_hi] and tests it (module docs). Only
/// bins with a background on both sides are candidates. None when the band
/// holds no such bin or the spectrum is all zero.
pub fn detect(
    s: &Spectrum,
    tapers: usize,
    k_lo: usize,
    k_hi: usize,
    false_alarm: f64,
) -> Option<Detection> {
    let nb = s.power.len();
    let guard = tapers.max(1) + 1;
    // Within the resolution of 0 and of the Nyquist frequency the tapered
    // spectra fold onto their mirror images (up to twice the level): no
    // candidate there.
    let k_hi = k_hi.min(nb.saturating_sub(1 + guard));
    let k_lo = k_lo.max(guard);
    if k_lo > k_hi || s.power.iter().all(|&p| p <= 0.0) {
        return None;
    }
    // Candidates: the bins that top every bin within the resolution of the
    // estimate (local maxima), ranked by their excess over a coarse
    // background (octave medians on a grid of eighth octaves); the few
    // highest get the exact side medians, and the highest ratio is tested.
    let coarse = CoarseBackground::new(s, k_lo, k_hi, 4 * guard);
    let half = guard / 2;
    let mut candidates: Vec<(f64, usize)> = (k_lo..=k_hi)
        .filter(|&k| {
            let lo = k.saturating_sub(half).max(1);
            let hi = (k + half).min(nb - 1);
            s.power[k] > 0.0 && !s.power[lo..=hi].iter().any(|&q| q > s.power[k])
        })
        .map(|k| (s.power[k] / coarse.at(k), k))
        .collect();
    candidates.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let mut best: Option<(usize, f64, f64)> = None;
    for &(_, k) in candidates.iter().take(CANDIDATES) {
        // Both sides, or no test: with one side only, the right one of a
        // falling spectrum would be too low a background.
        let background = match side_medians(s, k, guard) {
            (Some(l), Some(r)) => l.max(r),
            _ => continue,
        };
        if background <= 0.0 {
            continue;
        }
        let ratio = s.power[k] / background;
        if best.is_none_or(|(b, r, _)| ratio > r || (ratio == r && k < b)) {
            best = Some((k, ratio, background));
        }
    }
    let (bin, ratio, background) = best?;
    let nu = 2.0 * tapers.max(1) as f64;
    let cells = ((k_hi - k_lo + 1) as f64 / guard as f64).max(1.0);
    let threshold = chi2_ratio_quantile(false_alarm / cells, nu);
    let p_value = (cells * chi2_tail(ratio, nu)).min(1.0);
    let freq = s.freq(bin);
    Some(Detection {
        freq,
        period: 1.0 / freq,
        bin,
        resolution: 0.5 * guard as f64 * s.df,
        ratio,
        background,
        threshold,
        false_alarm,
        p_value,
        dof: nu,
        cells,
        evident: ratio > threshold,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::spectrum::periodogram;

    #[test]
    fn the_chi_square_quantile_inverts_the_tail() {
        for nu in [2.0, 16.0, 40.0] {
            for p in [0.5, 1e-2, 1e-6] {
                let r = chi2_ratio_quantile(p, nu);
                assert!((chi2_tail(r, nu) / p - 1.0).abs() < 1e-6, "nu {nu} p {p}");
            }
        }
        // chi2_2 / 2 is exponential: P(> r) = e^-r.
        assert!((chi2_ratio_quantile(0.01, 2.0) - 100f64.ln()).abs() < 1e-9);
    }

    #[test]
    fn a_line_off_the_grid_is_covered_by_its_plateau() {
        // A sine at 12.2 bins of a 5-taper estimate spreads over bins 9-15
        // and noise picks the highest: any of them stands for it; a bin
        // beyond the plateau does not.
        let at = |bin: usize| Detection {
            freq: 0.01 * bin as f64,
            period: 1.0 / (0.01 * bin as f64),
            bin,
            resolution: 0.03,
            ratio: 5.0,
            background: 1.0,
            threshold: 3.0,
            false_alarm: 0.01,
            p_value: 0.001,
            dof: 10.0,
            cells: 100.0,
            evident: true,
        };
        assert!(at(9).covers(0.122) && at(15).covers(0.122) && at(12).covers(0.122));
        assert!(!at(8).covers(0.122) && !at(16).covers(0.122));
    }

    #[test]
    fn white_noise_has_the_periodograms_mean_level() {
        // A deterministic pseudo-random series of variance 1/12.
        let mut state = 12345u64;
        let x: Vec<f64> = (0..8192)
            .map(|_| {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
                (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .collect();
        let dt = 1e-3;
        let mt = sine_multitaper(&x, dt, 8);
        let raw = periodogram(&x, dt);
        let avg = |s: &Spectrum| mean(&s.power[50..4000]);
        let expect = dt / 12.0;
        assert!(
            (avg(&mt) / expect - 1.0).abs() < 0.05,
            "{}",
            avg(&mt) / expect
        );
        assert!((avg(&raw) / expect - 1.0).abs() < 0.1);
    }
}
