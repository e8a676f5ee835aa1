//! The sensitivity map: how Table 2 and the fundamentals move with the
//! sampling, the kind of sample and the difference scheme
//! (`silo-tools sensitivity`).
//!
//! The paper states none of the three, and each moves its numbers by more
//! than their error bars (docs/reproduction.md). The map runs the declared
//! pipeline's comparison once per variant, everything else held: each
//! sample interval of a list, as point samples and as block means, by each
//! difference scheme; and scores every variant by the pipeline's own rule.
//! It then says which published values any one variant reproduces together,
//! so that "agrees at some sampling" cannot pass for a reproduction: the
//! declared pipeline's verdicts are the result, the map is sensitivity.

use super::error::Result;
use super::pipeline::{Pipeline, Sampling};
use super::reference::{Comparison, ReferenceFile, Verdict};
use super::report::analyse;
use super::series::{Difference, Log};
use rayon::prelude::*;
use serde::Serialize;

/// The default intervals, s: the log's 1 ms to 0.3 s, which brackets the
/// 0.15 s where 3.333 Hz is the Nyquist frequency.
pub const DEFAULT_INTERVALS: [f64; 10] =
    [0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3];

/// One way to sample and difference the series.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Variant {
    pub sampling: Sampling,
    pub interval: f64,
    pub difference: Difference,
}

impl Variant {
    /// Short name: "points 0.001 s central".
    pub fn name(&self) -> String {
        format!(
            "{} {} s {}",
            match self.sampling {
                Sampling::Points => "points",
                Sampling::Means => "means",
            },
            self.interval,
            difference_word(self.difference)
        )
    }
}

/// The scheme's word, as the command line spells it.
pub fn difference_word(d: Difference) -> &'static str {
    match d {
        Difference::Central => "central",
        Difference::Forward => "forward",
        Difference::Backward => "backward",
    }
}

/// One published value under one variant.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Item {
    /// "rho(dF/dt, V) 600/min", "<F> line 600/min".
    pub name: String,
    /// silo's value and standard error (numbers; NaN for lines).
    pub value: f64,
    pub se: f64,
    pub z: Option<f64>,
    pub verdict: Verdict,
    /// silo's cell as `compare --reference` prints it.
    pub silo: String,
}

/// One variant's comparison.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VariantRow {
    pub variant: Variant,
    /// Whether this is the declared pipeline.
    pub declared: bool,
    pub items: Vec<Item>,
    /// Why a run could not be analysed this way (a window too short for
    /// the interval), if so.
    pub skipped: Vec<String>,
}

impl VariantRow {
    /// The items it reproduces.
    pub fn agreeing(&self) -> Vec<&str> {
        self.items
            .iter()
            .filter(|i| i.verdict == Verdict::Agrees)
            .map(|i| i.name.as_str())
            .collect()
    }
}

/// The whole map.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sensitivity {
    /// The declared pipeline the variants depart from.
    pub pipeline: String,
    /// Variants tried (the declared one among them).
    pub variants: usize,
    /// The published values scored: the correlations and the lines given
    /// in Hz.
    pub items: Vec<String>,
    pub rows: Vec<VariantRow>,
    /// The largest sets of items that one variant reproduces together
    /// (none contained in another), with the variants that do.
    pub reachable: Vec<Reachable>,
    /// Whether some variant reproduces every item.
    pub all_at_once: bool,
}

/// A set of items reproduced together.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Reachable {
    pub items: Vec<String>,
    pub variants: Vec<String>,
}

/// Every variant of `intervals` x {points, means} x the three schemes (means
/// at the log's own spacing are its points and are left out).
pub fn variants(intervals: &[f64], log_spacing: f64) -> Vec<Variant> {
    let mut v = Vec::new();
    for sampling in [Sampling::Points, Sampling::Means] {
        for &interval in intervals {
            if sampling == Sampling::Means && (interval - log_spacing).abs() <= 1e-6 * log_spacing {
                continue;
            }
            for difference in [
                Difference::Central,
                Difference::Forward,
                Difference::Backward,
            ] {
                v.push(Variant {
                    sampling,
                    interval,
                    difference,
                });
            }
        }
    }
    v
}

