//! Published values beside a run's: `silo-tools compare --reference FILE`.
//!
//! A reproduction is a comparison of one realisation of a chaotic flow with
//! another, so "differs" has to mean "further than the run's own error bar
//! says another run of the same length would be". This module reads the
//! published numbers (a YAML file, one entry per run label) and gives each a
//! verdict against the run's estimate:
//!
//! - a number (a correlation, a level): *agrees* when it lies within
//!   `within` standard errors of silo's value (2 by default, about 95 % for a
//!   normal error), *differs* beyond that;
//! - a fundamental given in Hz: *agrees* when silo's smoothed test finds an
//!   evident line there (within the estimate's resolution), *differs* when the
//!   line it finds is elsewhere, and *not established* when it finds none: a
//!   test that does not pass is no proof that the line is absent;
//! - a fundamental given as `none`: *agrees* when silo's test finds none,
//!   *differs* when it finds one;
//! - a regime: *agrees* or *differs*; silo's `indeterminate` is *not
//!   established*.
//!
//! A reference may state the window its values hold for (`from`, s); a run
//! whose window starts earlier is compared all the same, with a note, since
//! a transient against a stationary value is a comparison of unlike things.

use super::error::{AnalysisError, Result};
use super::multitaper::Detection;
use super::regime::Regime;
use super::report::SpectraReport;
use super::uncertainty::Estimate;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Default of `--agree-within`: standard errors.
pub const DEFAULT_WITHIN: f64 = 2.0;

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
    /// (silo - reference) / standard error, for numbers.
    pub z: Option<f64>,
    pub verdict: Verdict,
}

/// Every comparison of a reference file with a set of runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReferenceReport {
    /// The file's `source`.
    pub source: String,
    /// Standard errors within which a number agrees.
    pub within: f64,
    /// The file's `from`, s.
    pub reference_from: Option<f64>,
    pub rows: Vec<Comparison>,
    /// Runs compared over a window that starts before `reference_from`, and
    /// reference labels that match no run.
    pub notes: Vec<String>,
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
        Ok(())
    }

    /// Compares every value with the run of the same label.
    pub fn compare(&self, reports: &[SpectraReport], within: f64) -> Result<ReferenceReport> {
        check_within(within)?;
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
                rows.extend(compare_run(entry, r, &name, within));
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
        Ok(ReferenceReport {
            source: self.source.clone(),
            within,
            reference_from: self.from,
            rows,
            notes,
        })
    }
}

/// Checks `--agree-within` (before a long analysis, not after it).
pub fn check_within(within: f64) -> Result<()> {
    if within.is_finite() && within > 0.0 {
        Ok(())
    } else {
        Err(AnalysisError::new(format!(
            "--agree-within must be > 0 standard errors, got {within}"
        )))
    }
}

