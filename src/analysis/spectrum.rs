//! Autocorrelation (paper Eq. 10), power spectrum (paper Eq. 11), and the
//! fundamental frequency with a measure of how evident it is.
//!
//! Fast paths use RustFFT; [`acf_naive`] and [`periodogram_naive`] are the
//! slow O(n^2) oracles the tests hold the fast paths to.
//!
//! Conventions (docs/analysis.md repeats them):
//! - The ACF is the biased estimator C(tau_k) = (1/n) sum_i x_i x_{i+k} of the
//!   mean-removed series, the discrete form of Eq. 10 with its 1/T_s, normalised
//!   by C(0) (the variance) so that rho(0) = 1.
//! - The spectrum is the Fourier transform of that two-sided ACF (Eq. 11), which
//!   by Wiener-Khinchin is the periodogram S(f_k) = dt/n |X_k|^2, one-sided,
//!   f_k = k / (n dt), k = 0 .. n/2. Dividing S by the variance gives the
//!   spectrum of the normalised ACF; its integral over all f is 1.

use super::stats::{mean, median, variance};
use rustfft::{num_complex::Complex, FftPlanner};

/// Normalised autocorrelation rho(tau_k), k = 0 .. n-1, via zero-padded FFT
/// (padding to at least 2n avoids the circular wrap-around of a plain FFT).
/// All zeros when the series is constant.
pub fn acf(x: &[f64]) -> Vec<f64> {
    let n = x.len();
    if n == 0 {
        return Vec::new();
    }
    let len = (2 * n).next_power_of_two();
    let mut buf = mean_removed_padded(x, len);
    let mut planner = FftPlanner::new();
    planner.plan_fft_forward(len).process(&mut buf);
    for c in &mut buf {
        *c = Complex::new(c.norm_sqr(), 0.0);
    }
    planner.plan_fft_inverse(len).process(&mut buf);
    normalise(buf.iter().take(n).map(|c| c.re).collect())
}

/// `x` less its mean, zero-padded to `len`, as complex numbers for the FFT.
fn mean_removed_padded(x: &[f64], len: usize) -> Vec<Complex<f64>> {
    let m = mean(x);
    x.iter()
        .map(|v| Complex::new(v - m, 0.0))
        .chain(std::iter::repeat(Complex::new(0.0, 0.0)))
        .take(len)
        .collect()
}

/// Direct-sum oracle for [`acf`]: O(n^2), for tests only.
pub fn acf_naive(x: &[f64]) -> Vec<f64> {
    let n = x.len();
    let m = mean(x);
    let d: Vec<f64> = x.iter().map(|v| v - m).collect();
    normalise(
        (0..n)
            .map(|k| (0..n - k).map(|i| d[i] * d[i + k]).sum())
            .collect(),
    )
}

/// Normalised cross-correlation of `a` with `b` (equal lengths n) at lags
/// L = -max_lag .. max_lag samples, index L + max_lag:
/// c(L) = (1/n) sum_i a'_{i+L} b'_i / (sigma_a sigma_b) over the overlap, of
/// the mean-removed series (the biased estimator, as `acf`; L > 0: `a` later
/// than `b`). Zero-padded FFT; all zeros when either series is constant.
pub fn ccf(a: &[f64], b: &[f64], max_lag: usize) -> Vec<f64> {
    assert_eq!(a.len(), b.len(), "ccf of series of unequal length");
    let n = a.len();
    let max_lag = max_lag.min(n.saturating_sub(1));
    if n == 0 {
        return Vec::new();
    }
    let len = (2 * n).next_power_of_two();
    let (mut fa, mut fb) = (mean_removed_padded(a, len), mean_removed_padded(b, len));
    let mut planner = FftPlanner::new();
    let forward = planner.plan_fft_forward(len);
    forward.process(&mut fa);
    forward.process(&mut fb);
    // r[L] = sum_i a'_{i+L} b'_i: the inverse transform of A conj(B).
    for (x, y) in fa.iter_mut().zip(&fb) {
        *x *= y.conj();
    }
    planner.plan_fft_inverse(len).process(&mut fa);
    // n sigma_a sigma_b, and the factor len of the FFT's unnormalised inverse.
    let norm = n as f64 * (variance(a) * variance(b)).sqrt() * len as f64;
    (0..=2 * max_lag)
        .map(|k| {
            let lag = k as isize - max_lag as isize;
            let at = if lag >= 0 {
                lag as usize
            } else {
                len - (-lag) as usize
            };
            if norm > 0.0 {
                fa[at].re / norm
            } else {
                0.0
            }
        })
        .collect()
}

