//! PNG figures in the layout of the paper: Fig. 2 (`<F>` and `<V>` against t),
//! Fig. 4 (`d<F>/dt` and `<V>` against t), Figs. 5 and 6 (ACF and spectrum of `<F>`
//! and of `<V>`), and for the velocity fields Fig. 3 (particle vectors) plus a
//! speed map of the coarse field.
//!
//! plotters is built without system fonts; DejaVu Sans is embedded from
//! `assets/` and registered once as "sans-serif".

use super::error::{AnalysisError, Result};
use super::field::{CoarseField, Frame};
use super::multitaper::Detection;
use super::report::SpectraAnalysis;
use super::series::Log;
use super::spectrum::{Fundamental, Spectrum};
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::Once;

type DynResult = std::result::Result<(), Box<dyn std::error::Error>>;

type YzChart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// A chart of the bed's y-z plane with its axes drawn, shared by the
/// particle-vector and the coarse-field plots.
fn yz_chart<'a, 'b>(
    area: &'a DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>,
    title: &str,
    title_size: u32,
    (y, z): (std::ops::Range<f64>, std::ops::Range<f64>),
) -> std::result::Result<YzChart<'a, 'b>, Box<dyn std::error::Error>> {
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, title_size))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(y, z)?;
    chart
        .configure_mesh()
        .x_desc("y (m)")
        .y_desc("z (m)")
        .light_line_style(TRANSPARENT)
        .label_style((FONT, 12))
        .draw()?;
    Ok(chart)
}

/// A linear chart with its caption and labelled axes drawn, shared by the
/// time-series panels.
fn linear_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    (x, y): (std::ops::Range<f64>, std::ops::Range<f64>),
    (xdesc, ydesc): (&str, &str),
) -> std::result::Result<
    ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    Box<dyn std::error::Error>,
>
where
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 20))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .x_desc(xdesc)
        .y_desc(ydesc)
        .label_style((FONT, 14))
        .draw()?;
    Ok(chart)
}

/// The series labels of a chart, upper right.
fn legend<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> DynResult
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

const FONT: &str = "sans-serif";
static FONT_INIT: Once = Once::new();

fn ensure_font() {
    FONT_INIT.call_once(|| {
        // The bytes are a fixed, valid TTF compiled in: failure would be a build defect.
        let _ = plotters::style::register_font(
            FONT,
            FontStyle::Normal,
            include_bytes!("../../assets/DejaVuSans.ttf"),
        );
    });
}

fn wrap(path: &Path, r: DynResult) -> Result<()> {
    r.map_err(|e| AnalysisError::new(format!("{}: cannot draw plot: {e}", path.display())))
}

/// Keeps the minimum and maximum of each of `buckets` consecutive runs, so a
/// 10^5-point series draws as fast as 10^3 points and looks the same.
fn decimate(t: impl Fn(usize) -> f64, y: &[f64], buckets: usize) -> Vec<(f64, f64)> {
    let n = y.len();
    if n <= 2 * buckets {
        return (0..n).map(|k| (t(k), y[k])).collect();
    }
    let mut out = Vec::with_capacity(2 * buckets);
    for b in 0..buckets {
        let (a, e) = (
            b * n / buckets,
            ((b + 1) * n / buckets).max(b * n / buckets + 1),
        );
        let (mut kmin, mut kmax) = (a, a);
        for k in a..e {
            if y[k] < y[kmin] {
                kmin = k;
            }
            if y[k] > y[kmax] {
                kmax = k;
            }
        }
        let (k1, k2) = if kmin < kmax {
            (kmin, kmax)
        } else {
            (kmax, kmin)
        };
        out.push((t(k1), y[k1]));
        out.push((t(k2), y[k2]));
    }
    out
}

fn range(pts: &[(f64, f64)]) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for &(_, y) in pts {
        if y.is_finite() {
            lo = lo.min(y);
            hi = hi.max(y);
        }
    }
    if lo > hi {
        return (0.0, 1.0);
    }
    let pad = 0.05 * (hi - lo).max(1e-12 * hi.abs().max(1.0));
    (lo - pad, hi + pad)
}

fn line_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    xdesc: &str,
    ydesc: &str,
    pts: &[(f64, f64)],
    color: RGBColor,
    shade: Option<(f64, f64)>,
) -> DynResult
where
    DB::ErrorType: 'static,
{
    let x0 = pts.first().map_or(0.0, |p| p.0);
    let x1 = pts.last().map_or(1.0, |p| p.0).max(x0 + 1e-12);
    let (y0, y1) = range(pts);
    let mut chart = linear_chart(area, title, (x0..x1, y0..y1), (xdesc, ydesc))?;
    if let Some((a, b)) = shade {
        chart.draw_series(std::iter::once(Rectangle::new(
            [(a.max(x0), y0), (b.min(x1), y1)],
            RGBColor(255, 235, 200).filled(),
        )))?;
    }
    chart.draw_series(LineSeries::new(pts.iter().copied(), color))?;
    Ok(())
}

