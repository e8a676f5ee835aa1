//! Published values beside a run's: `silo-tools compare --reference FILE`.
//!
//! A reproduction is a comparison of one realisation of a chaotic flow with
//! another: the published number scatters about the model's expectation as
//! much as silo's does. This module reads the published numbers (a YAML
//! file, one entry per run label) and gives each a verdict by one rule,
//! scored the same way on both sides:
//!
//! - a number (a correlation, a level): *agrees* when silo's value lies
//!   within `within` combined standard errors of it (2 by default), the
//!   combined error being sqrt(1 + s^2) times silo's, with s the published
//!   value's own spread as a multiple of silo's (`paper_spread`, 1 by
//!   default: the paper's run scatters as silo's does); *differs* beyond;
//! - a fundamental: each side's statement is "a line at f" or "none".
//!   The same statement *agrees* (a line within the estimate's resolution
//!   of the published one), a different one *differs*, whichever side finds
//!   the line. silo's non-detection carries the test's power beside it (the
//!   smallest line it would have found, `power`), so a reader sees how
//!   strong a line "none" excludes; the paper states no test, so its own
//!   "none" carries no power;
//! - a regime: the same regime *agrees*; any other, `indeterminate`
//!   included, *differs*;
//! - *not established* is kept for what silo could not test: a frequency
//!   outside the band searched, a number without an error bar.
//!
//! The `contrast` section of a file sets the paper's central claim, the
//! difference between its slow and fast flow, against silo's with error
//! bars: the gap in rho(dF/dt, V), and the force and velocity lines of one
//! rate against the other.
//!
//! A reference may state the window its values hold for (`from`, s); a run
//! whose window starts earlier is compared all the same, with a note, since
//! a transient against a stationary value is a comparison of unlike things.

use super::error::{AnalysisError, Result};
use super::multitaper::Detection;
use super::power::LinePower;
use super::regime::Regime;
use super::report::{RunPower, SpectraReport};
use super::uncertainty::Estimate;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Default of `--agree-within`: combined standard errors.
pub const DEFAULT_WITHIN: f64 = 2.0;

/// Default of `--paper-spread`: the published value's standard error as a
/// multiple of silo's (one realisation each of the same flow).
pub const DEFAULT_PAPER_SPREAD: f64 = 1.0;

/// The agreement rule: within `within` combined standard errors, the
/// published value's own error `paper_spread` times silo's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rule {
    pub within: f64,
    pub paper_spread: f64,
}

impl Default for Rule {
    fn default() -> Self {
        Rule {
            within: DEFAULT_WITHIN,
            paper_spread: DEFAULT_PAPER_SPREAD,
        }
    }
}

impl Rule {
    /// The combined standard error as a multiple of silo's.
    pub fn factor(&self) -> f64 {
        (1.0 + self.paper_spread * self.paper_spread).sqrt()
    }

    /// Refuses a rule that cannot be applied (before a long analysis).
    pub fn check(&self) -> Result<()> {
        if !(self.within.is_finite() && self.within > 0.0) {
            return Err(AnalysisError::new(format!(
                "--agree-within must be > 0 standard errors, got {}",
                self.within
            )));
        }
        if !(self.paper_spread.is_finite() && self.paper_spread >= 0.0) {
            return Err(AnalysisError::new(format!(
                "--paper-spread must be >= 0 (a multiple of silo's error bar), got {}",
                self.paper_spread
            )));
        }
        Ok(())
    }
}

/// A reference file: where the values come from and one entry per run.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceFile {
    /// Where the values are published (cited in the output).
    pub source: String,
    /// Start of the window the values hold for, s (the paper: t > 100 s).
    pub from: Option<f64>,
    /// The values, per run label (`600/min`, or a `compare --labels` label).
    pub runs: Vec<ReferenceRun>,
    /// The contrast between a slow and a fast run, if the publication
    /// draws one.
    pub contrast: Option<ReferenceContrast>,
}

/// The published contrast between two runs (`slow` and `fast` labels).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceContrast {
    pub slow: String,
    pub fast: String,
    /// rho(dF/dt, V) of the fast run less that of the slow.
    pub rho_df_v_gap: Option<f64>,
    /// A force line at this frequency, Hz, at the slow rate and none at
    /// the fast.
    pub force_line: Option<f64>,
    /// A velocity line at this frequency, Hz, at the fast rate and none at
    /// the slow.
    pub speed_line: Option<f64>,
}

