//! The `spectra` analysis of one log: every number the command prints, in one
//! serialisable struct, plus the curves the plots need.

use super::error::{AnalysisError, Result};
use super::multitaper::{detect, sine_multitaper, Detection, DEFAULT_FALSE_ALARM, DEFAULT_TAPERS};
use super::power::{detection_power, LinePower};
use super::regime::{classify, Classification};
use super::series::{sampling_note, window, Difference, Log, Series, WindowSpec};
use super::spectrum::{acf, ccf, fundamental, periodogram, Fundamental, PeakSpec, Spectrum};
use super::stats::{detrended, mean, pearson, std_dev};
use super::trend::{trend, Trend, DEFAULT_TREND_BATCHES};
use super::uncertainty::{
    se_of, statistics, uncertainty, Aligned, Estimate, Uncertainty, UncertaintySpec,
};
use serde::Serialize;
use std::io::Write;
use std::path::Path;

/// Options of the `spectra` analysis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpectraSpec {
    /// Window and time grid.
    pub window: WindowSpec,
    /// Fundamental search band and prominence threshold.
    pub peak: PeakSpec,
    /// |rho(dF/dt, V)| above which the correlation is significant (paper: 0.5).
    pub rho_significant: f64,
    /// Tapers of the smoothed spectrum (`multitaper`).
    pub tapers: usize,
    /// Global false-alarm probability of the fundamental test.
    pub false_alarm: f64,
    /// Error bars.
    pub uncertainty: UncertaintySpec,
    /// Lags of the cross-correlation of `<F>` with `<V>`: |L| up to this, s.
    pub ccf_max_lag: f64,
    /// Batches of the stationarity test (`trend`).
    pub trend_batches: usize,
    /// How d<F>/dt and d<V>/dt are taken, and paired with <V>.
    pub difference: Difference,
    /// The lag scan rho(dF/dt(t + s), V(t)) for |s| up to this, s (None:
    /// not computed).
    pub lag_scan: Option<f64>,
}

/// Default `ccf_max_lag`, s: longer than the force-velocity cycles of the
/// paper bed (tens to hundreds of ms), shorter than a 25 s sub-window.
pub const DEFAULT_CCF_MAX_LAG: f64 = 0.5;

impl Default for SpectraSpec {
    fn default() -> Self {
        Self {
            window: WindowSpec::default(),
            peak: PeakSpec::default(),
            rho_significant: super::regime::RHO_SIGNIFICANT,
            tapers: DEFAULT_TAPERS,
            false_alarm: DEFAULT_FALSE_ALARM,
            uncertainty: UncertaintySpec::default(),
            ccf_max_lag: DEFAULT_CCF_MAX_LAG,
            trend_batches: DEFAULT_TREND_BATCHES,
            difference: Difference::Central,
            lag_scan: None,
        }
    }
}

impl SpectraSpec {
    /// Refuses settings the analysis cannot honour, naming the option; the
    /// window is checked by `series::window` against the log itself.
    pub fn check(&self) -> Result<()> {
        let bad = |m: String| Err(AnalysisError::new(m));
        let (fmin, fmax) = (self.peak.f_min, self.peak.f_max);
        if let (Some(lo), Some(hi)) = (fmin, fmax) {
            if lo >= hi || lo.is_nan() || hi.is_nan() {
                return bad(format!("--fmin {lo} must be below --fmax {hi}"));
            }
        }
        for (name, v) in [("--fmin", fmin), ("--fmax", fmax)] {
            if let Some(v) = v {
                if !(v.is_finite() && v >= 0.0) {
                    return bad(format!("{name} must be a frequency >= 0 in Hz, got {v}"));
                }
            }
        }
        if !(1..=64).contains(&self.tapers) {
            return bad(format!("--tapers must be 1 to 64, got {}", self.tapers));
        }
        if !(self.false_alarm > 0.0 && self.false_alarm < 1.0) {
            return bad(format!(
                "--false-alarm must lie strictly between 0 and 1, got {}",
                self.false_alarm
            ));
        }
        let u = &self.uncertainty;
        if u.subwindows == 1 || u.subwindows > 1000 {
            return bad(format!(
                "--subwindows must be 0 (none) or 2 to 1000, got {}",
                u.subwindows
            ));
        }
        if let Some(b) = u.block {
            if !(b.is_finite() && b > 0.0) {
                return bad(format!("--block must be a positive time in s, got {b}"));
            }
        }
        if !(self.ccf_max_lag.is_finite() && self.ccf_max_lag > 0.0) {
            return bad(format!(
                "--ccf-max-lag must be a positive time in s, got {}",
                self.ccf_max_lag
            ));
        }
        if let Some(s) = self.lag_scan {
            if !(s.is_finite() && s > 0.0) {
                return bad(format!("--lag-scan must be a positive time in s, got {s}"));
            }
        }
        if !(3..=10_000).contains(&self.trend_batches) {
            return bad(format!(
                "--trend-batches must be 3 to 10000 (the test has batches - 2 degrees of freedom), got {}",
                self.trend_batches
            ));
        }
        if !(1..=100_000).contains(&u.replicates) {
            return bad(format!(
                "--replicates must be 1 to 100000, got {}",
                u.replicates
            ));
        }
        Ok(())
    }
}

