//! `silo-tools`: the analysis front end. Parses arguments, calls
//! `silo::analysis`, prints a table (or JSON) and writes plots; any bad input
//! ends with a one-line reason and a non-zero exit code.

use clap::{Args, Parser, Subcommand};
use silo::analysis::events::{find_events, EventSpec};
use silo::analysis::field::{self, coarse_grain, difference, median_spacing, Grid};
use silo::analysis::multitaper::Detection;
use silo::analysis::plot;
use silo::analysis::report::{
    analyse, detection_harmonic, SpectraAnalysis, SpectraReport, SpectraSpec,
};
use silo::analysis::series::{read_log, window, WindowSpec};
use silo::analysis::spectrum::PeakSpec;
use silo::analysis::uncertainty::{Estimate, UncertaintySpec};
use silo::analysis::{AnalysisError, Result};
use silo::io::frames::open_frames;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "silo-tools",
    version,
    about = "Flow-regime analysis of silo runs (mean force and velocity, spectra, events, velocity fields)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Table 2 correlations, ACF and spectra of `<F>` and `<V>`, fundamentals and flow regime of one log.
    Spectra(SpectraArgs),
    /// One table with a column per run (Table 2 plus fundamentals and regime).
    Compare(CompareArgs),
    /// Impulse events: sudden rises of `<F>`, their size and the lag to the nearest `<V>` peak.
    Events(EventsArgs),
    /// Particle velocity vectors and coarse-grained y-z velocity fields from a frames file.
    Field(FieldArgs),
}

#[derive(Args, Clone)]
struct WindowArgs {
    /// Start of the stationary window, s (the paper uses t > 100 s).
    #[arg(long, default_value_t = 100.0)]
    from: f64,
    /// End of the window, s [default: end of the log].
    #[arg(long)]
    to: Option<f64>,
    /// Resample onto a uniform grid of this spacing, s (linear interpolation);
    /// needed for a non-uniform log, and sets the derivative interval (2 DT).
    #[arg(long, value_name = "DT")]
    resample: Option<f64>,
}

impl WindowArgs {
    fn spec(&self) -> WindowSpec {
        WindowSpec {
            from: self.from,
            to: self.to,
            resample: self.resample,
        }
    }
}

#[derive(Args, Clone)]
struct PeakArgs {
    /// Lowest frequency searched for a fundamental, Hz [default: 6 bins, i.e. 6 / window length].
    #[arg(long)]
    fmin: Option<f64>,
    /// Highest frequency searched, Hz [default: Nyquist].
    #[arg(long)]
    fmax: Option<f64>,
    /// Prominence (peak over background median) above which a fundamental is
    /// evident [default: 1 % false-alarm level of white noise over the band].
    #[arg(long)]
    min_prominence: Option<f64>,
    /// |rho(dF/dt, V)| above which the correlation is significant (paper: 0.5).
    #[arg(long, default_value_t = 0.5)]
    rho_significant: f64,
    /// Tapers of the smoothed (sine-multitaper) spectrum whose test decides
    /// whether a fundamental is evident: 2 x TAPERS degrees of freedom a bin.
    #[arg(long, default_value_t = silo::analysis::multitaper::DEFAULT_TAPERS)]
    tapers: usize,
    /// Global false-alarm probability of that test over the band.
    #[arg(long, default_value_t = silo::analysis::multitaper::DEFAULT_FALSE_ALARM)]
    false_alarm: f64,
    /// Sub-windows for the error bars (their spread).
    #[arg(long, default_value_t = 4)]
    subwindows: usize,
    /// Block length of the moving-block bootstrap, s [default: window / 20].
    #[arg(long)]
    block: Option<f64>,
    /// Bootstrap replicates.
    #[arg(long, default_value_t = 400)]
    replicates: usize,
}

