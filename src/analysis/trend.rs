//! Is the window stationary? The trend of a series as the least-squares
//! slope of its batch means, with a Student-t test.
//!
//! Every error bar of a window assumes a stationary series. A level that
//! still drifts (a bed still settling after its fill) makes the window's
//! mean depend on where the window ends, and the paper's "levels after
//! 100 s" are then no levels at all. The test cuts the window into M equal
//! consecutive batches, fits a line to the batch means against the batches'
//! mid times, and compares the slope with its standard error from the
//! residuals: t = slope / se with M - 2 degrees of freedom, "drifting" past
//! the two-sided 5 % point. The batch means must be nearly independent, so a
//! batch must outlast the series' memory (the mean force's reaches seconds:
//! 10 batches of a 100 s window are 10 s each). Batches shorter than the
//! memory make the residuals smooth and the test too eager; the lag-1
//! correlation of the residuals is reported to show it.

use super::stats::mean;
use serde::Serialize;

/// Batches of the default test: 8 degrees of freedom, batches of a tenth of
/// the window.
pub const DEFAULT_TREND_BATCHES: usize = 10;

/// The trend of one series over a window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Trend {
    /// Least-squares slope of the batch means against time, per s.
    pub slope: f64,
    /// Its standard error from the scatter of the batch means about the line.
    pub se: f64,
    /// slope / se.
    pub t: f64,
    /// Two-sided 5 % point of Student's t with `batches - 2` degrees of
    /// freedom.
    pub critical: f64,
    /// What the slope adds up to over the window (slope x window length).
    pub change: f64,
    /// Number and length (s) of the batches.
    pub batches: usize,
    pub batch_length: f64,
    /// Lag-1 correlation of the residuals: near 0 when the batches outlast
    /// the memory; well above 0 says the batches are too short for the test.
    pub residual_lag1: f64,
    /// |t| beyond `critical`: the level moves over the window.
    pub drifting: bool,
}

/// Two-sided 5 % point of Student's t with `dof` degrees of freedom (>= 1).
///
/// The table to 30 degrees of freedom; beyond it the Cornish-Fisher
/// expansion z + (z^3 + z) / (4 dof) + (5 z^5 + 16 z^3 + 3 z) / (96 dof^2),
/// which is within 2e-4 of the exact value there.
pub fn student_t_975(dof: usize) -> f64 {
    const TABLE: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match dof {
        0 => f64::NAN,
        1..=30 => TABLE[dof - 1],
        _ => {
            let z: f64 = 1.959_964;
            let n = dof as f64;
            z + (z.powi(3) + z) / (4.0 * n)
                + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * n * n)
        }
    }
}

/// The least-squares line through the means of `batches` equal consecutive
/// batches of a series (the last `len % batches` samples left out) against
/// the batch index, with the means' residuals about it.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchLine {
    /// Samples a batch.
    pub per: usize,
    /// Slope per batch.
    pub slope: f64,
    /// Means less the line.
    pub residuals: Vec<f64>,
    /// Sum of (index - mean index)^2.
    pub sxx: f64,
}

impl BatchLine {
    /// Sum of the squared residuals.
    pub fn ssr(&self) -> f64 {
        self.residuals.iter().map(|r| r * r).sum()
    }

    /// The batch means' scatter about the line, (n - 2) degrees of freedom.
    pub fn residual_variance(&self) -> f64 {
        self.ssr() / (self.residuals.len() - 2) as f64
    }
}

/// The batch means of `x` and their line; None for fewer than 3 batches or
/// fewer samples than batches.
pub fn batch_line(x: &[f64], batches: usize) -> Option<BatchLine> {
    let m = batches;
    if m < 3 || x.len() < m {
        return None;
    }
    let per = x.len() / m;
    let means: Vec<f64> = (0..m).map(|j| mean(&x[j * per..(j + 1) * per])).collect();
    let jm = (m - 1) as f64 / 2.0;
    let ym = mean(&means);
    let sxx: f64 = (0..m).map(|j| (j as f64 - jm).powi(2)).sum();
    let sxy: f64 = means
        .iter()
        .enumerate()
        .map(|(j, y)| (j as f64 - jm) * (y - ym))
        .sum();
    let slope = sxy / sxx;
    let residuals = means
        .iter()
        .enumerate()
        .map(|(j, y)| y - ym - slope * (j as f64 - jm))
        .collect();
    Some(BatchLine {
        per,
        slope,
        residuals,
        sxx,
    })
}