/// The smoothed spectrum's test in one sub-window.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SubWindow {
    /// First and last time, s.
    pub t_from: f64,
    pub t_to: f64,
    /// The test on `<F>` and on `<V>`.
    pub force: Option<Detection>,
    pub speed: Option<Detection>,
}

/// One extreme of the cross-correlation of `<F>` with `<V>`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CcfExtreme {
    /// Lag L, s: corr(F(t + L), V(t)); L < 0: `<F>` leads `<V>`.
    pub lag: f64,
    pub value: f64,
    /// The extreme of each sub-window, in time order.
    pub subwindow_lags: Vec<f64>,
    pub subwindow_values: Vec<f64>,
    /// Standard errors from the sub-windows' spread (NaN without them).
    pub lag_se: f64,
    pub value_se: f64,
}

/// When `<F>` and `<V>` move together and in which order: the extremes of
/// the cross-correlation of the two series, each less its straight-line
/// trend over the window (a falling `<F>` would otherwise set every lag).
/// A quarter-period lag (F following V) makes rho(dF/dt, V) high and
/// rho(dF/dt, dV/dt) small, as the paper's Table 2; an anti-phase part
/// makes rho(dF/dt, dV/dt) negative.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ForceSpeedCcf {
    /// Lags searched, |L| up to this, s.
    pub max_lag: f64,
    /// corr(F(t), V(t)).
    pub at_zero: f64,
    pub lowest: CcfExtreme,
    pub highest: CcfExtreme,
}

/// A lag (s) and the correlation there.
type LagValue = (f64, f64);

/// The lag (s) and value of the lowest and the highest entry of `c`
/// (lags -m .. m samples of `dt`).
fn extremes(c: &[f64], dt: f64) -> (LagValue, LagValue) {
    let m = (c.len() / 2) as f64;
    let at = |k: usize| ((k as f64 - m) * dt, c[k]);
    let lo = (0..c.len())
        .min_by(|&i, &j| c[i].total_cmp(&c[j]))
        .unwrap_or(0);
    let hi = (0..c.len())
        .max_by(|&i, &j| c[i].total_cmp(&c[j]))
        .unwrap_or(0);
    (at(lo), at(hi))
}

impl ForceSpeedCcf {
    /// From the whole window's ccf and the sub-windows' ones.
    fn of(c: &[f64], subs: &[Vec<f64>], dt: f64) -> Self {
        let (lo, hi) = extremes(c, dt);
        let sub: Vec<_> = subs.iter().map(|s| extremes(s, dt)).collect();
        let extreme = |(lag, value): LagValue, pick: fn(&(LagValue, LagValue)) -> LagValue| {
            let lags: Vec<f64> = sub.iter().map(|e| pick(e).0).collect();
            let values: Vec<f64> = sub.iter().map(|e| pick(e).1).collect();
            CcfExtreme {
                lag,
                value,
                lag_se: se_of(&lags),
                value_se: se_of(&values),
                subwindow_lags: lags,
                subwindow_values: values,
            }
        };
        ForceSpeedCcf {
            max_lag: (c.len() / 2) as f64 * dt,
            at_zero: c.get(c.len() / 2).copied().unwrap_or(f64::NAN),
            lowest: extreme(lo, |e| e.0),
            highest: extreme(hi, |e| e.1),
        }
    }
}

/// Mean and standard deviation of one quantity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Moments {
    /// Mean over the window.
    pub mean: f64,
    /// Population standard deviation over the window.
    pub std: f64,
}

impl Moments {
    fn of(x: &[f64]) -> Self {
        Self {
            mean: mean(x),
            std: std_dev(x),
        }
    }
}