/// A spectrum's points to draw on a log frequency axis: bucketing by bin
/// index is too coarse at high f, so every bin below 2000 is kept and
/// min/max pairs above.
fn log_axis_points(pts: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let head = pts.len().min(2000);
    let mut draw: Vec<(f64, f64)> = pts[..head].to_vec();
    if pts.len() > head {
        let tail = &pts[head..];
        let ys: Vec<f64> = tail.iter().map(|p| p.1).collect();
        draw.extend(decimate(|k| tail[k].0, &ys, 1000));
    }
    draw
}

fn spectrum_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    s: &Spectrum,
    fund: Option<&Fundamental>,
    smooth: &Spectrum,
    det: Option<&Detection>,
) -> DynResult
where
    DB::ErrorType: 'static,
{
    let var = if s.variance > 0.0 { s.variance } else { 1.0 };
    let raw: Vec<(f64, f64)> = (1..s.power.len())
        .map(|k| (s.freq(k), s.power[k] / var))
        .collect();
    let pmax = raw.iter().map(|p| p.1).fold(0.0, f64::max).max(1e-300);
    let floor = pmax * 1e-10;
    let pts: Vec<(f64, f64)> = raw.into_iter().map(|(f, p)| (f, p.max(floor))).collect();
    let f0 = s.df;
    let f1 = s.freq(s.power.len().max(2) - 1).max(2.0 * f0);
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 20))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d((f0..f1).log_scale(), (floor..pmax * 2.0).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("f (Hz)")
        .y_desc("S / variance (1/Hz)")
        .x_label_formatter(&|v| format!("{v:.3}"))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style((FONT, 14))
        .draw()?;
    chart
        .draw_series(LineSeries::new(log_axis_points(&pts), BLUE.mix(0.6)))?
        .label("periodogram")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
    // The smoothed estimate, its test's candidate and the level it had to
    // pass (background x threshold, over the peak's resolution).
    let smooth_pts: Vec<(f64, f64)> = (1..smooth.power.len())
        .map(|k| (smooth.freq(k), (smooth.power[k] / var).max(floor)))
        .collect();
    chart
        .draw_series(LineSeries::new(
            log_axis_points(&smooth_pts),
            BLACK.stroke_width(2),
        ))?
        .label("sine multitaper")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    if let Some(d) = det {
        let color = if d.evident {
            RED
        } else {
            RGBColor(150, 150, 150)
        };
        let level = (d.background * d.threshold / var).max(floor);
        let (a, b) = (
            (d.freq - 4.0 * d.resolution).max(f0),
            d.freq + 4.0 * d.resolution,
        );
        chart.draw_series(LineSeries::new(
            vec![(a, level), (b, level)],
            color.stroke_width(2),
        ))?;
        chart
            .draw_series(std::iter::once(TriangleMarker::new(
                (d.freq, (smooth.power[d.bin] / var).max(floor)),
                7,
                color.filled(),
            )))?
            .label(format!(
                "smoothed f* = {:.4} +- {:.4} Hz, ratio {:.1} {} {:.1} (p = {:.1e})",
                d.freq,
                d.resolution,
                d.ratio,
                if d.evident { ">" } else { "<=" },
                d.threshold,
                d.p_value
            ))
            .legend(move |(x, y)| TriangleMarker::new((x, y), 7, color.filled()));
    }
    if let Some(f) = fund {
        let color = if f.evident {
            RED
        } else {
            RGBColor(150, 150, 150)
        };
        let y = s.power[f.bin] / var;
        chart
            .draw_series(std::iter::once(Circle::new(
                (f.freq, y.max(floor)),
                5,
                color.filled(),
            )))?
            .label(format!(
                "f* = {:.4} Hz (T* = {:.3} s), prominence {:.1}{}",
                f.freq,
                f.period,
                f.prominence,
                if f.evident { "" } else { " (not evident)" }
            ))
            .legend(move |(x, y)| Circle::new((x, y), 5, color.filled()));
    }
    legend(&mut chart)
}

/// Pixel width budget of a time-series panel (min/max pairs per pixel).
const BUCKETS: usize = 1500;

/// Colours of the runs of an overlay, in order.
const RUN_COLORS: [RGBColor; 6] = [
    RGBColor(30, 80, 200),
    RGBColor(0, 150, 70),
    RGBColor(210, 40, 40),
    RGBColor(130, 60, 170),
    RGBColor(230, 140, 0),
    RGBColor(60, 60, 60),
];

/// One panel with a line per run, labelled, against `xdesc`.
fn overlay_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    (xdesc, ydesc): (&str, &str),
    runs: &[(String, Vec<(f64, f64)>)],
) -> DynResult
where
    DB::ErrorType: 'static,
{
    let all: Vec<(f64, f64)> = runs.iter().flat_map(|r| r.1.iter().copied()).collect();
    let x0 = all.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
    let x1 = all.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
    let (x0, x1) = if x0 < x1 { (x0, x1) } else { (0.0, 1.0) };
    let (y0, y1) = range(&all);
    let mut chart = linear_chart(area, title, (x0..x1, y0..y1), (xdesc, ydesc))?;
    for (k, (label, pts)) in runs.iter().enumerate() {
        let c = RUN_COLORS[k % RUN_COLORS.len()];
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), c))?
            .label(label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(3)));
    }
    legend(&mut chart)
}