/// The trend of `x` (sampled every `dt`) over `batches` equal batches; the
/// last `len % batches` samples are left out. None for fewer than 3 batches
/// or fewer samples than batches.
pub fn trend(x: &[f64], dt: f64, batches: usize) -> Option<Trend> {
    let line = batch_line(x, batches)?;
    let m = batches;
    // The batches' mid times are `per dt` apart.
    let spacing = line.per as f64 * dt;
    let slope = line.slope / spacing;
    let se = (line.residual_variance() / line.sxx).sqrt() / spacing;
    let t = if slope == 0.0 { 0.0 } else { slope / se };
    let critical = student_t_975(m - 2);
    let ssr = line.ssr();
    let lag1 = if ssr > 0.0 {
        line.residuals.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / ssr
    } else {
        0.0
    };
    Some(Trend {
        slope,
        se,
        t,
        critical,
        change: slope * m as f64 * spacing,
        batches: m,
        batch_length: spacing,
        residual_lag1: lag1,
        drifting: t.abs() > critical,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::uncertainty::tests::ar1;

    #[test]
    fn a_straight_line_gives_its_slope_and_no_scatter() {
        let x: Vec<f64> = (0..1000).map(|k| 3.0 - 0.25 * k as f64 * 0.01).collect();
        let t = trend(&x, 0.01, 10).unwrap();
        assert!((t.slope + 0.25).abs() < 1e-12, "{t:?}");
        assert!((t.change + 2.5).abs() < 1e-10, "{t:?}");
        assert!(t.se < 1e-12 && t.drifting, "{t:?}");
        assert!((t.batch_length - 1.0).abs() < 1e-12);
        // A constant has no trend and is not drifting.
        let c = trend(&[2.0; 100], 0.1, 10).unwrap();
        assert_eq!((c.slope, c.t, c.drifting), (0.0, 0.0, false));
    }

    #[test]
    fn too_few_batches_or_samples_give_no_test() {
        assert!(trend(&[1.0, 2.0, 3.0], 1.0, 2).is_none());
        assert!(trend(&[1.0, 2.0], 1.0, 3).is_none());
        assert!(trend(&[1.0, 2.0, 4.0], 1.0, 3).is_some());
    }

    #[test]
    fn the_student_points_match_the_exact_values() {
        // Exact t_0.975 (R's qt(0.975, dof)).
        for (dof, exact) in [
            (1, 12.7062),
            (8, 2.3060),
            (31, 2.0395),
            (60, 2.0003),
            (1000, 1.9623),
        ] {
            let got = student_t_975(dof);
            assert!((got - exact).abs() < 5e-4, "{dof}: {got} vs {exact}");
        }
    }

    /// Red noise without a trend is called drifting about 5 % of the time,
    /// and the quoted error bar matches the scatter of the slopes.
    #[test]
    fn red_noise_drifts_at_the_test_level_and_its_error_bar_is_its_scatter() {
        let (runs, n, dt) = (300, 20_000, 1e-3);
        let mut alarms = 0;
        let mut slopes = Vec::new();
        let mut ses = Vec::new();
        for seed in 0..runs {
            // Memory of 20 samples against batches of 2000.
            let x = ar1(n, 0.95, seed);
            let t = trend(&x, dt, DEFAULT_TREND_BATCHES).unwrap();
            alarms += t.drifting as usize;
            slopes.push(t.slope);
            ses.push(t.se);
        }
        let rate = alarms as f64 / runs as f64;
        assert!((0.01..=0.10).contains(&rate), "false alarms {rate}");
        let scatter = super::super::stats::std_dev(&slopes);
        // The rms of se: se^2 is the unbiased estimate of the slope variance.
        let quoted = (ses.iter().map(|s| s * s).sum::<f64>() / runs as f64).sqrt();
        assert!(
            (scatter / quoted - 1.0).abs() < 0.15,
            "scatter {scatter} quoted {quoted}"
        );
    }

    /// A drift of a few error bars in the same red noise is found nearly
    /// always, and the slope is right within its error bar.
    #[test]
    fn a_drift_in_red_noise_is_found() {
        let (runs, n, dt) = (100, 20_000, 1e-3);
        let mut found = 0;
        let mut within = 0;
        for seed in 0..runs {
            // The slope's error bar is about 0.007 per s (batch means of sd
            // 0.13, 2 s apart): a drift of seven of them.
            let drift = -0.05;
            let x: Vec<f64> = ar1(n, 0.95, 1000 + seed)
                .iter()
                .enumerate()
                .map(|(k, v)| v + drift * k as f64 * dt)
                .collect();
            let t = trend(&x, dt, DEFAULT_TREND_BATCHES).unwrap();
            found += t.drifting as usize;
            within += ((t.slope - drift).abs() < 2.5 * t.se) as usize;
        }
        assert!(found >= 95, "found {found} of {runs}");
        assert!(within >= 90, "within {within} of {runs}");
    }

    /// Batches shorter than the memory show as residuals correlated at lag 1.
    #[test]
    fn batches_shorter_than_the_memory_show_in_the_residuals() {
        let mut short = Vec::new();
        let mut long = Vec::new();
        for seed in 0..50 {
            let x = ar1(20_000, 0.999, 7 + seed); // memory 1000 samples
            short.push(trend(&x, 1.0, 100).unwrap().residual_lag1);
            let y = ar1(20_000, 0.9, 7 + seed); // memory 10
            long.push(trend(&y, 1.0, 100).unwrap().residual_lag1);
        }
        let (s, l) = (mean(&short), mean(&long));
        assert!(s > 0.5 && l.abs() < 0.1, "short {s} long {l}");
    }
}