/// The published values of one run; every value is optional (a missing
/// `Option` field is `None`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceRun {
    /// The run label it belongs to.
    pub label: String,
    /// rho(dF/dt, V).
    pub rho_df_v: Option<f64>,
    /// rho(dF/dt, dV/dt).
    pub rho_df_dv: Option<f64>,
    /// Mean of `<F>` (units of m g).
    pub force_mean: Option<f64>,
    /// Mean of `<V>`, m/s.
    pub speed_mean: Option<f64>,
    /// Fundamental of `<F>`: Hz, or `none`.
    pub force_fundamental: Option<Line>,
    /// Fundamental of `<V>`: Hz, or `none`.
    pub speed_fundamental: Option<Line>,
    /// `kinetic` or `kinematic`.
    pub regime: Option<ReferenceRegime>,
}

/// A published fundamental: a frequency, or the statement that there is none.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Line {
    /// f*, Hz.
    Hz(f64),
    /// `none`: the publication says there is no fundamental.
    None,
}

impl<'de> Deserialize<'de> for Line {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct LineVisitor;
        impl serde::de::Visitor<'_> for LineVisitor {
            type Value = Line;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a frequency in Hz, or none")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> std::result::Result<Line, E> {
                Ok(Line::Hz(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> std::result::Result<Line, E> {
                Ok(Line::Hz(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> std::result::Result<Line, E> {
                Ok(Line::Hz(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> std::result::Result<Line, E> {
                if v == "none" {
                    Ok(Line::None)
                } else {
                    Err(E::invalid_value(serde::de::Unexpected::Str(v), &self))
                }
            }
        }
        d.deserialize_any(LineVisitor)
    }
}

/// The two regimes a publication can name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceRegime {
    Kinetic,
    Kinematic,
}

/// How a published value stands against silo's estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Within the error bar (or the same statement).
    Agrees,
    /// Beyond it (or the opposite statement).
    Differs,
    /// silo's run cannot say (no evident line, an indeterminate regime, no
    /// error bar).
    NotEstablished,
}

impl Verdict {
    fn word(self) -> &'static str {
        match self {
            Verdict::Agrees => "agrees",
            Verdict::Differs => "differs",
            Verdict::NotEstablished => "not established",
        }
    }
}

/// One published value against silo's.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Run label.
    pub run: String,
    /// Quantity, as the `compare` table names it.
    pub quantity: &'static str,
    /// The published value as written (a number, a frequency, `none`, a regime).
    pub reference: String,
    /// silo's value as printed.
    pub silo: String,
    /// silo's value and standard error, for numbers (the cell rounds them).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub estimate: Option<(f64, f64)>,
    /// (silo - reference) / standard error, for numbers.
    pub z: Option<f64>,
    pub verdict: Verdict,
}

/// Every comparison of a reference file with a set of runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReferenceReport {
    /// The file's `source`.
    pub source: String,
    /// The agreement rule.
    pub rule: Rule,
    /// The file's `from`, s.
    pub reference_from: Option<f64>,
    pub rows: Vec<Comparison>,
    /// The contrast between the slow and the fast run (empty without a
    /// `contrast` section, or when a label matches no run).
    pub contrast: Vec<ContrastRow>,
    /// Runs compared over a window that starts before `reference_from`, and
    /// reference labels that match no run.
    pub notes: Vec<String>,
}

/// One quantity of the contrast, silo's against the publication's.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContrastRow {
    pub quantity: String,
    /// The published contrast as written.
    pub reference: String,
    /// silo's value and standard error.
    pub value: f64,
    pub se: f64,
    /// For the gap: (silo - published) / combined error; for a line: silo's
    /// contrast over its own error (the publication gives a sign, not a
    /// number).
    pub z: f64,
    pub verdict: Verdict,
}

impl ReferenceFile {
    /// Reads and checks a reference file; errors name the file and the field.
    pub fn read(path: &Path) -> Result<Self> {
        let text =
            crate::io::read_text(path, crate::io::MAX_YAML_BYTES).map_err(AnalysisError::new)?;
        Self::parse(&text).map_err(|e| AnalysisError::new(format!("{}: {e}", path.display())))
    }

    /// Parses and checks the YAML text.
    pub fn parse(text: &str) -> std::result::Result<Self, String> {
        let file: ReferenceFile = serde_yaml::from_str(text).map_err(|e| e.to_string())?;
        file.check()?;
        Ok(file)
    }