/// Whether a comparison row is one of the map's items, and its name.
fn item_name(c: &Comparison) -> Option<String> {
    let what = match c.quantity {
        "rho(dF/dt, V)" | "rho(dF/dt, dV/dt)" => c.quantity.to_string(),
        "smoothed f* <F> (Hz)" if c.reference.ends_with("Hz") => "<F> line".to_string(),
        "smoothed f* <V> (Hz)" if c.reference.ends_with("Hz") => "<V> line".to_string(),
        _ => return None,
    };
    Some(format!("{what} {}", c.run))
}

/// Runs the map over `logs` against `reference`.
pub fn sensitivity(
    logs: &[Log],
    pipeline: &Pipeline,
    reference: &ReferenceFile,
    intervals: &[f64],
) -> Result<Sensitivity> {
    let spacing = logs
        .iter()
        .filter_map(super::pipeline::log_spacing)
        .fold(f64::INFINITY, f64::min);
    let mut all = variants(intervals, spacing);
    let declared = Variant {
        sampling: pipeline.sampling,
        interval: pipeline.interval,
        difference: pipeline.difference,
    };
    if !all.contains(&declared) {
        all.insert(0, declared);
    }
    let rule = pipeline.rule();
    let rows: Vec<VariantRow> = all
        .par_iter()
        .map(|&variant| -> Result<VariantRow> {
            let p = Pipeline {
                sampling: variant.sampling,
                interval: variant.interval,
                difference: variant.difference,
                ..pipeline.clone()
            };
            let mut reports = Vec::new();
            let mut skipped = Vec::new();
            for log in logs {
                match analyse(log, &p.apply_to_log(Default::default(), log)) {
                    Ok(a) => reports.push(a.report),
                    Err(e) => skipped.push(e.to_string()),
                }
            }
            let items = if reports.is_empty() {
                Vec::new()
            } else {
                match reference.compare(&reports, rule) {
                    Ok(r) => r
                        .rows
                        .iter()
                        .filter_map(|c| {
                            let name = item_name(c)?;
                            let (value, se) = c.estimate.unwrap_or((f64::NAN, f64::NAN));
                            Some(Item {
                                name,
                                value,
                                se,
                                z: c.z,
                                verdict: c.verdict,
                                silo: c.silo.clone(),
                            })
                        })
                        .collect(),
                    Err(e) => {
                        skipped.push(e.to_string());
                        Vec::new()
                    }
                }
            };
            Ok(VariantRow {
                variant,
                declared: variant == declared,
                items,
                skipped,
            })
        })
        .collect::<Result<_>>()?;
    let mut items: Vec<String> = Vec::new();
    for r in &rows {
        for i in &r.items {
            if !items.contains(&i.name) {
                items.push(i.name.clone());
            }
        }
    }
    let reachable = reachable_sets(&rows);
    let all_at_once = rows
        .iter()
        .any(|r| !items.is_empty() && items.iter().all(|i| r.agreeing().contains(&i.as_str())));
    Ok(Sensitivity {
        pipeline: pipeline.describe(),
        variants: rows.len(),
        items,
        rows,
        reachable,
        all_at_once,
    })
}

/// The maximal sets of agreeing items (no set inside another), largest
/// first, each with the variants that reach it.
pub fn reachable_sets(rows: &[VariantRow]) -> Vec<Reachable> {
    let mut sets: Vec<Reachable> = Vec::new();
    for r in rows {
        let items: Vec<String> = r.agreeing().iter().map(|s| s.to_string()).collect();
        if items.is_empty() {
            continue;
        }
        match sets.iter_mut().find(|s| s.items == items) {
            Some(s) => s.variants.push(r.variant.name()),
            None => sets.push(Reachable {
                items,
                variants: vec![r.variant.name()],
            }),
        }
    }
    let inside = |a: &Reachable, b: &Reachable| {
        a.items.len() < b.items.len() && a.items.iter().all(|i| b.items.contains(i))
    };
    let mut maximal: Vec<Reachable> = sets
        .iter()
        .filter(|a| !sets.iter().any(|b| inside(a, b)))
        .cloned()
        .collect();
    maximal.sort_by_key(|s| std::cmp::Reverse(s.items.len()));
    maximal
}