/// Numbers of the `spectra` command for one log (the JSON output).
#[derive(Debug, Clone, Serialize)]
pub struct SpectraReport {
    /// Log file.
    pub source: String,
    /// Run label (rate comment or path).
    pub label: String,
    /// The log column analysed as `<F>` (`mean_force`, paper Eq. 4, unless asked otherwise).
    pub force_column: String,
    /// The log column analysed as `<V>` (`mean_speed`, paper Eq. 5, unless asked otherwise).
    pub speed_column: String,
    /// First and last time of the window, s.
    pub t_from: f64,
    /// Last time of the window, s.
    pub t_to: f64,
    /// Samples in the window.
    pub samples: usize,
    /// Sample spacing, s.
    pub dt: f64,
    /// Whether the window was resampled onto the grid.
    pub resampled: bool,
    /// Samples of the grid behind each sample: 1, or the block length of
    /// `--average` (the series are then block means over `dt`).
    pub averaged: usize,
    /// How the derivatives were taken and paired with <V>.
    pub difference: Difference,
    /// Interval spanned by one difference (2 dt central, dt forward or
    /// backward), s.
    pub derivative_interval: f64,
    /// `<F>`.
    pub force: Moments,
    /// `<V>`, m/s.
    pub speed: Moments,
    /// `d<F>/dt`, 1/s.
    pub dforce_dt: Moments,
    /// `d<V>/dt`, m/s^2.
    pub dspeed_dt: Moments,
    /// rho(dF/dt, V), paper Eq. 6 / Table 2.
    pub rho_df_v: f64,
    /// rho(dF/dt, dV/dt), paper Table 2.
    pub rho_df_dv: f64,
    /// Spectral bin width, Hz.
    pub df: f64,
    /// Lowest and highest frequency the fundamental tests searched, Hz.
    pub search_band: (f64, f64),
    /// Discharge frequency f_d = R_d / 60, Hz, when the log states the rate.
    /// Periodic removal puts lines at f_d and its harmonics; a fundamental
    /// there is the schedule, not the flow (the paper's T_d = 0.1 s at 600/min).
    pub discharge_frequency: Option<f64>,
    /// Highest bin of the raw periodogram of `<F>` (the paper's "highest
    /// peak"), with its prominence.
    pub force_fundamental: Option<Fundamental>,
    /// Highest bin of the raw periodogram of `<V>`.
    pub speed_fundamental: Option<Fundamental>,
    /// Tapers of the smoothed spectrum.
    pub tapers: usize,
    /// The fundamental test on the smoothed spectrum of `<F>`: what the
    /// regime uses.
    pub force_detection: Option<Detection>,
    /// The same for `<V>`.
    pub speed_detection: Option<Detection>,
    /// The test in each sub-window (how stable the fundamental is).
    pub subwindows: Vec<SubWindow>,
    /// Error bars of the moments and correlations.
    pub uncertainty: Uncertainty,
    /// Whether `<F>`'s level moves over the window (None: the window has
    /// fewer samples than batches).
    pub force_trend: Option<Trend>,
    /// The same for `<V>`.
    pub speed_trend: Option<Trend>,
    /// The cross-correlation of `<F>` with `<V>`: its extremes and lags.
    pub force_speed_ccf: ForceSpeedCcf,
    /// Flow regime and the reason.
    pub regime: Classification,
    /// rho(dF/dt(t + s), V(t)) against s, when asked for (`--lag-scan`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lag_scan: Option<Vec<LagPoint>>,
    /// The line test's power at chosen frequencies (`attach_power`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub power: Option<RunPower>,
}

/// The detection power of the line test on one run's <F> and <V>.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunPower {
    pub force: Vec<LinePower>,
    pub speed: Vec<LinePower>,
}

/// One lag of the scan: rho(dF/dt(t + s), V(t)) over the window, with the
/// spread of the sub-windows' values over sqrt(K) as its error bar.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LagPoint {
    /// s, in s: > 0, the force's change after the velocity sample.
    pub lag: f64,
    pub value: f64,
    pub se: f64,
}

/// rho(d[k + j], v[k]) for j = -max .. max, over the overlapping part of
/// `d` and `v` (aligned: d[k] pairs with v[k]).
pub fn lag_scan_values(d: &[f64], v: &[f64], max: usize) -> Vec<f64> {
    let n = d.len().min(v.len());
    let max = max.min(n.saturating_sub(2));
    (0..=2 * max)
        .map(|i| {
            let j = i as isize - max as isize;
            let m = n - j.unsigned_abs();
            if j >= 0 {
                pearson(&d[j as usize..j as usize + m], &v[..m])
            } else {
                pearson(&d[..m], &v[j.unsigned_abs()..j.unsigned_abs() + m])
            }
        })
        .collect()
}

/// The report together with the curves behind it (for plots and CSV output).
#[derive(Debug, Clone)]
pub struct SpectraAnalysis {
    /// The numbers.
    pub report: SpectraReport,
    /// The window.
    pub series: Series,
    /// `d<F>/dt` at samples 1 .. n-2.
    pub dforce: Vec<f64>,
    /// `d<V>/dt` at samples 1 .. n-2.
    pub dspeed: Vec<f64>,
    /// Normalised ACF of `<F>`, lags k dt.
    pub acf_force: Vec<f64>,
    /// Normalised ACF of `<V>`.
    pub acf_speed: Vec<f64>,
    /// Power spectrum of `<F>`.
    pub psd_force: Spectrum,
    /// Power spectrum of `<V>`.
    pub psd_speed: Spectrum,
    /// Smoothed (sine-multitaper) spectrum of `<F>`.
    pub mt_force: Spectrum,
    /// Smoothed spectrum of `<V>`.
    pub mt_speed: Spectrum,
    /// corr(F(t + L), V(t)), L = -m .. m samples (`force_speed_ccf.max_lag`).
    pub ccf_force_speed: Vec<f64>,
}

/// The smoothed spectrum of `x` and its fundamental test.
fn smoothed(x: &[f64], dt: f64, spec: &SpectraSpec) -> (Spectrum, Option<Detection>) {
    let mt = sine_multitaper(x, dt, spec.tapers);
    let (lo, hi) = spec.peak.bins(mt.df, mt.power.len());
    let d = detect(&mt, spec.tapers, lo, hi, spec.false_alarm);
    (mt, d)
}