    fn check(&self) -> std::result::Result<(), String> {
        if self.runs.is_empty() {
            return Err("runs: no entries".into());
        }
        if let Some(from) = self.from {
            if !from.is_finite() || from < 0.0 {
                return Err(format!("from: must be a time >= 0 s, got {from}"));
            }
        }
        for (k, r) in self.runs.iter().enumerate() {
            let at = format!("runs[{k}] ({})", r.label);
            if r.label.trim().is_empty() {
                return Err(format!("runs[{k}].label: empty"));
            }
            if self.runs[..k].iter().any(|o| o.label == r.label) {
                return Err(format!("{at}: label given twice"));
            }
            for (name, v) in [("rho_df_v", r.rho_df_v), ("rho_df_dv", r.rho_df_dv)] {
                if let Some(v) = v {
                    if !(-1.0..=1.0).contains(&v) {
                        return Err(format!(
                            "{at}.{name}: a correlation lies in [-1, 1], got {v}"
                        ));
                    }
                }
            }
            for (name, v) in [("force_mean", r.force_mean), ("speed_mean", r.speed_mean)] {
                if let Some(v) = v {
                    if !v.is_finite() || v < 0.0 {
                        return Err(format!("{at}.{name}: must be a finite value >= 0, got {v}"));
                    }
                }
            }
            for (name, v) in [
                ("force_fundamental", r.force_fundamental),
                ("speed_fundamental", r.speed_fundamental),
            ] {
                if let Some(Line::Hz(f)) = v {
                    if !f.is_finite() || f <= 0.0 {
                        return Err(format!(
                            "{at}.{name}: a frequency in Hz > 0, or none; got {f}"
                        ));
                    }
                }
            }
        }
        if let Some(c) = &self.contrast {
            for (name, label) in [("slow", &c.slow), ("fast", &c.fast)] {
                if !self.runs.iter().any(|r| &r.label == label) {
                    return Err(format!(
                        "contrast.{name}: `{label}` is not the label of an entry of runs"
                    ));
                }
            }
            if c.slow == c.fast {
                return Err("contrast: slow and fast are the same run".into());
            }
            if let Some(g) = c.rho_df_v_gap {
                if !(-2.0..=2.0).contains(&g) {
                    return Err(format!(
                        "contrast.rho_df_v_gap: a difference of correlations lies in [-2, 2], got {g}"
                    ));
                }
            }
            for (name, v) in [("force_line", c.force_line), ("speed_line", c.speed_line)] {
                if let Some(f) = v {
                    if !(f.is_finite() && f > 0.0) {
                        return Err(format!("contrast.{name}: a frequency in Hz > 0, got {f}"));
                    }
                }
            }
        }
        Ok(())
    }

    /// Whether the file states any line (a fundamental, `none` included, or
    /// a contrast of lines): only then is the test's power needed.
    pub fn has_lines(&self) -> bool {
        self.runs
            .iter()
            .any(|r| r.force_fundamental.is_some() || r.speed_fundamental.is_some())
            || self
                .contrast
                .as_ref()
                .is_some_and(|c| c.force_line.is_some() || c.speed_line.is_some())
    }

    /// Every frequency the file names (the lines and the contrast's), for
    /// the detection power to be measured at.
    pub fn frequencies(&self) -> Vec<f64> {
        let mut f: Vec<f64> = self
            .runs
            .iter()
            .flat_map(|r| [r.force_fundamental, r.speed_fundamental])
            .filter_map(|l| match l {
                Some(Line::Hz(f)) => Some(f),
                _ => None,
            })
            .chain(
                self.contrast
                    .iter()
                    .flat_map(|c| [c.force_line, c.speed_line])
                    .flatten(),
            )
            .collect();
        f.sort_by(f64::total_cmp);
        f.dedup();
        f
    }

    /// Compares every value with the run of the same label.
    pub fn compare(&self, reports: &[SpectraReport], rule: Rule) -> Result<ReferenceReport> {
        rule.check()?;
        let mut rows = Vec::new();
        let mut notes = Vec::new();
        for entry in &self.runs {
            // Every run of that label (seeds of one rate share it): each
            // is one realisation to set against the published one.
            let matching: Vec<&SpectraReport> =
                reports.iter().filter(|r| r.label == entry.label).collect();
            if matching.is_empty() {
                notes.push(format!(
                    "reference run {} matches no log: skipped",
                    entry.label
                ));
            }
            for r in &matching {
                let name = if matching.len() > 1 {
                    format!("{} ({})", r.label, r.source)
                } else {
                    r.label.clone()
                };
                if let Some(from) = self.from {
                    if r.t_from < from {
                        notes.push(format!(
                            "{name}: window {:.1}-{:.1} s starts before the reference's {from} s",
                            r.t_from, r.t_to
                        ));
                    }
                }
                // A published level set against a drifting window: the
                // run's mean depends on where its window ends.
                for (what, t) in [("<F>", &r.force_trend), ("<V>", &r.speed_trend)] {
                    if let Some(t) = t.filter(|t| t.drifting) {
                        notes.push(format!(
                            "{name}: {what} drifts over the window ({:+.3e} +- {:.1e} a second, t = {:+.1}): its mean depends on where the window ends",
                            t.slope, t.se, t.t
                        ));
                    }
                }
                rows.extend(compare_run(entry, r, &name, rule));
            }
        }
        if rows.is_empty() {
            let labels: Vec<&str> = reports.iter().map(|r| r.label.as_str()).collect();
            return Err(AnalysisError::new(format!(
                "--reference: no run label of the reference matches the logs' ({}); \
                 set them with --labels",
                labels.join(", ")
            )));
        }
        let contrast = match &self.contrast {
            Some(c) => contrast_rows(c, reports, rule, &mut notes),
            None => Vec::new(),
        };
        Ok(ReferenceReport {
            source: self.source.clone(),
            rule,
            reference_from: self.from,
            rows,
            contrast,
            notes,
        })
    }
}

