//! Error bars from the data: a moving-block bootstrap over the window and the
//! spread over K contiguous sub-windows.
//!
//! The series are strongly autocorrelated (the flow's memory reaches
//! seconds), so resampling single samples would make the error bars far too
//! small. The moving-block bootstrap (Kuensch 1989) resamples blocks of B
//! consecutive samples with replacement, which keeps the correlation inside
//! a block; it is right when B is longer than the memory of the statistic.
//! The sub-window spread needs no such assumption beyond the sub-windows
//! being nearly independent, but it rests on only K values. Each estimate
//! reports both, and `se` is the larger: a statistic whose memory outlasts
//! the blocks shows it as a sub-window spread above the bootstrap's.
//!
//! The bootstrap resamples the aligned interior samples (F_k, V_k, dF/dt_k,
//! dV/dt_k) after the derivatives are taken, so no difference spans the
//! join of two blocks. The random stream has a fixed seed: the same log gives
//! the same error bars.

use super::stats::{mean, pearson, sample_std_dev, std_dev};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use serde::Serialize;

/// How the error bars are computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UncertaintySpec {
    /// Contiguous sub-windows of equal length (the paper's 100-200 s window
    /// in four gives 25 s each).
    pub subwindows: usize,
    /// Bootstrap block length, s; None means a twentieth of the window.
    pub block: Option<f64>,
    /// Bootstrap replicates.
    pub replicates: usize,
    /// Seed of the bootstrap's random stream.
    pub seed: u64,
}

impl Default for UncertaintySpec {
    fn default() -> Self {
        UncertaintySpec {
            subwindows: 4,
            block: None,
            replicates: 400,
            seed: 1,
        }
    }
}

/// One statistic with its error bars.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Estimate {
    /// Over the whole window.
    pub value: f64,
    /// Standard error to quote: the larger of the two below.
    pub se: f64,
    /// Standard deviation of the bootstrap replicates.
    pub se_bootstrap: f64,
    /// 2.5 % and 97.5 % percentiles of the bootstrap replicates.
    pub ci95_bootstrap: (f64, f64),
    /// The statistic in each sub-window, in time order.
    pub subwindows: Vec<f64>,
    /// Standard deviation of the sub-window values (n - 1) over sqrt(K).
    pub se_subwindows: f64,
}

/// The bootstrap and sub-window error bars of the `spectra` numbers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Uncertainty {
    /// Bootstrap block length, s (and in samples).
    pub block: f64,
    pub block_samples: usize,
    pub replicates: usize,
    pub seed: u64,
    /// Number and length (s) of the sub-windows.
    pub subwindows: usize,
    pub subwindow_length: f64,
    pub force_mean: Estimate,
    pub force_std: Estimate,
    pub speed_mean: Estimate,
    pub speed_std: Estimate,
    pub rho_df_v: Estimate,
    pub rho_df_dv: Estimate,
}

/// The four aligned series of the interior samples.
pub struct Aligned<'a> {
    pub force: &'a [f64],
    pub speed: &'a [f64],
    pub dforce: &'a [f64],
    pub dspeed: &'a [f64],
}

/// The six statistics, in the order of [`Uncertainty`]'s estimates.
pub type Stats = [f64; 6];

/// The statistics of aligned series (for the whole window and each
/// sub-window).
pub fn statistics(a: &Aligned) -> Stats {
    [
        mean(a.force),
        std_dev(a.force),
        mean(a.speed),
        std_dev(a.speed),
        pearson(a.dforce, a.speed),
        pearson(a.dforce, a.dspeed),
    ]
}

/// The six statistics of one bootstrap replicate, in one pass over the
/// blocks starting at `starts` (each `b` samples, the last cut to `n`).
fn replicate(a: &Aligned, starts: &[usize], b: usize, n: usize) -> Stats {
    // Sums of F, V, dF, dV, their squares and the two cross products,
    // shifted by the first sample for accuracy.
    let (f0, v0, d0, e0) = (a.force[0], a.speed[0], a.dforce[0], a.dspeed[0]);
    let mut s = [0.0f64; 10];
    let mut left = n;
    for &i in starts {
        let len = b.min(left);
        for k in i..i + len {
            let (f, v, d, e) = (
                a.force[k] - f0,
                a.speed[k] - v0,
                a.dforce[k] - d0,
                a.dspeed[k] - e0,
            );
            s[0] += f;
            s[1] += f * f;
            s[2] += v;
            s[3] += v * v;
            s[4] += d;
            s[5] += d * d;
            s[6] += e;
            s[7] += e * e;
            s[8] += d * v;
            s[9] += d * e;
        }
        left -= len;
        if left == 0 {
            break;
        }
    }
    let m = n as f64;
    let (mf, mv, md, me) = (s[0] / m, s[2] / m, s[4] / m, s[6] / m);
    let var = |sq: f64, mu: f64| (sq / m - mu * mu).max(0.0);
    let (vf, vv, vd, ve) = (var(s[1], mf), var(s[3], mv), var(s[5], md), var(s[7], me));
    let cov_dv = s[8] / m - md * mv;
    let cov_de = s[9] / m - md * me;
    [
        mf + f0,
        vf.sqrt(),
        mv + v0,
        vv.sqrt(),
        cov_dv / (vd * vv).sqrt(),
        cov_de / (vd * ve).sqrt(),
    ]
}