/// The paper's Fig. 2 for several runs: <F> (A) and <V> (B) against t over
/// each whole log, one line per run, into `path`.
pub fn fig2_overlay(logs: &[Log], path: &Path) -> Result<()> {
    let runs: Vec<(&Log, Vec<f64>)> = logs.iter().map(|l| (l, l.t.clone())).collect();
    overlay_figure(&runs, f64::INFINITY, ("", "t (s)"), path)
}

/// Fig. 2 against the spheres discharged instead of t (counted as
/// [`super::levels`] counts them), up to `upto` spheres: rates side by side
/// at equal renewal of the bed.
pub fn fig2_discharged(logs: &[Log], upto: f64, path: &Path) -> Result<()> {
    let mut runs = Vec::new();
    for l in logs {
        runs.push((l, super::levels::discharged_rows(l)?));
    }
    overlay_figure(
        &runs,
        upto,
        (" against the spheres discharged", "spheres discharged"),
        path,
    )
}

/// <F> and <V> of each `(log, x of each row)` against x (nondecreasing),
/// to `upto`.
fn overlay_figure(
    runs: &[(&Log, Vec<f64>)],
    upto: f64,
    (title, xdesc): (&str, &str),
    path: &Path,
) -> Result<()> {
    ensure_font();
    let series = |pick: fn(&Log) -> &Vec<f64>| -> Vec<(String, Vec<(f64, f64)>)> {
        runs.iter()
            .map(|(l, x)| {
                let n = x.partition_point(|&x| x <= upto);
                (l.label.clone(), decimate(|k| x[k], &pick(l)[..n], BUCKETS))
            })
            .collect()
    };
    wrap(path, {
        crate::io::out_path::check_output(path).map_err(AnalysisError::new)?;
        let root = BitMapBackend::new(path, (1200, 900)).into_drawing_area();
        (|| -> DynResult {
            root.fill(&WHITE)?;
            let (up, down) = root.split_vertically(450);
            overlay_panel(
                &up,
                &format!("Fig. 2A  mean contact force{title}"),
                (xdesc, "<F> (m g)"),
                &series(|l| &l.force),
            )?;
            overlay_panel(
                &down,
                &format!("Fig. 2B  mean velocity{title}"),
                (xdesc, "<V> (m/s)"),
                &series(|l| &l.speed),
            )?;
            root.present()?;
            Ok(())
        })()
    })
}

/// Writes fig2.png, fig4.png, fig5.png and fig6.png into `dir`. Fig. 2 shows
/// the whole log (as the paper's Fig. 2 shows the transient and the impulses
/// before t = 100 s) with the analysis window shaded; the others the window.
pub fn spectra_plots(a: &SpectraAnalysis, log: &Log, dir: &Path) -> Result<()> {
    ensure_font();
    std::fs::create_dir_all(dir)
        .map_err(|e| AnalysisError::new(format!("{}: cannot create: {e}", dir.display())))?;
    let s = &a.series;
    let label = &a.report.label;
    let t = |k: usize| s.time(k);
    let ti = |k: usize| s.time(k + 1);
    let tl = |k: usize| log.t[k];
    let window = Some((a.report.t_from, a.report.t_to));

    let p = dir.join("fig2.png");
    wrap(&p, {
        crate::io::out_path::check_output(&p).map_err(AnalysisError::new)?;
        let root = BitMapBackend::new(&p, (1200, 900)).into_drawing_area();
        (|| -> DynResult {
            root.fill(&WHITE)?;
            let (up, down) = root.split_vertically(450);
            line_panel(
                &up,
                &format!("Fig. 2A  mean force, {label} (shaded: analysis window)"),
                "t (s)",
                "<F> (m g)",
                &decimate(tl, &log.force, BUCKETS),
                BLUE,
                window,
            )?;
            line_panel(
                &down,
                &format!("Fig. 2B  mean velocity, {label}"),
                "t (s)",
                "<V> (m/s)",
                &decimate(tl, &log.speed, BUCKETS),
                RED,
                window,
            )?;
            root.present()?;
            Ok(())
        })()
    })?;

    let p = dir.join("fig4.png");
    wrap(&p, {
        crate::io::out_path::check_output(&p).map_err(AnalysisError::new)?;
        let root = BitMapBackend::new(&p, (1200, 900)).into_drawing_area();
        (|| -> DynResult {
            root.fill(&WHITE)?;
            let (up, down) = root.split_vertically(450);
            let dt2 = a.report.derivative_interval;
            let scheme = match a.report.difference {
                super::series::Difference::Central => "central",
                super::series::Difference::Forward => "forward",
                super::series::Difference::Backward => "backward",
            };
            line_panel(
                &up,
                &format!("Fig. 4  d<F>/dt ({scheme} difference over {dt2:.3e} s), {label}"),
                "t (s)",
                "d<F>/dt (1/s)",
                &decimate(ti, &a.dforce, BUCKETS),
                BLUE,
                None,
            )?;
            line_panel(
                &down,
                &format!("Fig. 4  mean velocity, {label}"),
                "t (s)",
                "<V> (m/s)",
                &decimate(t, &s.speed, BUCKETS),
                RED,
                None,
            )?;
            root.present()?;
            Ok(())
        })()
    })?;

    for (name, what, acf, psd, fund, smooth, det) in [
        (
            "fig5.png",
            "force <F>",
            &a.acf_force,
            &a.psd_force,
            a.report.force_fundamental.as_ref(),
            &a.mt_force,
            a.report.force_detection.as_ref(),
        ),
        (
            "fig6.png",
            "velocity <V>",
            &a.acf_speed,
            &a.psd_speed,
            a.report.speed_fundamental.as_ref(),
            &a.mt_speed,
            a.report.speed_detection.as_ref(),
        ),
    ] {
        let p = dir.join(name);
        let fig = if name == "fig5.png" {
            "Fig. 5"
        } else {
            "Fig. 6"
        };
        wrap(&p, {
            crate::io::out_path::check_output(&p).map_err(AnalysisError::new)?;
            let root = BitMapBackend::new(&p, (1200, 900)).into_drawing_area();
            (|| -> DynResult {
                root.fill(&WHITE)?;
                let (up, down) = root.split_vertically(450);
                // Lags up to half the window: beyond that the biased ACF rests on too few pairs.
                let half = &acf[..acf.len().div_ceil(2)];
                let lag = |k: usize| k as f64 * s.dt;
                line_panel(
                    &up,
                    &format!("{fig}  autocorrelation of mean {what}, {label}"),
                    "lag (s)",
                    "rho",
                    &decimate(lag, half, BUCKETS),
                    BLUE,
                    None,
                )?;
                spectrum_panel(
                    &down,
                    &format!("{fig}  power spectrum of mean {what}"),
                    psd,
                    fund,
                    smooth,
                    det,
                )?;
                root.present()?;
                Ok(())
            })()
        })?;
    }
    if let Some(scan) = &a.report.lag_scan {
        lag_scan_plot(
            scan,
            &a.report.difference.describe(a.report.dt),
            label,
            &dir.join("lag-scan.png"),
        )?;
    }
    Ok(())
}