/// The rows of one run (`name` in the output) against its entry.
fn compare_run(
    entry: &ReferenceRun,
    r: &SpectraReport,
    name: &str,
    within: f64,
) -> Vec<Comparison> {
    let u = &r.uncertainty;
    let mut rows = Vec::new();
    let mut number = |quantity, reference: Option<f64>, e: &Estimate, silo: String| {
        if let Some(x) = reference {
            let (z, verdict) = number_verdict(e.value, e.se, x, within);
            rows.push(Comparison {
                run: name.to_string(),
                quantity,
                reference: format!("{x}"),
                silo,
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
    for (quantity, line, d) in [
        (
            "smoothed f* <F> (Hz)",
            entry.force_fundamental,
            &r.force_detection,
        ),
        (
            "smoothed f* <V> (Hz)",
            entry.speed_fundamental,
            &r.speed_detection,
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
                silo: detection_cell(d.as_ref(), line, r.search_band),
                z: None,
                verdict: line_verdict(d.as_ref(), line, r.search_band),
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
            z: None,
            verdict: if got == expected {
                Verdict::Agrees
            } else if got == Regime::Indeterminate {
                Verdict::NotEstablished
            } else {
                Verdict::Differs
            },
        });
    }
    rows
}

/// A number against an estimate with standard error `se`: z and verdict.
pub fn number_verdict(value: f64, se: f64, reference: f64, within: f64) -> (Option<f64>, Verdict) {
    if !(se.is_finite() && se > 0.0 && value.is_finite()) {
        return (None, Verdict::NotEstablished);
    }
    let z = (value - reference) / se;
    let verdict = if z.abs() <= within {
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
/// `d` is `None` when the band held no candidate).
pub fn line_verdict(d: Option<&Detection>, line: Line, band: (f64, f64)) -> Verdict {
    if outside(line, band) {
        return Verdict::NotEstablished;
    }
    match (line, d) {
        (Line::None, Some(d)) if d.evident => Verdict::Differs,
        (Line::None, _) => Verdict::Agrees,
        (Line::Hz(f), Some(d)) if d.evident => {
            if (d.freq - f).abs() <= d.resolution {
                Verdict::Agrees
            } else {
                Verdict::Differs
            }
        }
        (Line::Hz(_), _) => Verdict::NotEstablished,
    }
}

fn detection_cell(d: Option<&Detection>, line: Line, band: (f64, f64)) -> String {
    if outside(line, band) {
        return format!(
            "not searched: the band was {:.3}-{:.3} Hz (--fmin, --fmax, a longer window)",
            band.0, band.1
        );
    }
    match d {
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
    }
}

impl ReferenceReport {
    /// The table printed under the `compare` table.
    pub fn to_table(&self) -> String {
        let mut s = format!(
            "\nagainst {} (agrees: within {} standard errors of silo's value)\n",
            self.source, self.within
        );
        let head = ["run", "quantity", "reference", "silo", "z", "verdict"];
        let cells: Vec<[String; 6]> = self
            .rows
            .iter()
            .map(|c| {
                [
                    c.run.clone(),
                    c.quantity.to_string(),
                    c.reference.clone(),
                    c.silo.clone(),
                    c.z.map_or("-".into(), |z| format!("{z:+.1}")),
                    c.verdict.word().to_string(),
                ]
            })
            .collect();
        let width: Vec<usize> = (0..6)
            .map(|k| {
                cells
                    .iter()
                    .map(|c| c[k].len())
                    .chain([head[k].len()])
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        let line = |c: &[&str]| {
            let mut l = String::new();
            for (k, x) in c.iter().enumerate() {
                l.push_str(&format!("{x:<w$}  ", w = width[k]));
            }
            l.trim_end().to_string() + "\n"
        };
        s.push_str(&line(&head));
        for c in &cells {
            s.push_str(&line(&c.iter().map(String::as_str).collect::<Vec<_>>()));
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
    fn numbers_agree_within_the_error_bar_only() {
        let (z, v) = number_verdict(0.44, 0.02, 0.70, 2.0);
        assert!((z.unwrap() + 13.0).abs() < 1e-9);
        assert_eq!(v, Verdict::Differs);
        let (z, v) = number_verdict(0.66, 0.02, 0.70, 2.0);
        assert!((z.unwrap() + 2.0).abs() < 1e-9);
        assert_eq!(v, Verdict::Agrees);
        assert_eq!(number_verdict(0.6, 0.02, 0.70, 2.0).1, Verdict::Differs);
        assert_eq!(number_verdict(0.6, 0.1, 0.70, 2.0).1, Verdict::Agrees);
        assert_eq!(
            number_verdict(0.6, f64::NAN, 0.7, 2.0),
            (None, Verdict::NotEstablished)
        );
        assert_eq!(
            number_verdict(0.6, 0.0, 0.7, 2.0),
            (None, Verdict::NotEstablished)
        );
    }

    #[test]
    fn a_line_agrees_only_where_the_test_passes_near_it() {
        let hz = Line::Hz(3.333);
        let none = Line::None;
        let line_verdict = |d: Option<&Detection>, l| line_verdict(d, l, (0.3, 9.0));
        assert_eq!(
            line_verdict(Some(&detection(3.30, true)), hz),
            Verdict::Agrees
        );
        assert_eq!(
            line_verdict(Some(&detection(3.50, true)), hz),
            Verdict::Differs
        );
        assert_eq!(
            line_verdict(Some(&detection(3.33, false)), hz),
            Verdict::NotEstablished
        );
        assert_eq!(line_verdict(None, hz), Verdict::NotEstablished);
        assert_eq!(
            line_verdict(Some(&detection(1.0, false)), none),
            Verdict::Agrees
        );
        assert_eq!(line_verdict(None, none), Verdict::Agrees);
        assert_eq!(
            line_verdict(Some(&detection(1.0, true)), none),
            Verdict::Differs
        );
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
    }
}