/// The derivatives of a window by the scheme `diff`.
fn derivatives(s: &Series, diff: Difference) -> (Vec<f64>, Vec<f64>) {
    (
        diff.derivative(&s.force, s.dt),
        diff.derivative(&s.speed, s.dt),
    )
}

/// The four series aligned on the samples the derivatives pair with.
fn aligned<'a>(
    s: &'a Series,
    dforce: &'a [f64],
    dspeed: &'a [f64],
    diff: Difference,
) -> Aligned<'a> {
    let at = diff.paired(s.len());
    Aligned {
        force: &s.force[at.clone()],
        speed: &s.speed[at],
        dforce,
        dspeed,
    }
}

/// corr(F(t + L), V(t)) of the window's detrended series.
fn force_speed_ccf(s: &Series, max_lag: usize) -> Vec<f64> {
    ccf(&detrended(&s.force), &detrended(&s.speed), max_lag)
}

/// Runs the full `spectra` analysis on one log.
pub fn analyse(log: &Log, spec: &SpectraSpec) -> Result<SpectraAnalysis> {
    let series = window(log, &spec.window)?;
    let dt = series.dt;
    let diff = spec.difference;
    let (dforce, dspeed) = derivatives(&series, diff);
    // Each difference is paired with one sample of V (the scheme's).
    let v_inner = &series.speed[diff.paired(series.len())];
    let rho_df_v = pearson(&dforce, v_inner);
    let rho_df_dv = pearson(&dforce, &dspeed);
    let acf_force = acf(&series.force);
    let acf_speed = acf(&series.speed);
    let psd_force = periodogram(&series.force, dt);
    let psd_speed = periodogram(&series.speed, dt);
    let ff = fundamental(&psd_force, &spec.peak);
    let vf = fundamental(&psd_speed, &spec.peak);
    if !rho_df_v.is_finite() {
        return Err(AnalysisError::new(format!(
            "{}: rho(dF/dt, V) is undefined on this window: mean_force or mean_speed is constant",
            log.source
        )));
    }
    let (mt_force, force_detection) = smoothed(&series.force, dt, spec);
    let (mt_speed, speed_detection) = smoothed(&series.speed, dt, spec);
    // Sub-windows: contiguous, equal, each analysed as a window of its own.
    let k = spec.uncertainty.subwindows;
    let n = series.len();
    let part = n.checked_div(k).unwrap_or(0);
    let mut sub_stats = Vec::new();
    let mut subwindows = Vec::new();
    let max_lag = (spec.ccf_max_lag / dt).round() as usize;
    let mut sub_ccf = Vec::new();
    let scan_lags = spec.lag_scan.map(|s| (s / dt).round() as usize);
    let mut sub_scans = Vec::new();
    if k >= 2 && part >= super::series::MIN_SAMPLES {
        for j in 0..k {
            let sub = Series {
                t0: series.time(j * part),
                dt,
                resampled: series.resampled,
                averaged: series.averaged,
                force: series.force[j * part..(j + 1) * part].to_vec(),
                speed: series.speed[j * part..(j + 1) * part].to_vec(),
            };
            let (df, dv) = derivatives(&sub, diff);
            let a = aligned(&sub, &df, &dv, diff);
            if let Some(m) = scan_lags {
                sub_scans.push(lag_scan_values(a.dforce, a.speed, m));
            }
            sub_stats.push(statistics(&a));
            sub_ccf.push(force_speed_ccf(&sub, max_lag));
            subwindows.push(SubWindow {
                t_from: sub.t0,
                t_to: sub.time(part - 1),
                force: smoothed(&sub.force, dt, spec).1,
                speed: smoothed(&sub.speed, dt, spec).1,
            });
        }
    }
    let ccf_force_speed = force_speed_ccf(&series, max_lag);
    let force_speed_ccf = ForceSpeedCcf::of(&ccf_force_speed, &sub_ccf, dt);
    let all = aligned(&series, &dforce, &dspeed, diff);
    let lag_scan = scan_lags.map(|m| {
        let whole = lag_scan_values(all.dforce, all.speed, m);
        let half = (whole.len() / 2) as f64;
        whole
            .iter()
            .enumerate()
            .map(|(i, &value)| {
                let subs: Vec<f64> = sub_scans.iter().filter_map(|s| s.get(i).copied()).collect();
                LagPoint {
                    lag: (i as f64 - half) * dt,
                    value,
                    se: if subs.len() >= 2 {
                        se_of(&subs)
                    } else {
                        f64::NAN
                    },
                }
            })
            .collect()
    });
    let uncertainty = uncertainty(&all, dt, statistics(&all), &sub_stats, &spec.uncertainty);
    let regime = classify(
        rho_df_v,
        force_detection.is_some_and(|d| d.evident),
        speed_detection.is_some_and(|d| d.evident),
        spec.rho_significant,
    );
    let report = SpectraReport {
        source: log.source.clone(),
        label: log.label.clone(),
        force_column: log.columns.force.clone(),
        speed_column: log.columns.speed.clone(),
        t_from: series.t0,
        t_to: series.time(series.len() - 1),
        samples: series.len(),
        dt,
        resampled: series.resampled,
        averaged: series.averaged,
        difference: diff,
        derivative_interval: diff.span() as f64 * dt,
        force: Moments::of(&series.force),
        speed: Moments::of(&series.speed),
        dforce_dt: Moments::of(&dforce),
        dspeed_dt: Moments::of(&dspeed),
        rho_df_v,
        rho_df_dv,
        df: psd_force.df,
        search_band: {
            let (lo, hi) = spec.peak.bins(mt_force.df, mt_force.power.len());
            (lo as f64 * mt_force.df, hi as f64 * mt_force.df)
        },
        discharge_frequency: log.rate_per_min.map(|r| r / 60.0),
        force_fundamental: ff,
        speed_fundamental: vf,
        tapers: spec.tapers,
        force_detection,
        speed_detection,
        subwindows,
        uncertainty,
        force_trend: trend(&series.force, dt, spec.trend_batches),
        speed_trend: trend(&series.speed, dt, spec.trend_batches),
        force_speed_ccf,
        regime,
        lag_scan,
        power: None,
    };
    Ok(SpectraAnalysis {
        report,
        series,
        dforce,
        dspeed,
        acf_force,
        acf_speed,
        psd_force,
        psd_speed,
        mt_force,
        mt_speed,
        ccf_force_speed,
    })
}

