//! The `spectra` analysis of one log: every number the command prints, in one
//! serialisable struct, plus the curves the plots need.

use super::error::{AnalysisError, Result};
use super::regime::{classify, Classification};
use super::series::{central_derivative, window, Log, Series, WindowSpec};
use super::spectrum::{acf, fundamental, periodogram, Fundamental, PeakSpec, Spectrum};
use super::stats::{mean, pearson, std_dev};
use serde::Serialize;

/// Options of the `spectra` analysis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpectraSpec {
    /// Window and time grid.
    pub window: WindowSpec,
    /// Fundamental search band and prominence threshold.
    pub peak: PeakSpec,
    /// |rho(dF/dt, V)| above which the correlation is significant (paper: 0.5).
    pub rho_significant: f64,
}

impl Default for SpectraSpec {
    fn default() -> Self {
        Self {
            window: WindowSpec::default(),
            peak: PeakSpec::default(),
            rho_significant: super::regime::RHO_SIGNIFICANT,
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
    /// Interval spanned by one central difference, 2 dt, s.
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
    /// Discharge frequency f_d = R_d / 60, Hz, when the log states the rate.
    /// Periodic removal puts lines at f_d and its harmonics; a fundamental
    /// there is the schedule, not the flow (the paper's T_d = 0.1 s at 600/min).
    pub discharge_frequency: Option<f64>,
    /// Fundamental of `<F>`.
    pub force_fundamental: Option<Fundamental>,
    /// Fundamental of `<V>`.
    pub speed_fundamental: Option<Fundamental>,
    /// Flow regime and the reason.
    pub regime: Classification,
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
}

/// Runs the full `spectra` analysis on one log.
pub fn analyse(log: &Log, spec: &SpectraSpec) -> Result<SpectraAnalysis> {
    let series = window(log, &spec.window)?;
    let dt = series.dt;
    let dforce = central_derivative(&series.force, dt);
    let dspeed = central_derivative(&series.speed, dt);
    // The derivatives live at the interior samples 1 .. n-2: correlate with V there.
    let v_inner = &series.speed[1..series.len() - 1];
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
    let regime = classify(rho_df_v, ff.as_ref(), vf.as_ref(), spec.rho_significant);
    let report = SpectraReport {
        source: log.source.clone(),
        label: log.label.clone(),
        t_from: series.t0,
        t_to: series.time(series.len() - 1),
        samples: series.len(),
        dt,
        resampled: series.resampled,
        derivative_interval: 2.0 * dt,
        force: Moments::of(&series.force),
        speed: Moments::of(&series.speed),
        dforce_dt: Moments::of(&dforce),
        dspeed_dt: Moments::of(&dspeed),
        rho_df_v,
        rho_df_dv,
        df: psd_force.df,
        discharge_frequency: log.rate_per_min.map(|r| r / 60.0),
        force_fundamental: ff,
        speed_fundamental: vf,
        regime,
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
    })
}

/// Which harmonic n of the discharge frequency f* sits on (within one bin), if any.
pub fn discharge_harmonic(f: &Fundamental, f_d: Option<f64>, df: f64) -> Option<u32> {
    let f_d = f_d?;
    let n = (f.freq / f_d).round();
    (n >= 1.0 && (f.freq - n * f_d).abs() <= df).then_some(n as u32)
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

impl SpectraReport {
    /// The terminal table.
    pub fn to_table(&self) -> String {
        let mut s = String::new();
        let mut line = |k: &str, v: String| s.push_str(&format!("{k:<26} {v}\n"));
        line("log", format!("{} ({})", self.source, self.label));
        line(
            "window",
            format!(
                "t = {:.4} .. {:.4} s, {} samples, dt = {:.4e} s{}",
                self.t_from,
                self.t_to,
                self.samples,
                self.dt,
                if self.resampled { " (resampled)" } else { "" }
            ),
        );
        line(
            "derivative",
            format!(
                "central difference over 2 dt = {:.4e} s",
                self.derivative_interval
            ),
        );
        let m = |x: &Moments| format!("mean {:>12.5e}   std {:>12.5e}", x.mean, x.std);
        line("<F>", m(&self.force));
        line("<V> (m/s)", m(&self.speed));
        line("d<F>/dt (1/s)", m(&self.dforce_dt));
        line("d<V>/dt (m/s^2)", m(&self.dspeed_dt));
        line("rho(dF/dt, V)", format!("{:+.3}", self.rho_df_v));
        line("rho(dF/dt, dV/dt)", format!("{:+.3}", self.rho_df_dv));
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
        line(
            "regime",
            format!("{}: {}", self.regime.regime.describe(), self.regime.reason),
        );
        s
    }
}
