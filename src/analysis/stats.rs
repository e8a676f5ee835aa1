//! Elementary statistics: mean, standard deviation and the Pearson correlation.
//!
//! Population moments (divide by n) are used throughout, matching the
//! expectation E(.) and variance D(.) of paper Eq. 6; for the series lengths
//! met here (10^4 to 10^6 samples) the n versus n-1 distinction is invisible.

/// Arithmetic mean; NaN for an empty slice.
pub fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    x.iter().sum::<f64>() / x.len() as f64
}

/// Population variance D(x) = E((x - E x)^2); NaN for an empty slice.
pub fn variance(x: &[f64]) -> f64 {
    let m = mean(x);
    if x.is_empty() {
        return f64::NAN;
    }
    x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / x.len() as f64
}

/// Population standard deviation.
pub fn std_dev(x: &[f64]) -> f64 {
    variance(x).sqrt()
}

/// Sample standard deviation (n - 1), for a few values such as sub-window
/// results or event intervals; NaN for fewer than two.
pub fn sample_std_dev(x: &[f64]) -> f64 {
    let k = x.len();
    if k < 2 {
        return f64::NAN;
    }
    (variance(x) * k as f64 / (k - 1) as f64).sqrt()
}

/// Pearson correlation coefficient, paper Eq. 6:
/// rho(a, b) = E((a - E a)(b - E b)) / sqrt(D(a) D(b)).
///
/// Returns NaN when the lengths differ, a slice is empty, or either series is
/// constant (zero variance), since then no correlation is defined.
pub fn pearson(a: &[f64], b: &[f64]) -> f64 {
    if a.len() != b.len() || a.is_empty() {
        return f64::NAN;
    }
    let (ma, mb) = (mean(a), mean(b));
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        let (dx, dy) = (x - ma, y - mb);
        sab += dx * dy;
        saa += dx * dx;
        sbb += dy * dy;
    }
    if saa == 0.0 || sbb == 0.0 {
        return f64::NAN;
    }
    sab / (saa * sbb).sqrt()
}

/// Median of a slice (copied and sorted; NaNs sort last); NaN when empty.
pub fn median(x: &[f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    let mut v = x.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// `x` less its least-squares straight line over the sample index (a slow
/// drift of the level would otherwise dominate a cross-correlation).
pub fn detrended(x: &[f64]) -> Vec<f64> {
    let n = x.len();
    if n < 2 {
        return x.iter().map(|_| 0.0).collect();
    }
    let tm = 0.5 * (n - 1) as f64;
    let xm = mean(x);
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (k, v) in x.iter().enumerate() {
        let d = k as f64 - tm;
        sxy += d * (v - xm);
        sxx += d * d;
    }
    let slope = sxy / sxx;
    x.iter()
        .enumerate()
        .map(|(k, v)| v - xm - slope * (k as f64 - tm))
        .collect()
}