/// rho(dF/dt(t + s), V(t)) against s, with the sub-windows' error band.
fn lag_scan_plot(
    scan: &[super::report::LagPoint],
    scheme: &str,
    label: &str,
    path: &Path,
) -> Result<()> {
    let line = |f: fn(&super::report::LagPoint) -> f64| -> Vec<(f64, f64)> {
        scan.iter()
            .map(|p| (p.lag, f(p)))
            .filter(|p| p.1.is_finite())
            .collect()
    };
    let mid = line(|p| p.value);
    let lo = line(|p| p.value - p.se);
    let hi = line(|p| p.value + p.se);
    wrap(path, {
        crate::io::out_path::check_output(path).map_err(AnalysisError::new)?;
        let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
        (|| -> DynResult {
            root.fill(&WHITE)?;
            let x0 = scan.first().map_or(-1.0, |p| p.lag);
            let x1 = scan.last().map_or(1.0, |p| p.lag);
            let all: Vec<(f64, f64)> = lo.iter().chain(&hi).copied().collect();
            let (y0, y1) = range(&all);
            let mut chart = linear_chart(
                &root,
                &format!("rho(dF/dt(t + s), V(t)), {label}"),
                (x0..x1, y0..y1),
                (
                    "s (s): > 0, the force's change after the velocity sample",
                    "rho",
                ),
            )?;
            let c = RUN_COLORS[0];
            chart
                .draw_series(LineSeries::new(mid, c.stroke_width(2)))?
                .label(scheme.to_string())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            for band in [lo, hi] {
                chart.draw_series(LineSeries::new(band, c.mix(0.4)))?;
            }
            chart.draw_series(LineSeries::new([(0.0, y0), (0.0, y1)], BLACK.mix(0.3)))?;
            legend(&mut chart)?;
            root.present()?;
            Ok(())
        })()
    })
}