impl SpectraAnalysis {
    /// Measures the line test's power on this window's <F> and <V> at
    /// `freqs` and at each series' own highest candidate (`power` module),
    /// with the test of `spec`, and keeps it in the report.
    pub fn attach_power(&mut self, spec: &SpectraSpec, freqs: &[f64], phases: usize, level: f64) {
        let at = |x: &[f64], own: Option<&Detection>| {
            let mut f: Vec<f64> = freqs.to_vec();
            if let Some(d) = own {
                if !f.iter().any(|&g| (g - d.freq).abs() <= d.resolution) {
                    f.push(d.freq);
                }
            }
            detection_power(x, self.series.dt, spec, &f, phases, level)
        };
        let force = at(&self.series.force, self.report.force_detection.as_ref());
        let speed = at(&self.series.speed, self.report.speed_detection.as_ref());
        self.report.power = Some(RunPower { force, speed });
    }
}

/// Which harmonic n of the discharge frequency f* sits on (within one bin), if any.
pub fn discharge_harmonic(f: &Fundamental, f_d: Option<f64>, df: f64) -> Option<u32> {
    harmonic_of(f.freq, f_d, df)
}

/// Which harmonic n of f_d the frequency `freq` sits on within `tol`, if any.
fn harmonic_of(freq: f64, f_d: Option<f64>, tol: f64) -> Option<u32> {
    let f_d = f_d?;
    let n = (freq / f_d).round();
    (n >= 1.0 && (freq - n * f_d).abs() <= tol).then_some(n as u32)
}

fn fund_text(f: &Option<Fundamental>, f_d: Option<f64>, df: f64) -> String {
    match f {
        None => "none (empty band)".to_string(),
        Some(f) => {
            let note = match discharge_harmonic(f, f_d, df) {
                Some(1) => {
                    " = discharge frequency R_d/60 (use --fmax to look below it)".to_string()
                }
                Some(n) => {
                    format!(" = {n} x discharge frequency R_d/60 (use --fmax to look below it)")
                }
                None => String::new(),
            };
            format!(
                "{} f* = {:.4} Hz, T* = {:.3} s, prominence {:.1} (threshold {:.1}){note}",
                if f.evident {
                    "evident:"
                } else {
                    "not evident:"
                },
                f.freq,
                f.period,
                f.prominence,
                f.threshold
            )
        }
    }
}

fn detection_text(d: &Option<Detection>, f_d: Option<f64>) -> String {
    match d {
        None => "none (empty band)".to_string(),
        Some(d) => format!(
            "{} f* = {:.4} +- {:.4} Hz, T* = {:.3} s, ratio {:.2} (threshold {:.2}, p = {:.2e}){}",
            if d.evident {
                "evident:"
            } else {
                "not evident:"
            },
            d.freq,
            d.resolution,
            d.period,
            d.ratio,
            d.threshold,
            d.p_value,
            schedule_note(d, f_d)
        ),
    }
}