impl PeakArgs {
    fn spec(&self, window: WindowSpec) -> Result<SpectraSpec> {
        let bad = |m: String| Err(AnalysisError::new(m));
        if let (Some(lo), Some(hi)) = (self.fmin, self.fmax) {
            if lo >= hi || lo.is_nan() || hi.is_nan() {
                return bad(format!("--fmin {lo} must be below --fmax {hi}"));
            }
        }
        for (name, v) in [("--fmin", self.fmin), ("--fmax", self.fmax)] {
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
        if self.subwindows == 1 || self.subwindows > 1000 {
            return bad(format!(
                "--subwindows must be 0 (none) or 2 to 1000, got {}",
                self.subwindows
            ));
        }
        if let Some(b) = self.block {
            if !(b.is_finite() && b > 0.0) {
                return bad(format!("--block must be a positive time in s, got {b}"));
            }
        }
        if !(1..=100_000).contains(&self.replicates) {
            return bad(format!(
                "--replicates must be 1 to 100000, got {}",
                self.replicates
            ));
        }
        Ok(SpectraSpec {
            window,
            peak: PeakSpec {
                f_min: self.fmin,
                f_max: self.fmax,
                min_prominence: self.min_prominence,
            },
            rho_significant: self.rho_significant,
            tapers: self.tapers,
            false_alarm: self.false_alarm,
            uncertainty: UncertaintySpec {
                subwindows: self.subwindows,
                block: self.block,
                replicates: self.replicates,
                seed: 1,
            },
        })
    }
}

#[derive(Args)]
struct SpectraArgs {
    /// Scalar log CSV written by `silo run`.
    log: PathBuf,
    #[command(flatten)]
    window: WindowArgs,
    #[command(flatten)]
    peak: PeakArgs,
    /// Print JSON instead of the table.
    #[arg(long)]
    json: bool,
    /// Write fig2/4/5/6.png and acf/psd CSV files into this folder.
    #[arg(long, value_name = "DIR")]
    plots: Option<PathBuf>,
}

#[derive(Args)]
struct CompareArgs {
    /// Scalar logs, one per run (labelled by a `# rate=...` comment or the path).
    #[arg(required = true)]
    logs: Vec<PathBuf>,
    #[command(flatten)]
    window: WindowArgs,
    #[command(flatten)]
    peak: PeakArgs,
    /// Print JSON instead of the table.
    #[arg(long)]
    json: bool,
    /// Write fig2.png (every run's <F> and <V> against t, as the paper's
    /// Fig. 2 overlays its rates) into this folder.
    #[arg(long, value_name = "DIR")]
    plots: Option<PathBuf>,
}

#[derive(Args)]
struct EventsArgs {
    /// Scalar log CSV.
    log: PathBuf,
    /// Start of the searched window, s (default: the whole log; the paper's
    /// events at 72.4 and 82.6 s lie before the stationary part).
    #[arg(long, default_value_t = f64::NEG_INFINITY, hide_default_value = true)]
    from: f64,
    /// End of the window, s [default: end of the log].
    #[arg(long)]
    to: Option<f64>,
    /// Resample onto a uniform grid of this spacing, s.
    #[arg(long, value_name = "DT")]
    resample: Option<f64>,
    /// Threshold on `d<F>/dt`, in standard deviations above its mean.
    #[arg(long, default_value_t = 5.0)]
    threshold: f64,
    /// Exceedances closer than this, s, are merged into one event.
    #[arg(long, default_value_t = 0.5)]
    dead_time: f64,
    /// Print JSON instead of the table.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct FieldArgs {
    /// Frames HDF5 file written by `silo run`.
    frames: PathBuf,
    /// Time, s; the nearest frame is used. Repeat for several times; the
    /// differences of consecutive times are written too.
    #[arg(long = "time", value_name = "T", required = true)]
    times: Vec<f64>,
    /// Gaussian kernel width, m (cut off at 3 widths).
    #[arg(long, default_value_t = field::DEFAULT_WIDTH)]
    width: f64,
    /// Grid cell size, m [default: the kernel width].
    #[arg(long)]
    cell: Option<f64>,
    /// Percentile of the speed that draws an arrow two kernel widths long;
    /// arrows over three times that speed are clipped and drawn red. Lower it
    /// to see the slow bulk motion under a fast top layer.
    #[arg(long, default_value_t = 99.0)]
    arrow_percentile: f64,
    /// Output folder for CSV and PNG files.
    #[arg(short = 'o', long = "out", value_name = "OUTDIR")]
    out: PathBuf,
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        // --help and --version print and exit 0; usage errors become one line.
        Err(e)
            if !e.use_stderr()
                || e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand =>
        {
            e.exit()
        }
        Err(e) => {
            let text = e.to_string();
            // The reason is clap's first paragraph (it may list several
            // missing arguments on following lines); the usage block is left out.
            let para = text.split("\n\n").next().unwrap_or("bad arguments");
            let joined = para.split_whitespace().collect::<Vec<_>>().join(" ");
            let reason = joined.trim_start_matches("error: ");
            eprintln!("silo-tools: {reason} (see silo-tools --help)");
            return ExitCode::from(2);
        }
    };
    let r = match cli.command {
        Command::Spectra(a) => spectra(a),
        Command::Compare(a) => compare(a),
        Command::Events(a) => events(a),
        Command::Field(a) => field_cmd(a),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("silo-tools: {e}");
            ExitCode::FAILURE
        }
    }
}