/// Colour ramp (dark blue - teal - yellow) for a value in [0, 1].
fn ramp(x: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (40.0, 20.0, 90.0),
        (50.0, 90.0, 150.0),
        (30.0, 160.0, 140.0),
        (150.0, 210.0, 70.0),
        (250.0, 230.0, 40.0),
    ];
    let x = if x.is_finite() {
        x.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = x * (STOPS.len() - 1) as f64;
    let i = (s.floor() as usize).min(STOPS.len() - 2);
    let w = s - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |p: f64, q: f64| (p + w * (q - p)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn pixel_size(y_extent: f64, z_extent: f64) -> (u32, u32) {
    // Keep the bed's aspect ratio; 900 px for the taller side.
    let scale = 900.0 / y_extent.max(z_extent).max(1e-9);
    (
        (y_extent * scale).round().max(200.0) as u32 + 120,
        (z_extent * scale).round().max(200.0) as u32 + 80,
    )
}

/// Arrows faster than this many reference speeds are clipped.
pub const QUIVER_CLIP: f64 = 3.0;

/// The reference speed of the arrows and the speed maps' colours.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ArrowScale {
    /// The given percentile of each picture's own speeds: every frame fills
    /// its picture, whatever its level.
    Percentile(f64),
    /// One speed, m/s, for every picture: frames before and after an event
    /// drawn to the same scale.
    Speed(f64),
}

impl ArrowScale {
    /// The reference speed among `sorted` speeds (ascending, finite).
    fn reference(self, sorted: &[f64]) -> f64 {
        match self {
            ArrowScale::Speed(v) => v,
            ArrowScale::Percentile(p) => sorted
                .get(
                    ((sorted.len() as f64 * p / 100.0) as usize)
                        .min(sorted.len().saturating_sub(1)),
                )
                .copied()
                .unwrap_or(0.0),
        }
    }

    /// How a title names the reference.
    fn label(self) -> String {
        match self {
            ArrowScale::Percentile(p) => format!("p{p}"),
            ArrowScale::Speed(_) => "fixed".into(),
        }
    }
}

/// Particle velocity vectors in the y-z plane (paper Fig. 3). Arrows are scaled
/// so that the reference speed of `scale` draws as `arrow_len`, m. Faster ones (the
/// reinserted spheres falling onto the bed at metres per second, which would
/// cross the whole picture) are drawn red at [`QUIVER_CLIP`] times that
/// length, and the title says how many: the bulk motion stays visible.
pub fn quiver_plot(
    frame: &Frame,
    grid_bounds: (f64, f64, f64, f64),
    arrow_len: f64,
    arrow_scale: ArrowScale,
    path: &Path,
) -> Result<()> {
    ensure_font();
    let (y0, y1, z0, z1) = grid_bounds;
    let mut speeds: Vec<f64> = frame.velocity.iter().map(|v| v[1].hypot(v[2])).collect();
    speeds.sort_by(|a, b| a.total_cmp(b));
    let vref = arrow_scale.reference(&speeds);
    let scale = if vref > 0.0 { arrow_len / vref } else { 0.0 };
    let clip = QUIVER_CLIP * vref;
    let clipped = speeds.iter().filter(|&&v| v > clip).count();
    let fastest = speeds.last().copied().unwrap_or(0.0);
    let title = format!(
        "t = {:.4} s, v(y-z): arrow {:.3} m = {:.2e} m/s ({}); {} > {:.1e} m/s clipped, red (max {:.1e})",
        frame.info.time, arrow_len, vref, arrow_scale.label(), clipped, clip, fastest
    );
    wrap(path, {
        crate::io::out_path::check_output(path).map_err(AnalysisError::new)?;
        let root = BitMapBackend::new(path, pixel_size(y1 - y0, z1 - z0)).into_drawing_area();
        (|| -> DynResult {
            root.fill(&WHITE)?;
            let mut chart = yz_chart(&root, &title, 14, (y0..y1, z0..z1))?;
            chart.draw_series(
                frame
                    .position
                    .iter()
                    .map(|p| Circle::new((p[1], p[2]), 2, RGBColor(190, 190, 190).filled())),
            )?;
            chart.draw_series(frame.position.iter().zip(&frame.velocity).map(|(p, v)| {
                let sp = v[1].hypot(v[2]);
                let (f, c) = if sp > clip && sp > 0.0 {
                    (clip / sp, RED)
                } else {
                    // Dark arrows (paper Fig. 3), darker for faster particles.
                    (
                        1.0,
                        ramp(if vref > 0.0 {
                            0.6 * (1.0 - sp / vref).max(0.0)
                        } else {
                            0.6
                        }),
                    )
                };
                PathElement::new(
                    vec![
                        (p[1], p[2]),
                        (p[1] + f * scale * v[1], p[2] + f * scale * v[2]),
                    ],
                    c,
                )
            }))?;
            root.present()?;
            Ok(())
        })()
    })
}

/// The colour scale of a speed map: its top and how many cells lie above.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedScale {
    /// Speed at the top of the colour bar, m/s.
    pub top: f64,
    /// Cells faster than `top` (drawn red).
    pub saturated: usize,
    /// The fastest cell, m/s.
    pub max: f64,
}

/// The top of a speed map's colour bar: [`QUIVER_CLIP`] times the
/// reference speed of the (finite) cell speeds, as the arrows of
/// [`quiver_plot`] are scaled; for a percentile, the fastest cell when that
/// is lower. On the paper bed a few cells of reinserted spheres falling at
/// 1 m/s would otherwise set the whole scale and leave the bed's mm/s
/// motion one colour.
pub fn speed_scale(speeds: &[f64], scale: ArrowScale) -> SpeedScale {
    let mut v: Vec<f64> = speeds.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(|a, b| a.total_cmp(b));
    let max = v.last().copied().unwrap_or(0.0);
    let vref = scale.reference(&v);
    let top = match scale {
        ArrowScale::Speed(_) => QUIVER_CLIP * vref,
        ArrowScale::Percentile(_) if vref > 0.0 => (QUIVER_CLIP * vref).min(max),
        ArrowScale::Percentile(_) => max,
    };
    SpeedScale {
        top,
        saturated: v.iter().filter(|&&x| x > top).count(),
        max,
    }
}