impl Sensitivity {
    /// The table: a line a variant, a column an item (value, z, verdict
    /// mark), then the reachable sets.
    pub fn to_table(&self) -> String {
        let mut s = format!(
            "sensitivity of {} published values to the sampling, the kind of sample and the difference: {} variants of the declared pipeline\n{}\n\
             each cell: silo's value (z on the combined error) and + for agrees, - for differs, ? for not established; * marks the declared pipeline\n\n",
            self.items.len(),
            self.variants,
            self.pipeline
        );
        let head: Vec<String> = std::iter::once("variant".to_string())
            .chain(self.items.iter().cloned())
            .collect();
        let mut cells: Vec<Vec<String>> = Vec::new();
        for r in &self.rows {
            let mut c = vec![format!(
                "{}{}",
                if r.declared { "* " } else { "  " },
                r.variant.name()
            )];
            for name in &self.items {
                c.push(match r.items.iter().find(|i| &i.name == name) {
                    None => "n/a".into(),
                    Some(i) => {
                        let mark = match i.verdict {
                            Verdict::Agrees => "+",
                            Verdict::Differs => "-",
                            Verdict::NotEstablished => "?",
                        };
                        match i.z {
                            Some(z) => format!("{:+.3} ({z:+.1}) {mark}", i.value),
                            None if i.silo.starts_with("evident") => format!("line {mark}"),
                            None if i.silo.starts_with("not searched") => {
                                format!("beyond band {mark}")
                            }
                            None => format!("none {mark}"),
                        }
                    }
                });
            }
            cells.push(c);
        }
        s.push_str(&super::table::aligned(&head, &cells));
        for r in &self.rows {
            for k in &r.skipped {
                s.push_str(&format!("note: {}: {k}\n", r.variant.name()));
            }
        }
        s.push_str(&format!(
            "\n{}\nthe largest sets one variant reproduces together:\n",
            if self.all_at_once {
                "some variant reproduces every published value at once"
            } else {
                "no single variant reproduces every published value at once"
            }
        ));
        for set in &self.reachable {
            s.push_str(&format!(
                "  {} of {}: {}  <- {}\n",
                set.items.len(),
                self.items.len(),
                set.items.join(", "),
                set.variants.join("; ")
            ));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(name: &str, agrees: &[&str], all: &[&str]) -> VariantRow {
        VariantRow {
            variant: Variant {
                sampling: Sampling::Points,
                interval: name.parse().unwrap(),
                difference: Difference::Central,
            },
            declared: false,
            items: all
                .iter()
                .map(|i| Item {
                    name: i.to_string(),
                    value: 0.0,
                    se: 0.1,
                    z: Some(0.0),
                    verdict: if agrees.contains(i) {
                        Verdict::Agrees
                    } else {
                        Verdict::Differs
                    },
                    silo: String::new(),
                })
                .collect(),
            skipped: Vec::new(),
        }
    }

    #[test]
    fn the_reachable_sets_are_the_maximal_ones() {
        let all = ["a", "b", "c", "d"];
        let rows = [
            row("0.001", &["a"], &all),
            row("0.002", &["a", "b"], &all),
            row("0.005", &["c"], &all),
            row("0.01", &["a", "b"], &all),
            row("0.02", &[], &all),
        ];
        let sets = reachable_sets(&rows);
        assert_eq!(sets.len(), 2, "{sets:?}");
        assert_eq!(sets[0].items, ["a", "b"]);
        assert_eq!(
            sets[0].variants,
            ["points 0.002 s central", "points 0.01 s central"]
        );
        assert_eq!(sets[1].items, ["c"]);
    }

    #[test]
    fn the_variants_leave_out_means_of_one_sample() {
        let v = variants(&[0.001, 0.1], 0.001);
        // points at both intervals, means at 0.1 s only; three schemes each.
        assert_eq!(v.len(), 9);
        assert!(!v
            .iter()
            .any(|v| v.sampling == Sampling::Means && v.interval == 0.001));
    }
}