/// The rows of one run (`name` in the output) against its entry.
fn compare_run(entry: &ReferenceRun, r: &SpectraReport, name: &str, rule: Rule) -> Vec<Comparison> {
    let u = &r.uncertainty;
    let mut rows = Vec::new();
    let mut number = |quantity, reference: Option<f64>, e: &Estimate, silo: String| {
        if let Some(x) = reference {
            let (z, verdict) = number_verdict(e.value, e.se, x, rule);
            rows.push(Comparison {
                run: name.to_string(),
                quantity,
                reference: format!("{x}"),
                silo,
                estimate: Some((e.value, e.se)),
                z,
                verdict,
            });
        }
    };
    let pm = |e: &Estimate, d: usize| format!("{:+.*} +- {:.*}", d, e.value, d, e.se);
    number(
        "rho(dF/dt, V)",
        entry.rho_df_v,
        &u.rho_df_v,
        pm(&u.rho_df_v, 3),
    );
    number(
        "rho(dF/dt, dV/dt)",
        entry.rho_df_dv,
        &u.rho_df_dv,
        pm(&u.rho_df_dv, 3),
    );
    number(
        "<F> mean",
        entry.force_mean,
        &u.force_mean,
        format!("{:.4} +- {:.4}", u.force_mean.value, u.force_mean.se),
    );
    number(
        "<V> mean (m/s)",
        entry.speed_mean,
        &u.speed_mean,
        format!("{:.4e} +- {:.1e}", u.speed_mean.value, u.speed_mean.se),
    );
    let power = r.power.as_ref();
    for (quantity, line, d, p) in [
        (
            "smoothed f* <F> (Hz)",
            entry.force_fundamental,
            &r.force_detection,
            power.map(|p| &p.force[..]),
        ),
        (
            "smoothed f* <V> (Hz)",
            entry.speed_fundamental,
            &r.speed_detection,
            power.map(|p| &p.speed[..]),
        ),
    ] {
        if let Some(line) = line {
            rows.push(Comparison {
                run: name.to_string(),
                quantity,
                reference: match line {
                    Line::Hz(f) => format!("{f} Hz"),
                    Line::None => "none".into(),
                },
                silo: detection_cell(d.as_ref(), line, r.search_band, p.unwrap_or(&[])),
                estimate: None,
                z: None,
                verdict: line_verdict(d.as_ref(), line, r.search_band, p.unwrap_or(&[])),
            });
        }
    }
    if let Some(reg) = entry.regime {
        let (published, expected) = match reg {
            ReferenceRegime::Kinetic => ("kinetic", Regime::Kinetic),
            ReferenceRegime::Kinematic => ("kinematic", Regime::Kinematic),
        };
        let got = r.regime.regime;
        rows.push(Comparison {
            run: name.to_string(),
            quantity: "regime",
            reference: published.into(),
            silo: format!("{got:?}").to_lowercase(),
            estimate: None,
            z: None,
            // Neither regime's signature is a statement of its own, scored
            // as any other: the publication names one, silo another or none.
            verdict: if got == expected {
                Verdict::Agrees
            } else {
                Verdict::Differs
            },
        });
    }
    rows
}

/// A number against an estimate with standard error `se`: z on the
/// combined error of `rule`, and the verdict.
pub fn number_verdict(value: f64, se: f64, reference: f64, rule: Rule) -> (Option<f64>, Verdict) {
    if !(se.is_finite() && se > 0.0 && value.is_finite()) {
        return (None, Verdict::NotEstablished);
    }
    let z = (value - reference) / (se * rule.factor());
    let verdict = if z.abs() <= rule.within {
        Verdict::Agrees
    } else {
        Verdict::Differs
    };
    (Some(z), verdict)
}

/// Whether a published frequency lies outside the band silo's test searched
/// (then the test could not have found it).
fn outside(line: Line, (lo, hi): (f64, f64)) -> bool {
    matches!(line, Line::Hz(f) if f < lo || f > hi)
}