impl SpectraAnalysis {
    /// `acf.csv` (lag, both autocorrelations) and `psd.csv` (frequency, both
    /// periodograms) in `dir`, for plotting elsewhere.
    pub fn write_curves(&self, dir: &Path) -> Result<()> {
        let open = |name: &str| {
            let p = dir.join(name);
            crate::io::out_path::create_output(&p)
                .map(std::io::BufWriter::new)
                .map_err(AnalysisError::new)
                .map(|w| (w, p))
        };
        let err = |p: &Path, e: std::io::Error| {
            AnalysisError::new(format!("{}: cannot write: {e}", p.display()))
        };
        let (mut w, p) = open("acf.csv")?;
        writeln!(w, "lag,rho_force,rho_speed").map_err(|e| err(&p, e))?;
        for k in 0..self.acf_force.len() {
            writeln!(
                w,
                "{:e},{:e},{:e}",
                k as f64 * self.series.dt,
                self.acf_force[k],
                self.acf_speed[k]
            )
            .map_err(|e| err(&p, e))?;
        }
        w.flush().map_err(|e| err(&p, e))?;
        let (mut w, p) = open("ccf.csv")?;
        writeln!(w, "lag,rho_force_speed").map_err(|e| err(&p, e))?;
        let m = (self.ccf_force_speed.len() / 2) as f64;
        for (k, c) in self.ccf_force_speed.iter().enumerate() {
            writeln!(w, "{:e},{:e}", (k as f64 - m) * self.series.dt, c).map_err(|e| err(&p, e))?;
        }
        w.flush().map_err(|e| err(&p, e))?;
        let (mut w, p) = open("psd.csv")?;
        writeln!(w, "f,psd_force,psd_speed").map_err(|e| err(&p, e))?;
        for k in 0..self.psd_force.power.len() {
            writeln!(
                w,
                "{:e},{:e},{:e}",
                self.psd_force.freq(k),
                self.psd_force.power[k],
                self.psd_speed.power[k]
            )
            .map_err(|e| err(&p, e))?;
        }
        w.flush().map_err(|e| err(&p, e))
    }
}

/// Which harmonic n of the discharge frequency a detection sits on (within
/// its resolution), if any: removal at a fixed period puts lines there.
pub fn detection_harmonic(d: &Detection, f_d: Option<f64>) -> Option<u32> {
    harmonic_of(d.freq, f_d, d.resolution)
}

fn schedule_note(d: &Detection, f_d: Option<f64>) -> String {
    match detection_harmonic(d, f_d) {
        Some(n) => format!(
            " = {n} x discharge frequency R_d/60: the removal schedule (use --fmax to look below it)"
        ),
        None => String::new(),
    }
}