/// Speed map |(v_y, v_z)| of a coarse field (or of a difference field),
/// coloured up to [`speed_scale`] of the cells; faster cells red, counted
/// in the title.
pub fn speed_map(field: &CoarseField, title: &str, scale: ArrowScale, path: &Path) -> Result<()> {
    ensure_font();
    let g = &field.grid;
    let (y0, z0) = (g.y0, g.z0);
    let (y1, z1) = (g.y0 + g.ny as f64 * g.cell, g.z0 + g.nz as f64 * g.cell);
    let n = g.ny * g.nz;
    let speeds: Vec<f64> = (0..n).map(|i| field.speed(i)).collect();
    let colours = speed_scale(&speeds, scale);
    let vmax = colours.top;
    let title = if colours.saturated > 0 {
        format!(
            "{title}; scale to {:.1e} m/s = {QUIVER_CLIP} x {}, {} above it red (max {:.1e})",
            colours.top,
            match scale {
                ArrowScale::Percentile(p) => format!("p{p} of cells"),
                ArrowScale::Speed(v) => format!("{v:.1e} m/s (fixed)"),
            },
            colours.saturated,
            colours.max
        )
    } else {
        title.to_string()
    };
    let title = format!("{title}  (white = no particles)");
    let (w, h) = pixel_size(y1 - y0, z1 - z0);
    wrap(path, {
        crate::io::out_path::check_output(path).map_err(AnalysisError::new)?;
        let root = BitMapBackend::new(path, (w + 150, h)).into_drawing_area();
        (|| -> DynResult {
            root.fill(&WHITE)?;
            let (main, bar) = root.split_horizontally(w);
            let top = vmax.max(1e-300);
            let mut cb = ChartBuilder::on(&bar)
                .margin_top(40)
                .margin_bottom(50)
                .margin_right(20)
                .y_label_area_size(100)
                .build_cartesian_2d(0.0..1.0, 0.0..top)?;
            cb.configure_mesh()
                .disable_x_mesh()
                .disable_x_axis()
                .light_line_style(TRANSPARENT)
                .y_desc("speed (m/s)")
                .y_label_formatter(&|v| format!("{v:.2e}"))
                .label_style((FONT, 12))
                .draw()?;
            cb.draw_series((0..100).map(|k| {
                let (a, b) = (k as f64 / 100.0, (k + 1) as f64 / 100.0);
                Rectangle::new([(0.0, a * top), (1.0, b * top)], ramp(a).filled())
            }))?;
            let mut chart = yz_chart(&main, &title, 14, (y0..y1, z0..z1))?;
            chart.draw_series(
                (0..g.nz)
                    .flat_map(|iz| (0..g.ny).map(move |iy| (iy, iz)))
                    .filter_map(|(iy, iz)| {
                        let sp = field.speed(g.index(iy, iz));
                        if !sp.is_finite() {
                            return None;
                        }
                        let c = if sp > vmax {
                            RED
                        } else {
                            ramp(if vmax > 0.0 { sp / vmax } else { 0.0 })
                        };
                        let (ya, za) = (y0 + iy as f64 * g.cell, z0 + iz as f64 * g.cell);
                        Some(Rectangle::new(
                            [(ya, za), (ya + g.cell, za + g.cell)],
                            c.filled(),
                        ))
                    }),
            )?;
            root.present()?;
            Ok(())
        })()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_few_fast_cells_do_not_set_the_speed_scale() {
        // 1000 cells of the bed at about 1e-3 m/s, 10 of falling spheres at 1 m/s.
        let mut v: Vec<f64> = (0..1000)
            .map(|k| 1e-3 * (1.0 + k as f64 / 1000.0))
            .collect();
        v.extend([1.0; 10]);
        v.push(f64::NAN);
        let s = speed_scale(&v, ArrowScale::Percentile(90.0));
        assert!((s.top - QUIVER_CLIP * 1.909e-3).abs() < 1e-5, "{s:?}");
        assert_eq!((s.saturated, s.max), (10, 1.0));
        // Nothing far out: the fastest cell tops the scale, none saturated.
        let s = speed_scale(&v[..1000], ArrowScale::Percentile(90.0));
        assert_eq!((s.top, s.saturated), (v[999], 0));
        assert_eq!(speed_scale(&[], ArrowScale::Percentile(90.0)).saturated, 0);
        // A fixed speed is the same top for every map, whatever its cells.
        let s = speed_scale(&v, ArrowScale::Speed(1e-2));
        assert_eq!((s.top, s.saturated), (QUIVER_CLIP * 1e-2, 10));
        let s = speed_scale(&v[..10], ArrowScale::Speed(1e-2));
        assert_eq!((s.top, s.saturated), (QUIVER_CLIP * 1e-2, 0));
    }
}

/// One time step of the speed-against-error figure: its label, the wall
/// time of the study at it, and the largest |z| against the reference step
/// over all observables and over the flow's alone (with the seeds' spread
/// of the latter, when there are seeds).
#[derive(Debug, Clone, PartialEq)]
pub struct StepPoint {
    pub label: String,
    pub wall_hours: f64,
    pub worst_all: f64,
    pub worst_flow: f64,
    pub flow_spread: Option<f64>,
}

/// docs/accuracy.md's figure: the largest |z| against the wall time, a
/// point a step, with the 2-sigma line of the agreement rule.
pub fn steps_figure(points: &[StepPoint], path: &Path) -> Result<()> {
    ensure_font();
    wrap(path, {
        crate::io::out_path::check_output(path).map_err(AnalysisError::new)?;
        let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
        (|| -> DynResult {
            root.fill(&WHITE)?;
            let x1 = points.iter().map(|p| p.wall_hours).fold(1.0, f64::max) * 1.15;
            let y1 = points
                .iter()
                .map(|p| p.worst_all.max(p.worst_flow + p.flow_spread.unwrap_or(0.0)))
                .filter(|v| v.is_finite())
                .fold(3.0, f64::max)
                * 1.15;
            let mut chart = linear_chart(
                &root,
                "Speed against error: the paper's study at larger steps",
                (0.0..x1, 0.0..y1),
                (
                    "wall time of the study (core-hours)",
                    "largest |z| against dt = 1e-5 s",
                ),
            )?;
            chart
                .draw_series(LineSeries::new([(0.0, 2.0), (x1, 2.0)], BLACK.mix(0.5)))?
                .label("|z| = 2 (the agreement rule)")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.5)));
            let (all, flow) = (RUN_COLORS[0], RUN_COLORS[1]);
            chart
                .draw_series(
                    points
                        .iter()
                        .filter(|p| p.worst_all.is_finite())
                        .map(|p| Circle::new((p.wall_hours, p.worst_all), 6, all.filled())),
                )?
                .label("all observables")
                .legend(move |(x, y)| Circle::new((x + 10, y), 6, all.filled()));
            chart
                .draw_series(
                    points.iter().filter(|p| p.worst_flow.is_finite()).map(|p| {
                        TriangleMarker::new((p.wall_hours, p.worst_flow), 8, flow.filled())
                    }),
                )?
                .label("the flow's (Table 2, lines, levels, events)")
                .legend(move |(x, y)| TriangleMarker::new((x + 10, y), 8, flow.filled()));
            for p in points {
                if let Some(s) = p.flow_spread {
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![
                            (p.wall_hours, p.worst_flow - s),
                            (p.wall_hours, p.worst_flow + s),
                        ],
                        flow.stroke_width(2),
                    )))?;
                }
                let y = if p.worst_all.is_finite() {
                    p.worst_all
                } else {
                    p.worst_flow
                };
                chart.draw_series(std::iter::once(Text::new(
                    p.label.clone(),
                    (p.wall_hours, y),
                    (FONT, 14).into_font(),
                )))?;
            }
            legend(&mut chart)?;
            root.present()?;
            Ok(())
        })()
    })
}