/// A published fundamental against silo's smoothed test over `band` (Hz;
/// `d` is `None` when the band held no candidate): the same statement
/// agrees, another differs, on either side. A line silo's test could not
/// have found (outside the band, or `powers` measured at it show that not
/// even a sine holding the whole variance would be found) is not
/// established: a blind test's "none" says nothing.
pub fn line_verdict(
    d: Option<&Detection>,
    line: Line,
    band: (f64, f64),
    powers: &[LinePower],
) -> Verdict {
    if outside(line, band) {
        return Verdict::NotEstablished;
    }
    let found = d.filter(|d| d.evident);
    match (line, found) {
        (Line::None, None) => Verdict::Agrees,
        (Line::None, Some(_)) => Verdict::Differs,
        (Line::Hz(f), Some(d)) if d.covers(f) => Verdict::Agrees,
        (Line::Hz(f), None) if blind_at(powers, f) => Verdict::NotEstablished,
        (Line::Hz(_), _) => Verdict::Differs,
    }
}

/// Whether the measured power at `f` says no line there would be found.
fn blind_at(powers: &[LinePower], f: f64) -> bool {
    powers
        .iter()
        .any(|p| (p.freq - f).abs() < 1e-9 && p.fraction.is_none())
}

/// The power at `f` among a run's measured ones, in words.
fn power_words(powers: &[LinePower], f: f64) -> Option<String> {
    let p = powers.iter().find(|p| (p.freq - f).abs() < 1e-9)?;
    Some(match p.fraction {
        Some(q) => format!(
            "a line of {} of the variance at {:.3} Hz would be found",
            percent(q),
            p.freq
        ),
        None => format!(
            "no line at {:.3} Hz would be found, not even one holding the whole variance, at {} of {} phases",
            p.freq,
            (p.level * p.phases as f64).ceil(),
            p.phases
        ),
    })
}

/// A share as a percentage with two significant digits.
pub fn percent(q: f64) -> String {
    let pc = 100.0 * q;
    let digits = if pc >= 10.0 {
        0
    } else {
        (1.0 - pc.log10().floor()).max(0.0) as usize
    };
    format!("{pc:.digits$} %")
}

fn detection_cell(
    d: Option<&Detection>,
    line: Line,
    band: (f64, f64),
    powers: &[LinePower],
) -> String {
    if outside(line, band) {
        return format!(
            "not searched: the band was {:.3}-{:.3} Hz (--fmin, --fmax, a longer window)",
            band.0, band.1
        );
    }
    let mut cell = match d {
        Some(d) => format!(
            "{} at {:.3} +- {:.3} (ratio {:.1} / {:.1})",
            if d.evident {
                "evident"
            } else {
                "none evident, highest"
            },
            d.freq,
            d.resolution,
            d.ratio,
            d.threshold
        ),
        None => "no candidate in the band".into(),
    };
    // Where silo finds no line, how strong a line its test excludes: at the
    // published frequency, else at its own highest candidate.
    if !d.is_some_and(|d| d.evident) {
        let at = match (line, d) {
            (Line::Hz(f), _) => Some(f),
            (Line::None, Some(d)) => Some(d.freq),
            (Line::None, None) => None,
        };
        if let Some(words) = at.and_then(|f| power_words(powers, f)) {
            cell.push_str("; ");
            cell.push_str(&words);
        }
    }
    cell
}

/// Var(ln(chi2_nu / nu)) for nu = 2K: the trigamma function at K,
/// pi^2 / 6 - sum_{n < K} 1 / n^2 (exact for whole K).
pub fn log_chi2_variance(tapers: usize) -> f64 {
    std::f64::consts::PI.powi(2) / 6.0
        - (1..tapers.max(1))
            .map(|n| 1.0 / (n * n) as f64)
            .sum::<f64>()
}

/// Mean value and standard error of a quantity over the runs of one label
/// (seeds of a rate): the mean of their values, its error sqrt(sum se^2) / m.
fn pooled(values: &[(f64, f64)]) -> Option<(f64, f64)> {
    if values.is_empty() {
        return None;
    }
    let m = values.len() as f64;
    let v = values.iter().map(|x| x.0).sum::<f64>() / m;
    let se = values.iter().map(|x| x.1 * x.1).sum::<f64>().sqrt() / m;
    Some((v, se))
}