impl SpectraReport {
    /// The terminal table.
    pub fn to_table(&self) -> String {
        let mut s = String::new();
        let mut line = |k: &str, v: String| s.push_str(&format!("{k:<26} {v}\n"));
        line("log", format!("{} ({})", self.source, self.label));
        line(
            "series",
            format!("<F> = {}, <V> = {}", self.force_column, self.speed_column),
        );
        line(
            "window",
            format!(
                "t = {:.4} .. {:.4} s, {} samples, dt = {:.4e} s{}",
                self.t_from,
                self.t_to,
                self.samples,
                self.dt,
                sampling_note(self.resampled, self.averaged)
            ),
        );
        line("derivative", self.difference.describe(self.dt));
        if let Some(scan) = &self.lag_scan {
            let best = scan
                .iter()
                .filter(|p| p.value.is_finite())
                .max_by(|a, b| a.value.abs().total_cmp(&b.value.abs()));
            let at0 = scan
                .iter()
                .min_by(|a, b| a.lag.abs().total_cmp(&b.lag.abs()));
            if let (Some(b), Some(z)) = (best, at0) {
                line(
                    "lag scan",
                    format!(
                        "rho(dF/dt(t + s), V(t)): largest |rho| {:+.3} +- {:.3} at s = {:+.4} s, {:+.3} +- {:.3} at s = 0 (|s| <= {:.3} s)",
                        b.value,
                        b.se,
                        b.lag,
                        z.value,
                        z.se,
                        scan.last().map_or(0.0, |p| p.lag)
                    ),
                );
            }
        }
        let u = &self.uncertainty;
        let pm = |e: &Estimate| format!("{:.5e} +- {:.2e}", e.value, e.se);
        line(
            "<F>",
            format!("mean {}   std {}", pm(&u.force_mean), pm(&u.force_std)),
        );
        line(
            "<V> (m/s)",
            format!("mean {}   std {}", pm(&u.speed_mean), pm(&u.speed_std)),
        );
        line("<F> trend (1/s)", trend_text(&self.force_trend));
        line("<V> trend (m/s^2)", trend_text(&self.speed_trend));
        let m = |x: &Moments| format!("mean {:>12.5e}   std {:>12.5e}", x.mean, x.std);
        line("d<F>/dt (1/s)", m(&self.dforce_dt));
        line("d<V>/dt (m/s^2)", m(&self.dspeed_dt));
        // A window too short to split leaves no sub-windows: say so rather
        // than print an empty list or a NaN spread.
        let listed = |items: Vec<String>, sep: &str| {
            if items.is_empty() {
                "none".to_string()
            } else {
                items.join(sep)
            }
        };
        let rho = |e: &Estimate| {
            format!(
                "{:+.3} +- {:.3} (bootstrap {:.3}, 95 % {:+.3} .. {:+.3}; sub-windows {})",
                e.value,
                e.se,
                e.se_bootstrap,
                e.ci95_bootstrap.0,
                e.ci95_bootstrap.1,
                listed(
                    e.subwindows.iter().map(|v| format!("{v:+.3}")).collect(),
                    " "
                )
            )
        };
        line("rho(dF/dt, V)", rho(&u.rho_df_v));
        line("rho(dF/dt, dV/dt)", rho(&u.rho_df_dv));
        let c = &self.force_speed_ccf;
        let ext = |e: &CcfExtreme| {
            let subs = listed(
                e.subwindow_values
                    .iter()
                    .zip(&e.subwindow_lags)
                    .map(|(v, l)| format!("{v:+.3} at {l:+.3}"))
                    .collect(),
                ", ",
            );
            if e.value_se.is_finite() {
                format!(
                    "{:+.3} +- {:.3} at L = {:+.4} +- {:.4} s (sub-windows {subs})",
                    e.value, e.value_se, e.lag, e.lag_se
                )
            } else {
                format!(
                    "{:+.3} at L = {:+.4} s (sub-windows {subs}: no error bar)",
                    e.value, e.lag
                )
            }
        };
        line(
            "corr(F(t+L), V(t))",
            format!(
                "lowest {}, highest {}, at L = 0 {:+.3} (|L| <= {:.3} s; L < 0: <F> leads; +- from the sub-windows)",
                ext(&c.lowest),
                ext(&c.highest),
                c.at_zero,
                c.max_lag
            ),
        );
        let split = u.subwindow_length > 0.0;
        let spread = if split {
            format!(
                " and the spread of {} sub-windows of {:.2} s",
                u.subwindows, u.subwindow_length
            )
        } else {
            format!(
                " alone (the window is too short for sub-windows of {} samples)",
                super::series::MIN_SAMPLES
            )
        };
        line(
            "error bars",
            format!(
                "+- is {}a moving-block bootstrap ({} replicates, blocks of {:.3} s){spread}",
                if split { "the larger of " } else { "" },
                u.replicates,
                u.block
            ),
        );
        line("spectral bin", format!("{:.4e} Hz", self.df));
        if let Some(fd) = self.discharge_frequency {
            line("discharge frequency", format!("{fd:.4} Hz (R_d / 60)"));
        }
        let (fd, df) = (self.discharge_frequency, self.df);
        line(
            "fundamental <F>",
            fund_text(&self.force_fundamental, fd, df),
        );
        line(
            "fundamental <V>",
            fund_text(&self.speed_fundamental, fd, df),
        );
        line(
            "prominence",
            format!(
                "S(f*) / max(median S on [f*/2, f*), median S on (f*, 2 f*]), f* +-{} bins left out",
                super::spectrum::PEAK_GUARD_BINS
            ),
        );
        let f_d = self.discharge_frequency;
        line("smoothed <F>", detection_text(&self.force_detection, f_d));
        line("smoothed <V>", detection_text(&self.speed_detection, f_d));
        if let Some(d) = self.force_detection.or(self.speed_detection) {
            line(
                "smoothed test",
                format!(
                    "sine multitaper, {} tapers ({} dof a bin); ratio to the higher octave-side median against the chi-square level of global false-alarm {} over {:.0} cells",
                    self.tapers, d.dof, d.false_alarm, d.cells
                ),
            );
        }
        for (j, w) in self.subwindows.iter().enumerate() {
            let short = |d: &Option<Detection>| match d {
                Some(d) => format!(
                    "{:.4} Hz ({}, ratio {:.1})",
                    d.freq,
                    if d.evident { "evident" } else { "not evident" },
                    d.ratio
                ),
                None => "none".to_string(),
            };
            line(
                &format!("sub-window {}", j + 1),
                format!(
                    "t = {:.2} .. {:.2} s: <F> {}, <V> {}",
                    w.t_from,
                    w.t_to,
                    short(&w.force),
                    short(&w.speed)
                ),
            );
        }
        line(
            "regime",
            format!("{}: {}", self.regime.regime.describe(), self.regime.reason),
        );
        s
    }
}

/// A trend in the `spectra` table: slope, error bar, the change it makes
/// over the window, the test and its batches.
fn trend_text(t: &Option<Trend>) -> String {
    match t {
        Some(t) => format!(
            "{:+.3e} +- {:.2e} (change over the window {:+.3e}; t = {:+.2} against {:.2} at 5 %: {}; {} batches of {:.3} s, residual lag-1 correlation {:+.2})",
            t.slope,
            t.se,
            t.change,
            t.t,
            t.critical,
            if t.drifting { "drifting" } else { "level" },
            t.batches,
            t.batch_length,
            t.residual_lag1
        ),
        None => "none (fewer samples than batches)".to_string(),
    }
}

/// A trend in the `compare` table: slope +- se, marked when drifting.
fn trend_cell(t: &Option<Trend>) -> String {
    match t {
        Some(t) => format!(
            "{:+.2e} +- {:.1e}{}",
            t.slope,
            t.se,
            if t.drifting { " drifting" } else { "" }
        ),
        None => "-".to_string(),
    }
}