/// The sensitivity map (docs/reproduction/sensitivity.png): each published
/// correlation of each run against the sample interval, a marker per
/// sampling and difference scheme with silo's error bar, the published
/// value as a black line, the declared pipeline ringed; the number of
/// variants tried is in the title.
pub fn sensitivity_figure(
    map: &super::sensitivity::Sensitivity,
    reference: &super::reference::ReferenceFile,
    path: &Path,
) -> Result<()> {
    use super::pipeline::Sampling;
    use super::series::Difference;
    ensure_font();
    let quantities = ["rho(dF/dt, V)", "rho(dF/dt, dV/dt)"];
    let labels: Vec<String> = reference
        .runs
        .iter()
        .filter(|r| r.rho_df_v.is_some() || r.rho_df_dv.is_some())
        .map(|r| r.label.clone())
        .collect();
    let published = |q: &str, label: &str| {
        let r = reference.runs.iter().find(|r| r.label == label)?;
        if q == quantities[0] {
            r.rho_df_v
        } else {
            r.rho_df_dv
        }
    };
    let (x0, x1) = map
        .rows
        .iter()
        .map(|r| r.variant.interval)
        .fold((f64::INFINITY, 0.0f64), |(a, b), h| (a.min(h), b.max(h)));
    let (x0, x1) = (x0 / 1.5, x1 * 1.8);
    let schemes = [
        (Sampling::Points, Difference::Central),
        (Sampling::Points, Difference::Forward),
        (Sampling::Points, Difference::Backward),
        (Sampling::Means, Difference::Central),
        (Sampling::Means, Difference::Forward),
        (Sampling::Means, Difference::Backward),
    ];
    wrap(path, {
        crate::io::out_path::check_output(path).map_err(AnalysisError::new)?;
        let cols = labels.len().max(1);
        let root = BitMapBackend::new(path, (560 * cols as u32, 1040)).into_drawing_area();
        (|| -> DynResult {
            root.fill(&WHITE)?;
            let (top, body) = root.split_vertically(70);
            top.draw(&Text::new(
                format!(
                    "Table 2 against the sample interval: {} variants (points / block means x central / forward / backward); the paper's value black, the declared pipeline ringed",
                    map.variants
                ),
                (20, 12),
                (FONT, 18).into_font(),
            ))?;
            top.draw(&Text::new(
                map.pipeline.clone(),
                (20, 40),
                (FONT, 13).into_font(),
            ))?;
            let panels = body.split_evenly((quantities.len(), cols));
            for (qi, q) in quantities.iter().enumerate() {
                for (li, label) in labels.iter().enumerate() {
                    let area = &panels[qi * cols + li];
                    let name = format!("{q} {label}");
                    let pts: Vec<(usize, f64, f64, f64, bool)> = map
                        .rows
                        .iter()
                        .filter_map(|r| {
                            let i = r.items.iter().find(|i| i.name == name)?;
                            let k = schemes
                                .iter()
                                .position(|s| *s == (r.variant.sampling, r.variant.difference))?;
                            (i.value.is_finite() && i.se.is_finite()).then_some((
                                k,
                                r.variant.interval,
                                i.value,
                                i.se,
                                r.declared,
                            ))
                        })
                        .collect();
                    let mut lo = pts.iter().map(|p| p.2 - p.3).fold(f64::INFINITY, f64::min);
                    let mut hi = pts
                        .iter()
                        .map(|p| p.2 + p.3)
                        .fold(f64::NEG_INFINITY, f64::max);
                    if let Some(v) = published(q, label) {
                        lo = lo.min(v);
                        hi = hi.max(v);
                    }
                    if !(lo.is_finite() && hi.is_finite()) {
                        continue;
                    }
                    let pad = 0.08 * (hi - lo).max(0.05);
                    let mut chart = ChartBuilder::on(area)
                        .caption(format!("{q}, {label}"), (FONT, 18))
                        .margin(10)
                        .x_label_area_size(40)
                        .y_label_area_size(60)
                        .build_cartesian_2d((x0..x1).log_scale(), (lo - pad)..(hi + pad))?;
                    chart
                        .configure_mesh()
                        .x_desc("sample interval h (s)")
                        .y_desc("rho")
                        .label_style((FONT, 13))
                        .draw()?;
                    if let Some(v) = published(q, label) {
                        chart
                            .draw_series(LineSeries::new(
                                [(x0, v), (x1, v)],
                                BLACK.stroke_width(2),
                            ))?
                            .label(format!("paper {v}"))
                            .legend(|(x, y)| {
                                PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2))
                            });
                    }
                    for (k, (sampling, diff)) in schemes.iter().enumerate() {
                        let c = RUN_COLORS[k % 3];
                        // Offsets in log x keep the six markers of an interval apart.
                        let dx = (1.0 + 0.045 * (k as f64 - 2.5)).max(0.5);
                        let series: Vec<(f64, f64, f64)> = pts
                            .iter()
                            .filter(|p| p.0 == k)
                            .map(|p| (p.1 * dx, p.2, p.3))
                            .collect();
                        for &(x, y, se) in &series {
                            chart.draw_series(std::iter::once(PathElement::new(
                                vec![(x, y - se), (x, y + se)],
                                c.mix(0.7),
                            )))?;
                        }
                        let word = super::sensitivity::difference_word(*diff);
                        let name = match sampling {
                            Sampling::Points => format!("points, {word}"),
                            Sampling::Means => format!("means, {word}"),
                        };
                        let filled = *sampling == Sampling::Points;
                        let anno = chart.draw_series(series.iter().map(|&(x, y, _)| {
                            if filled {
                                Circle::new((x, y), 4, c.filled())
                            } else {
                                Circle::new((x, y), 4, c.stroke_width(2))
                            }
                        }))?;
                        if qi == 0 && li == 0 {
                            anno.label(name).legend(move |(x, y)| {
                                if filled {
                                    Circle::new((x + 10, y), 4, c.filled())
                                } else {
                                    Circle::new((x + 10, y), 4, c.stroke_width(2))
                                }
                            });
                        }
                    }
                    for p in pts.iter().filter(|p| p.4) {
                        let dx = 1.0 + 0.045 * (p.0 as f64 - 2.5);
                        chart.draw_series(std::iter::once(Circle::new(
                            (p.1 * dx, p.2),
                            10,
                            BLACK.stroke_width(2),
                        )))?;
                    }
                    if qi == 0 && li == 0 {
                        chart
                            .configure_series_labels()
                            .position(SeriesLabelPosition::LowerRight)
                            .label_font((FONT, 12))
                            .background_style(WHITE.mix(0.8))
                            .border_style(BLACK)
                            .draw()?;
                    }
                }
            }
            root.present()?;
            Ok(())
        })()
    })
}