/// The contrast rows of `c` from the runs of its two labels.
fn contrast_rows(
    c: &ReferenceContrast,
    reports: &[SpectraReport],
    rule: Rule,
    notes: &mut Vec<String>,
) -> Vec<ContrastRow> {
    let runs = |label: &str| -> Vec<&SpectraReport> {
        reports.iter().filter(|r| r.label == label).collect()
    };
    let (slow, fast) = (runs(&c.slow), runs(&c.fast));
    if slow.is_empty() || fast.is_empty() {
        notes.push(format!(
            "contrast {} against {}: a label matches no log, skipped",
            c.fast, c.slow
        ));
        return Vec::new();
    }
    let mut rows = Vec::new();
    if let Some(gap) = c.rho_df_v_gap {
        let rho = |rs: &[&SpectraReport]| {
            let v: Vec<(f64, f64)> = rs
                .iter()
                .map(|r| (r.uncertainty.rho_df_v.value, r.uncertainty.rho_df_v.se))
                .collect();
            pooled(&v)
        };
        if let (Some((f, sf)), Some((s, ss))) = (rho(&fast), rho(&slow)) {
            let (value, se) = (f - s, (sf * sf + ss * ss).sqrt());
            let (z, verdict) = number_verdict(value, se, gap, rule);
            rows.push(ContrastRow {
                quantity: format!("rho(dF/dt, V) at {} less at {}", c.fast, c.slow),
                reference: format!("{gap:+}"),
                value,
                se,
                z: z.unwrap_or(f64::NAN),
                verdict,
            });
        }
    }
    for (what, line, at, against, pick) in [
        (
            "<F>",
            c.force_line,
            &slow,
            &fast,
            (|p: &RunPower| &p.force[..]) as fn(&RunPower) -> &[LinePower],
        ),
        (
            "<V>",
            c.speed_line,
            &fast,
            &slow,
            (|p: &RunPower| &p.speed[..]) as fn(&RunPower) -> &[LinePower],
        ),
    ] {
        let Some(f) = line else { continue };
        // ln(ratio at f) of each run: the test's statistic, chi-square with
        // 2K degrees of freedom over a background of many bins.
        let ln_ratio = |rs: &[&SpectraReport]| -> Option<(f64, f64)> {
            let v: Option<Vec<(f64, f64)>> = rs
                .iter()
                .map(|r| {
                    let p = pick(r.power.as_ref()?);
                    let ratio = p.iter().find(|p| (p.freq - f).abs() < 1e-9)?.ratio?;
                    Some((ratio.ln(), log_chi2_variance(r.tapers).sqrt()))
                })
                .collect();
            pooled(&v?)
        };
        let (with, without) = (at[0].label.clone(), against[0].label.clone());
        match (ln_ratio(at), ln_ratio(against)) {
            (Some((a, sa)), Some((b, sb))) => {
                let (value, se) = (a - b, (sa * sa + sb * sb).sqrt());
                let z = value / se;
                // A line the test could not find in the run said to hold it
                // leaves the contrast open, as it does the line's verdict.
                let blind = at
                    .iter()
                    .any(|r| r.power.as_ref().is_some_and(|p| blind_at(pick(p), f)));
                rows.push(ContrastRow {
                    quantity: format!(
                        "ln(line ratio of {what} at {f} Hz): {with} less {without}"
                    ),
                    reference: format!("> 0 (a line at {with}, none at {without})"),
                    value,
                    se,
                    z,
                    verdict: if z > rule.within {
                        Verdict::Agrees
                    } else if blind {
                        Verdict::NotEstablished
                    } else {
                        Verdict::Differs
                    },
                });
            }
            _ => notes.push(format!(
                "contrast of the {what} line at {f} Hz: the line ratio is not known (outside the band, or the power was not measured)"
            )),
        }
    }
    rows
}