/// A finite, strictly positive number (false for NaN).
fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

/// One row of the `compare` table: its name and how to get a run's cell.
type Row<'a> = (&'static str, Box<dyn Fn(&SpectraReport) -> String + 'a>);

fn json<T: serde::Serialize>(v: &T) -> Result<()> {
    let s = serde_json::to_string_pretty(v)
        .map_err(|e| AnalysisError::new(format!("cannot encode JSON: {e}")))?;
    println!("{s}");
    Ok(())
}

fn spectra(a: SpectraArgs) -> Result<()> {
    let log = read_log(&a.log)?;
    let an = analyse(&log, &a.peak.spec(a.window.spec())?)?;
    if a.json {
        json(&an.report)?;
    } else {
        print!("{}", an.report.to_table());
    }
    if let Some(dir) = &a.plots {
        plot::spectra_plots(&an, &log, dir)?;
        write_curves(&an, dir)?;
        eprintln!("plots and curves written to {}", dir.display());
    }
    Ok(())
}

fn write_curves(an: &SpectraAnalysis, dir: &Path) -> Result<()> {
    let open = |name: &str| {
        let p = dir.join(name);
        std::fs::File::create(&p)
            .map(std::io::BufWriter::new)
            .map_err(|e| AnalysisError::new(format!("{}: cannot create: {e}", p.display())))
            .map(|w| (w, p))
    };
    let err = |p: &Path, e: std::io::Error| {
        AnalysisError::new(format!("{}: cannot write: {e}", p.display()))
    };
    let (mut w, p) = open("acf.csv")?;
    writeln!(w, "lag,rho_force,rho_speed").map_err(|e| err(&p, e))?;
    for k in 0..an.acf_force.len() {
        writeln!(
            w,
            "{:e},{:e},{:e}",
            k as f64 * an.series.dt,
            an.acf_force[k],
            an.acf_speed[k]
        )
        .map_err(|e| err(&p, e))?;
    }
    w.flush().map_err(|e| err(&p, e))?;
    let (mut w, p) = open("psd.csv")?;
    writeln!(w, "f,psd_force,psd_speed").map_err(|e| err(&p, e))?;
    for k in 0..an.psd_force.power.len() {
        writeln!(
            w,
            "{:e},{:e},{:e}",
            an.psd_force.freq(k),
            an.psd_force.power[k],
            an.psd_speed.power[k]
        )
        .map_err(|e| err(&p, e))?;
    }
    w.flush().map_err(|e| err(&p, e))
}