/// Standard error of a mean of `values` from their spread: sd (n - 1) over
/// sqrt(n); NaN for fewer than two.
pub fn se_of(values: &[f64]) -> f64 {
    sample_std_dev(values) / (values.len() as f64).sqrt()
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let x = q * (sorted.len() - 1) as f64;
    let (i, w) = (x.floor() as usize, x - x.floor());
    let j = (i + 1).min(sorted.len() - 1);
    sorted[i] + w * (sorted[j] - sorted[i])
}

/// Error bars of the statistics of `a` (sampled every `dt`); `full` holds
/// the whole window's values and `sub` each sub-window's (in the order of
/// [`Stats`]).
pub fn uncertainty(
    a: &Aligned,
    dt: f64,
    full: Stats,
    sub: &[Stats],
    spec: &UncertaintySpec,
) -> Uncertainty {
    let n = a.force.len();
    let duration = n as f64 * dt;
    let block_s = spec.block.unwrap_or(duration / 20.0);
    let b = ((block_s / dt).round() as usize).clamp(1, n.max(1));
    let mut rng = Pcg64::seed_from_u64(spec.seed ^ 0xB007_57A9);
    let blocks = n.div_ceil(b);
    let mut starts = vec![0usize; blocks];
    let mut reps: Vec<Stats> = Vec::with_capacity(spec.replicates);
    if n > 0 {
        for _ in 0..spec.replicates {
            for s in &mut starts {
                *s = rng.random_range(0..=n - b);
            }
            reps.push(replicate(a, &starts, b, n));
        }
    }
    let estimate = |j: usize| {
        let mut r: Vec<f64> = reps
            .iter()
            .map(|s| s[j])
            .filter(|v| v.is_finite())
            .collect();
        r.sort_by(f64::total_cmp);
        let se_bootstrap = std_dev(&r);
        let subwindows: Vec<f64> = sub.iter().map(|s| s[j]).collect();
        let se_subwindows = se_of(&subwindows);
        Estimate {
            value: full[j],
            se: se_bootstrap.max(se_subwindows),
            se_bootstrap,
            ci95_bootstrap: (percentile(&r, 0.025), percentile(&r, 0.975)),
            subwindows,
            se_subwindows,
        }
    };
    Uncertainty {
        block: b as f64 * dt,
        block_samples: b,
        replicates: spec.replicates,
        seed: spec.seed,
        subwindows: sub.len(),
        subwindow_length: if sub.is_empty() {
            0.0
        } else {
            duration / sub.len() as f64
        },
        force_mean: estimate(0),
        force_std: estimate(1),
        speed_mean: estimate(2),
        speed_std: estimate(3),
        rho_df_v: estimate(4),
        rho_df_dv: estimate(5),
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// AR(1) series x_k = phi x_{k-1} + e_k, e uniform on (-0.5, 0.5) (a
    /// deterministic LCG, so a test is the same on every machine; also the
    /// red noise of `trend`'s tests).
    pub(crate) fn ar1(n: usize, phi: f64, seed: u64) -> Vec<f64> {
        let mut state = seed;
        let mut x = 0.0;
        (0..n)
            .map(|_| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let e = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                x = phi * x + e;
                x
            })
            .collect()
    }

    #[test]
    fn one_pass_replicate_matches_the_direct_statistics() {
        let f = ar1(1000, 0.9, 1);
        let v = ar1(1000, 0.5, 2);
        let d = ar1(1000, 0.0, 3);
        let e = ar1(1000, 0.3, 4);
        let a = Aligned {
            force: &f,
            speed: &v,
            dforce: &d,
            dspeed: &e,
        };
        // Blocks covering the series in order give the series itself.
        let starts: Vec<usize> = (0..10).map(|k| 100 * k).collect();
        let r = replicate(&a, &starts, 100, 1000);
        let s = statistics(&a);
        for j in 0..6 {
            assert!(
                (r[j] - s[j]).abs() < 1e-9 * s[j].abs().max(1.0),
                "{j}: {} {}",
                r[j],
                s[j]
            );
        }
    }

    #[test]
    fn the_block_bootstrap_finds_the_standard_error_of_a_correlated_mean() {
        // AR(1), phi = 0.9: the standard error of the mean is
        // sigma_e / (1 - phi) / sqrt(n), with sigma_e^2 = 1/12.
        let n = 40_000;
        let phi = 0.9;
        let f = ar1(n, phi, 7);
        let z = ar1(n, 0.5, 10);
        let d = ar1(n, 0.0, 8);
        let e = ar1(n, 0.0, 9);
        let a = Aligned {
            force: &f,
            speed: &z,
            dforce: &d,
            dspeed: &e,
        };
        let spec = UncertaintySpec {
            block: Some(200.0),
            ..UncertaintySpec::default()
        };
        let u = uncertainty(&a, 1.0, statistics(&a), &[], &spec);
        let expect = (1.0f64 / 12.0).sqrt() / (1.0 - phi) / (n as f64).sqrt();
        let got = u.force_mean.se_bootstrap;
        assert!((got / expect - 1.0).abs() < 0.25, "{got} vs {expect}");
        // Blocks of one sample ignore the memory: far too small.
        let naive = uncertainty(
            &a,
            1.0,
            statistics(&a),
            &[],
            &UncertaintySpec {
                block: Some(1.0),
                ..spec
            },
        );
        assert!(naive.force_mean.se_bootstrap < 0.4 * expect);
        // Same seed, same bars (NaN sub-window bars: compare the text).
        let again = uncertainty(&a, 1.0, statistics(&a), &[], &spec);
        assert_eq!(format!("{u:?}"), format!("{again:?}"));
    }
}