impl ReferenceReport {
    /// The table printed under the `compare` table.
    pub fn to_table(&self) -> String {
        let mut s = format!(
            "\nagainst {} (agrees: within {} combined standard errors, the published value's own {} x silo's; z on the combined error)\n",
            self.source, self.rule.within, self.rule.paper_spread
        );
        let head = ["run", "quantity", "reference", "silo", "z", "verdict"];
        let cells: Vec<Vec<String>> = self
            .rows
            .iter()
            .map(|c| {
                vec![
                    c.run.clone(),
                    c.quantity.to_string(),
                    c.reference.clone(),
                    c.silo.clone(),
                    c.z.map_or("-".into(), |z| format!("{z:+.1}")),
                    c.verdict.word().to_string(),
                ]
            })
            .collect();
        s.push_str(&super::table::aligned(&head, &cells));
        if !self.contrast.is_empty() {
            s.push_str("\nthe contrast between the slow and the fast flow:\n");
            for c in &self.contrast {
                s.push_str(&format!(
                    "{}: silo {:+.3} +- {:.3}, published {}, z {:+.1}: {}\n",
                    c.quantity,
                    c.value,
                    c.se,
                    c.reference,
                    c.z,
                    c.verdict.word()
                ));
            }
        }
        for n in &self.notes {
            s.push_str(&format!("note: {n}\n"));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn detection(freq: f64, evident: bool) -> Detection {
        Detection {
            freq,
            period: 1.0 / freq,
            bin: 0,
            resolution: 0.05,
            ratio: if evident { 5.0 } else { 2.0 },
            background: 1.0,
            threshold: 3.4,
            false_alarm: 0.01,
            p_value: 0.5,
            dof: 10.0,
            cells: 100.0,
            evident,
        }
    }

    #[test]
    fn numbers_agree_within_the_combined_error_bar_only() {
        // The rule as the published value exact (spread 0): z on silo's bar.
        let exact = Rule {
            within: 2.0,
            paper_spread: 0.0,
        };
        let (z, v) = number_verdict(0.44, 0.02, 0.70, exact);
        assert!((z.unwrap() + 13.0).abs() < 1e-9);
        assert_eq!(v, Verdict::Differs);
        let (z, v) = number_verdict(0.66, 0.02, 0.70, exact);
        assert!((z.unwrap() + 2.0).abs() < 1e-9);
        assert_eq!(v, Verdict::Agrees);
        assert_eq!(number_verdict(0.6, 0.02, 0.70, exact).1, Verdict::Differs);
        assert_eq!(number_verdict(0.6, 0.1, 0.70, exact).1, Verdict::Agrees);
        // The default: the paper scatters as silo does, so z is sqrt(2)
        // smaller and 2.8 of silo's bars still agree, 2.9 do not.
        let rule = Rule::default();
        let (z, v) = number_verdict(0.644, 0.02, 0.70, rule);
        assert!((z.unwrap() + 2.8 / 2f64.sqrt()).abs() < 1e-9);
        assert_eq!(v, Verdict::Agrees);
        assert_eq!(number_verdict(0.642, 0.02, 0.70, rule).1, Verdict::Differs);
        assert_eq!(
            number_verdict(0.6, f64::NAN, 0.7, rule),
            (None, Verdict::NotEstablished)
        );
        assert_eq!(
            number_verdict(0.6, 0.0, 0.7, rule),
            (None, Verdict::NotEstablished)
        );
        assert!(Rule {
            within: 0.0,
            paper_spread: 1.0
        }
        .check()
        .is_err());
        assert!(Rule {
            within: 2.0,
            paper_spread: -1.0
        }
        .check()
        .is_err());
    }

    #[test]
    fn a_line_is_scored_the_same_way_on_both_sides() {
        let hz = Line::Hz(3.333);
        let none = Line::None;
        let line_verdict = |d: Option<&Detection>, l| line_verdict(d, l, (0.3, 9.0), &[]);
        assert_eq!(
            line_verdict(Some(&detection(3.30, true)), hz),
            Verdict::Agrees
        );
        assert_eq!(
            line_verdict(Some(&detection(3.50, true)), hz),
            Verdict::Differs
        );
        // A line on one side and none on the other differs, whichever side.
        assert_eq!(
            line_verdict(Some(&detection(3.33, false)), hz),
            Verdict::Differs
        );
        assert_eq!(line_verdict(None, hz), Verdict::Differs);
        assert_eq!(
            line_verdict(Some(&detection(1.0, true)), none),
            Verdict::Differs
        );
        assert_eq!(
            line_verdict(Some(&detection(1.0, false)), none),
            Verdict::Agrees
        );
        assert_eq!(line_verdict(None, none), Verdict::Agrees);
        // Only a frequency silo did not search is left open.
        assert_eq!(line_verdict(None, Line::Hz(0.1)), Verdict::NotEstablished);
    }

    #[test]
    fn a_non_detection_states_the_power_of_the_test() {
        let powers = [LinePower {
            freq: 3.333,
            fraction: Some(0.035),
            ratio: Some(2.2),
            phases: 10,
            level: 0.9,
        }];
        let cell = detection_cell(
            Some(&detection(3.40, false)),
            Line::Hz(3.333),
            (0.06, 9.0),
            &powers,
        );
        assert!(
            cell.contains("a line of 3.5 % of the variance at 3.333 Hz would be found"),
            "{cell}"
        );
        // A detection needs no power beside it.
        let cell = detection_cell(
            Some(&detection(3.33, true)),
            Line::Hz(3.333),
            (0.06, 9.0),
            &powers,
        );
        assert!(!cell.contains("would be found"), "{cell}");
        assert_eq!(percent(0.0018), "0.18 %");
        assert_eq!(percent(0.25), "25 %");
    }

    #[test]
    fn the_log_chi_square_variance_is_the_trigamma_function() {
        // psi'(1) = pi^2 / 6; psi'(5) = pi^2 / 6 - (1 + 1/4 + 1/9 + 1/16).
        assert!((log_chi2_variance(1) - 1.644934066848226).abs() < 1e-12);
        assert!((log_chi2_variance(5) - 0.221322955).abs() < 1e-8);
        // It is Var(ln(chi2_2K / 2K)): check against a sample of chi2_10 / 10.
        let mut state = 99u64;
        let mut uniform = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let logs: Vec<f64> = (0..40_000)
            .map(|_| {
                // chi2 with 10 dof: the sum of 5 exponentials of mean 2.
                let s: f64 = (0..5).map(|_| -2.0 * uniform().ln()).sum();
                (s / 10.0).ln()
            })
            .collect();
        let var = crate::analysis::stats::variance(&logs);
        assert!((var / log_chi2_variance(5) - 1.0).abs() < 0.03, "{var}");
    }

    #[test]
    fn the_file_is_checked_field_by_field() {
        let ok = "source: x\nfrom: 100\nruns:\n  - label: 600/min\n    rho_df_v: 0.49\n    \
                  force_fundamental: 0.122\n    speed_fundamental: none\n    regime: kinetic\n";
        let f = ReferenceFile::parse(ok).unwrap();
        assert_eq!(f.runs[0].force_fundamental, Some(Line::Hz(0.122)));
        assert_eq!(f.runs[0].speed_fundamental, Some(Line::None));
        assert_eq!(f.runs[0].regime, Some(ReferenceRegime::Kinetic));
        let bad = |text: &str, want: &str| {
            let e = ReferenceFile::parse(text).unwrap_err();
            assert!(e.contains(want), "{e:?} should name {want}");
        };
        bad("source: x\nruns:\n  - label: a\n    rho: 0.4\n", "rho");
        bad(
            "source: x\nruns:\n  - label: a\n    rho_df_v: 1.4\n",
            "rho_df_v",
        );
        bad(
            "source: x\nruns:\n  - label: a\n    speed_fundamental: -3\n",
            "speed_fundamental",
        );
        bad(
            "source: x\nruns:\n  - label: a\n    speed_fundamental: maybe\n",
            "speed_fundamental",
        );
        bad(
            "source: x\nruns:\n  - label: a\n    regime: fast\n",
            "regime",
        );
        bad("source: x\nruns:\n  - label: a\n  - label: a\n", "twice");
        bad("source: x\nruns: []\n", "runs");
        bad("runs:\n  - label: a\n", "source");
        bad("source: x\nfrom: -1\nruns:\n  - label: a\n", "from");
        let runs = "source: x\nruns:\n  - label: a\n  - label: b\n";
        bad(
            &format!("{runs}contrast:\n  slow: a\n  fast: c\n"),
            "contrast.fast",
        );
        bad(
            &format!("{runs}contrast:\n  slow: a\n  fast: a\n"),
            "same run",
        );
        bad(
            &format!("{runs}contrast:\n  slow: a\n  fast: b\n  rho_df_v_gap: 3\n"),
            "rho_df_v_gap",
        );
        bad(
            &format!("{runs}contrast:\n  slow: a\n  fast: b\n  force_line: -1\n"),
            "force_line",
        );
        bad(
            &format!("{runs}contrast:\n  slow: a\n  fast: b\n  line: 1\n"),
            "line",
        );
    }

    #[test]
    fn the_shipped_paper_reference_holds_table_2() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("inputs/paper-reference.yaml");
        let f = ReferenceFile::read(&path).unwrap();
        assert_eq!(f.from, Some(100.0));
        let table: Vec<(&str, Option<f64>, Option<f64>)> = f
            .runs
            .iter()
            .map(|r| (r.label.as_str(), r.rho_df_v, r.rho_df_dv))
            .collect();
        assert_eq!(
            table,
            [
                ("600/min", Some(0.49), Some(-0.19)),
                ("1200/min", Some(0.40), Some(-0.13)),
                ("6000/min", Some(0.70), Some(-0.09)),
            ]
        );
        assert_eq!(f.runs[0].force_fundamental, Some(Line::Hz(0.122)));
        assert_eq!(f.runs[2].speed_fundamental, Some(Line::Hz(3.333)));
        assert_eq!(f.runs[2].regime, Some(ReferenceRegime::Kinematic));
        let c = f.contrast.unwrap();
        assert_eq!((c.slow.as_str(), c.fast.as_str()), ("600/min", "6000/min"));
        assert_eq!(
            (c.rho_df_v_gap, c.force_line, c.speed_line),
            (Some(0.21), Some(0.122), Some(3.333))
        );
    }
}