fn compare(a: CompareArgs) -> Result<()> {
    let spec = a.peak.spec(a.window.spec())?;
    let mut reports = Vec::new();
    let mut logs = Vec::new();
    for path in &a.logs {
        let log = read_log(path)?;
        reports.push(analyse(&log, &spec)?.report);
        logs.push(log);
    }
    if let Some(dir) = &a.plots {
        std::fs::create_dir_all(dir)
            .map_err(|e| AnalysisError::new(format!("{}: cannot create: {e}", dir.display())))?;
        plot::fig2_overlay(&logs, &dir.join("fig2.png"))?;
        eprintln!("fig2.png written to {}", dir.display());
    }
    if a.json {
        return json(&reports);
    }
    let fund = |f: &Option<silo::analysis::spectrum::Fundamental>| match f {
        Some(f) => format!("{:.4}{}", f.freq, if f.evident { "" } else { " (weak)" }),
        None => "-".to_string(),
    };
    let prom = |f: &Option<silo::analysis::spectrum::Fundamental>| {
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
        (
            "rho(dF/dt, V)",
            Box::new(|r| pm(&r.uncertainty.rho_df_v, 3)),
        ),
        (
            "rho(dF/dt, dV/dt)",
            Box::new(|r| pm(&r.uncertainty.rho_df_dv, 3)),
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
    for ((name, _), row) in rows.iter().zip(&cells) {
        print!("{name:<name_width$}");
        for c in row {
            print!(" {c:>width$}");
        }
        println!();
    }
    for r in &reports {
        println!("{}: {}", r.label, r.regime.reason);
    }
    Ok(())
}

fn events(a: EventsArgs) -> Result<()> {
    if !(positive(a.threshold) && a.dead_time.is_finite() && a.dead_time >= 0.0) {
        return Err(AnalysisError::new(
            "--threshold must be > 0 and --dead-time >= 0",
        ));
    }
    let log = read_log(&a.log)?;
    let s = window(
        &log,
        &WindowSpec {
            from: a.from,
            to: a.to,
            resample: a.resample,
        },
    )?;
    let found = find_events(
        &s,
        &EventSpec {
            threshold: a.threshold,
            dead_time: a.dead_time,
        },
    );
    if a.json {
        return json(&found.events);
    }
    println!(
        "{}: t = {:.4} .. {:.4} s, dt = {:.3e} s{}, derivative over 2 dt = {:.3e} s",
        log.source,
        s.t0,
        s.time(s.len() - 1),
        s.dt,
        if s.resampled { " (resampled)" } else { "" },
        found.derivative_interval
    );
    println!(
        "d<F>/dt mean {:.4e} std {:.4e} 1/s; threshold {} std = {:.4e} 1/s; dead time {} s: {} events",
        found.rate_mean,
        found.rate_std,
        a.threshold,
        found.rate_threshold,
        a.dead_time,
        found.events.len()
    );
    println!(
        "{:>12} {:>12} {:>8} {:>12} {:>22} {:>14}",
        "t (s)", "dF/dt (1/s)", "z", "size dF", "rise (s)", "V-peak lag (s)"
    );
    for e in &found.events {
        println!(
            "{:>12.4} {:>12.4e} {:>8.2} {:>12.4e} {:>10.4}..{:<11.4} {:>14}",
            e.time,
            e.peak_rate,
            e.z,
            e.size,
            e.rise_from,
            e.rise_to,
            e.v_peak_lag.map_or("-".to_string(), |l| format!("{l:+.4}"))
        );
    }
    Ok(())
}

fn field_cmd(a: FieldArgs) -> Result<()> {
    if !(a.arrow_percentile > 0.0 && a.arrow_percentile <= 100.0) {
        return Err(AnalysisError::new(format!(
            "--arrow-percentile must lie in (0, 100], got {}",
            a.arrow_percentile
        )));
    }
    if !positive(a.width) {
        return Err(AnalysisError::new(format!(
            "--width must be > 0 m, got {}",
            a.width
        )));
    }
    let cell = a.cell.unwrap_or(a.width);
    if !positive(cell) {
        return Err(AnalysisError::new(format!(
            "--cell must be > 0 m, got {cell}"
        )));
    }
    let ff = open_frames(&a.frames)?;
    let mut frames = Vec::new();
    for &t in &a.times {
        let info = ff.nearest(t)?.clone();
        // Say how far off the frame is when that exceeds the frame spacing:
        // a time outside the run silently mapped to its last frame would mislead.
        let spacing = median_spacing(&ff.frames).unwrap_or(f64::INFINITY);
        let off = info.time - t;
        let note = if off.abs() > spacing {
            format!(", {off:+.4} s from the requested time: outside the frames' range?")
        } else {
            String::new()
        };
        println!(
            "time {t} s -> {} (t = {} s, step {}{note})",
            info.name, info.time, info.step
        );
        frames.push(ff.read(&info)?);
    }
    std::fs::create_dir_all(&a.out)
        .map_err(|e| AnalysisError::new(format!("{}: cannot create: {e}", a.out.display())))?;
    let grid = Grid::covering(&frames, cell);
    let bounds = (
        grid.y0,
        grid.y0 + grid.ny as f64 * cell,
        grid.z0,
        grid.z0 + grid.nz as f64 * cell,
    );
    let mut fields = Vec::new();
    for f in &frames {
        let n = &f.info.name;
        let cf = coarse_grain(f, &grid, a.width);
        let comment = format!(
            "{n} t={} width={} cell={cell} depth-averaged over {} m",
            f.info.time, a.width, ff.depth
        );
        field::write_particles_csv(f, &a.out.join(format!("particles_{n}.csv")))?;
        field::write_field_csv(&cf, &comment, &a.out.join(format!("field_{n}.csv")))?;
        plot::quiver_plot(
            f,
            bounds,
            2.0 * a.width,
            a.arrow_percentile,
            &a.out.join(format!("quiver_{n}.png")),
        )?;
        plot::speed_map(
            &cf,
            &format!("{n} t = {:.4} s coarse speed", f.info.time),
            &a.out.join(format!("speed_{n}.png")),
        )?;
        fields.push(cf);
    }
    let mut diffs = Vec::new();
    for k in 1..frames.len() {
        let (n0, n1) = (&frames[k - 1].info.name, &frames[k].info.name);
        let d = difference(&fields[k - 1], &fields[k]);
        let comment = format!(
            "{n1} minus {n0}: t = {} - {} s",
            frames[k].info.time,
            frames[k - 1].info.time
        );
        field::write_field_csv(&d, &comment, &a.out.join(format!("diff_{n0}_{n1}.csv")))?;
        plot::speed_map(
            &d,
            &format!("|v({n1}) - v({n0})|"),
            &a.out.join(format!("diff_{n0}_{n1}.png")),
        )?;
        diffs.push(d);
    }
    let mut named: Vec<(String, String, &field::CoarseField)> = frames
        .iter()
        .zip(&fields)
        .map(|(f, cf)| {
            let d = format!("{} t={} s step={}", f.info.name, f.info.time, f.info.step);
            (f.info.name.clone(), d, cf)
        })
        .collect();
    for (k, d) in diffs.iter().enumerate() {
        let (a0, a1) = (&frames[k].info, &frames[k + 1].info);
        named.push((
            format!("diff_{}_{}", a0.name, a1.name),
            format!(
                "v({}) - v({}), t = {} - {} s",
                a1.name, a0.name, a1.time, a0.time
            ),
            d,
        ));
    }
    let refs: Vec<(&str, &str, &field::CoarseField)> = named
        .iter()
        .map(|(n, d, f)| (n.as_str(), d.as_str(), *f))
        .collect();
    field::write_fields_h5(&a.out.join("fields.h5"), a.width, &refs)?;
    println!(
        "grid {} x {} cells of {cell} m, kernel width {} m; written to {}",
        grid.ny,
        grid.nz,
        a.width,
        a.out.display()
    );
    Ok(())
}