/// Direct-sum oracle for [`ccf`]: O(n max_lag), for tests only.
pub fn ccf_naive(a: &[f64], b: &[f64], max_lag: usize) -> Vec<f64> {
    let n = a.len();
    let (ma, mb) = (mean(a), mean(b));
    let sa = a.iter().map(|v| (v - ma) * (v - ma)).sum::<f64>();
    let sb = b.iter().map(|v| (v - mb) * (v - mb)).sum::<f64>();
    let norm = (sa * sb).sqrt();
    let max_lag = max_lag.min(n.saturating_sub(1)) as isize;
    (-max_lag..=max_lag)
        .map(|lag| {
            let s: f64 = (0..n as isize)
                .filter(|&i| i + lag >= 0 && i + lag < n as isize)
                .map(|i| (a[(i + lag) as usize] - ma) * (b[i as usize] - mb))
                .sum();
            if norm > 0.0 {
                s / norm
            } else {
                0.0
            }
        })
        .collect()
}

fn normalise(mut c: Vec<f64>) -> Vec<f64> {
    let c0 = c.first().copied().unwrap_or(0.0);
    if c0 > 0.0 {
        for v in &mut c {
            *v /= c0;
        }
    } else {
        c.iter_mut().for_each(|v| *v = 0.0);
    }
    c
}

/// One-sided power spectrum of a uniformly sampled series.
#[derive(Debug, Clone)]
pub struct Spectrum {
    /// Bin spacing 1 / (n dt), Hz.
    pub df: f64,
    /// S(f_k) in units of x^2 / Hz, k = 0 .. n/2 (k = 0 is DC, zero after mean removal).
    pub power: Vec<f64>,
    /// Variance of the series, so `power / variance` is the spectrum of rho (Eq. 11).
    pub variance: f64,
}

impl Spectrum {
    /// Frequency of bin k, Hz.
    pub fn freq(&self, k: usize) -> f64 {
        k as f64 * self.df
    }
}

/// Periodogram S(f_k) = dt/n |X_k|^2 of the mean-removed series, by FFT.
pub fn periodogram(x: &[f64], dt: f64) -> Spectrum {
    let n = x.len();
    let m = mean(x);
    let mut buf: Vec<Complex<f64>> = x.iter().map(|v| Complex::new(v - m, 0.0)).collect();
    if n > 0 {
        FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    }
    finish(
        n,
        dt,
        buf.iter().take(n / 2 + 1).map(|c| c.norm_sqr()),
        x,
        m,
    )
}

/// Direct-DFT oracle for [`periodogram`]: O(n^2), for tests only.
pub fn periodogram_naive(x: &[f64], dt: f64) -> Spectrum {
    let n = x.len();
    let m = mean(x);
    let p = (0..n / 2 + 1).map(|k| {
        let (mut re, mut im) = (0.0, 0.0);
        for (i, v) in x.iter().enumerate() {
            let a = -2.0 * std::f64::consts::PI * (k * i % n) as f64 / n as f64;
            re += (v - m) * a.cos();
            im += (v - m) * a.sin();
        }
        re * re + im * im
    });
    finish(n, dt, p, x, m)
}

fn finish(n: usize, dt: f64, sq: impl Iterator<Item = f64>, x: &[f64], m: f64) -> Spectrum {
    let scale = if n > 0 { dt / n as f64 } else { 0.0 };
    let variance = if n > 0 {
        x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n as f64
    } else {
        0.0
    };
    Spectrum {
        df: 1.0 / (n as f64 * dt),
        power: sq.map(|p| p * scale).collect(),
        variance,
    }
}

/// Where to look for a fundamental and when to call it evident.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PeakSpec {
    /// Lowest frequency searched, Hz; `None` means bin [`DEFAULT_MIN_BIN`] (six
    /// periods in the window, so a slow drift is not called a fundamental and
    /// the peak keeps three bins of background below its guard bins).
    pub f_min: Option<f64>,
    /// Highest frequency searched, Hz; `None` means the Nyquist frequency.
    pub f_max: Option<f64>,
    /// Prominence above which a peak is evident; `None` means the white-noise
    /// level for the band searched (see [`white_noise_threshold`]).
    pub min_prominence: Option<f64>,
}

impl PeakSpec {
    /// The searched band as bins [lo, hi] of a spectrum with bin width `df`
    /// and `bins` bins (empty when lo > hi).
    pub fn bins(&self, df: f64, bins: usize) -> (usize, usize) {
        let last = bins.saturating_sub(1);
        let lo = match self.f_min {
            Some(f) => ((f / df).ceil() as usize).max(1),
            None => DEFAULT_MIN_BIN,
        };
        let hi = match self.f_max {
            Some(f) => ((f / df).floor() as usize).min(last),
            None => last,
        };
        (lo, hi)
    }
}