/// A `compare` cell for one extreme of the force-velocity ccf.
fn ccf_cell(e: &CcfExtreme) -> String {
    format!("{:+.3} at {:+.3} +- {:.3}", e.value, e.lag, e.lag_se)
}

/// One row of the `compare` table: its name and how to get a run's cell.
type Row<'a> = (&'static str, Box<dyn Fn(&SpectraReport) -> String + 'a>);

/// The `compare` table: a row per quantity, a column per run, then each
/// run's regime reason.
pub fn compare_table(reports: &[SpectraReport]) -> String {
    let fund = |f: &Option<Fundamental>| match f {
        Some(f) => format!("{:.4}{}", f.freq, if f.evident { "" } else { " (weak)" }),
        None => "-".to_string(),
    };
    let prom = |f: &Option<Fundamental>| {
        f.map_or("-".to_string(), |f| {
            format!("{:.1} / {:.1}", f.prominence, f.threshold)
        })
    };
    let pm = |e: &Estimate, digits: usize| format!("{:.*} +- {:.*}", digits, e.value, digits, e.se);
    let pme = |e: &Estimate| format!("{:.4e} +- {:.1e}", e.value, e.se);
    let det = |r: &SpectraReport, d: &Option<Detection>| match d {
        Some(d) => format!(
            "{:.4} +- {:.4} {}{} (ratio {:.1} / {:.1})",
            d.freq,
            d.resolution,
            if d.evident { "evident" } else { "weak" },
            match detection_harmonic(d, r.discharge_frequency) {
                Some(n) => format!(" = {n} f_d"),
                None => String::new(),
            },
            d.ratio,
            d.threshold
        ),
        None => "-".to_string(),
    };
    let rows: Vec<Row> = vec![
        ("run", Box::new(|r| r.label.clone())),
        (
            "<F>, <V> columns",
            Box::new(|r| format!("{}, {}", r.force_column, r.speed_column)),
        ),
        (
            "window (s)",
            Box::new(|r| format!("{:.1}..{:.1}", r.t_from, r.t_to)),
        ),
        ("dt (s)", Box::new(|r| format!("{:.3e}", r.dt))),
        (
            "d/dt over (s)",
            Box::new(|r| format!("{:.3e}", r.derivative_interval)),
        ),
        ("<F> mean", Box::new(|r| pm(&r.uncertainty.force_mean, 4))),
        ("<F> std", Box::new(|r| pm(&r.uncertainty.force_std, 4))),
        (
            "<V> mean (m/s)",
            Box::new(|r| pme(&r.uncertainty.speed_mean)),
        ),
        ("<V> std (m/s)", Box::new(|r| pme(&r.uncertainty.speed_std))),
        ("<F> trend (1/s)", Box::new(|r| trend_cell(&r.force_trend))),
        (
            "<V> trend (m/s^2)",
            Box::new(|r| trend_cell(&r.speed_trend)),
        ),
        (
            "rho(dF/dt, V)",
            Box::new(|r| pm(&r.uncertainty.rho_df_v, 3)),
        ),
        (
            "rho(dF/dt, dV/dt)",
            Box::new(|r| pm(&r.uncertainty.rho_df_dv, 3)),
        ),
        (
            "ccf F,V lowest (lag s)",
            Box::new(|r| ccf_cell(&r.force_speed_ccf.lowest)),
        ),
        (
            "ccf F,V highest (lag s)",
            Box::new(|r| ccf_cell(&r.force_speed_ccf.highest)),
        ),
        ("f* <F> (Hz)", Box::new(move |r| fund(&r.force_fundamental))),
        (
            "prominence <F>",
            Box::new(move |r| prom(&r.force_fundamental)),
        ),
        (
            "smoothed f* <F> (Hz)",
            Box::new(move |r| det(r, &r.force_detection)),
        ),
        ("f* <V> (Hz)", Box::new(move |r| fund(&r.speed_fundamental))),
        (
            "prominence <V>",
            Box::new(move |r| prom(&r.speed_fundamental)),
        ),
        (
            "smoothed f* <V> (Hz)",
            Box::new(move |r| det(r, &r.speed_detection)),
        ),
        (
            "regime",
            Box::new(|r| format!("{:?}", r.regime.regime).to_lowercase()),
        ),
    ];
    let cells: Vec<Vec<String>> = rows
        .iter()
        .map(|(_, f)| reports.iter().map(f).collect())
        .collect();
    let width = cells
        .iter()
        .flatten()
        .map(String::len)
        .max()
        .unwrap_or(8)
        .max(10);
    let name_width = rows.iter().map(|(n, _)| n.len()).max().unwrap_or(20);
    let mut s = String::new();
    for ((name, _), row) in rows.iter().zip(&cells) {
        s.push_str(&format!("{name:<name_width$}"));
        for c in row {
            s.push_str(&format!(" {c:>width$}"));
        }
        s.push('\n');
    }
    for r in reports {
        s.push_str(&format!("{}: {}\n", r.label, r.regime.reason));
    }
    s
}