/// Lowest bin searched by default: the guard bins plus three background bins
/// below the peak, i.e. at least six periods of f* in the window.
pub const DEFAULT_MIN_BIN: usize = PEAK_GUARD_BINS + 4;

/// Bins either side of the peak left out of its background, so that the
/// leakage of a peak falling between two bins does not lift its own background.
pub const PEAK_GUARD_BINS: usize = 2;

/// The highest peak of a spectrum in the searched band and how evident it is.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Fundamental {
    /// Frequency of the highest bin, f*, Hz.
    pub freq: f64,
    /// Period T* = 1 / f*, s.
    pub period: f64,
    /// Bin index of f*.
    pub bin: usize,
    /// S(f*) / background.
    pub prominence: f64,
    /// The larger of the medians of S on the left side [f*/2, f*) and the right
    /// side (f*, 2 f*], less the peak's guard bins (see [`background_sides`]).
    pub background: f64,
    /// Threshold the prominence was compared with.
    pub threshold: f64,
    /// Whether prominence > threshold: the spectrum has an evident fundamental.
    pub evident: bool,
}

/// Prominence that the highest of `bins` bins of a white-noise periodogram
/// exceeds with 1 % probability.
///
/// Periodogram bins of white noise are independent and exponentially
/// distributed about their mean s; the median is s ln 2, and
/// P(max > z s) = 1 - (1 - e^-z)^bins ~ bins e^-z, so the 1 % level is
/// z = ln(100 bins), i.e. ln(100 bins) / ln 2 in units of the median.
pub fn white_noise_threshold(bins: usize) -> f64 {
    (100.0 * bins.max(1) as f64).ln() / std::f64::consts::LN_2
}

/// Medians of S in an octave below and an octave above bin k, leaving out the
/// guard bins; each side spans at least 3 bins where the spectrum allows (so a
/// peak at a low bin still has a left background) and is `None` when empty.
///
/// Left: bins [min(k/2, k-G-3), k-G-1] (from bin 1 at least); right: bins
/// [k+G+1, max(2k, k+G+3)] (to the last bin at most), with G = [`PEAK_GUARD_BINS`].
pub fn background_sides(s: &Spectrum, k: usize) -> (Option<f64>, Option<f64>) {
    side_medians(s, k, PEAK_GUARD_BINS)
}

/// [`background_sides`] with `g` guard bins either side of k (a smoothed
/// spectrum's peak leaks into as many bins as its resolution).
pub fn side_medians(s: &Spectrum, k: usize, g: usize) -> (Option<f64>, Option<f64>) {
    let last = s.power.len().saturating_sub(1);
    let side = |lo: usize, hi: usize| {
        (lo <= hi && hi <= last && lo >= 1).then(|| median(&s.power[lo..=hi]))
    };
    let left_lo = (k / 2).min(k.saturating_sub(g + 3)).max(1);
    let left = match k.checked_sub(g + 1) {
        Some(hi) => side(left_lo, hi),
        None => None,
    };
    let right = side(k + g + 1, (2 * k).max(k + g + 3).min(last));
    (left, right)
}

/// Finds the fundamental: the highest non-DC bin in the band, with its
/// prominence over the background of the spectrum an octave either side.
///
/// Octave bands [f*/2, f*) and (f*, 2 f*] follow the local level of a red
/// (falling) spectrum, which fixed-width bands would not; a median ignores the
/// peak's own skirt and other lines. Returns `None` when the band holds no
/// bins or the spectrum is all zero.
pub fn fundamental(s: &Spectrum, spec: &PeakSpec) -> Option<Fundamental> {
    let nb = s.power.len();
    if nb < 3 {
        return None;
    }
    let (k_lo, k_hi) = spec.bins(s.df, nb);
    if k_lo > k_hi {
        return None;
    }
    let (bin, &peak) = s.power[k_lo..=k_hi]
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map(|(i, p)| (i + k_lo, p))?;
    if peak <= 0.0 {
        return None;
    }
    let (left, right) = background_sides(s, bin);
    // The higher side: a peak must stand above the spectrum on both sides, so
    // the low-frequency edge of a falling spectrum is not taken for a line.
    let background = match (left, right) {
        (Some(l), Some(r)) => l.max(r),
        (Some(x), None) | (None, Some(x)) => x,
        (None, None) => f64::NAN,
    };
    let prominence = if background > 0.0 {
        peak / background
    } else if background == 0.0 {
        f64::INFINITY
    } else {
        f64::NAN
    };
    let threshold = spec
        .min_prominence
        .unwrap_or_else(|| white_noise_threshold(k_hi - k_lo + 1));
    let freq = s.freq(bin);
    Some(Fundamental {
        freq,
        period: 1.0 / freq,
        bin,
        prominence,
        background,
        threshold,
        evident: prominence > threshold,
    })
}
