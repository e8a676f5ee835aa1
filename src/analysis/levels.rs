//! Levels of `<F>` and `<V>` at equal numbers of spheres discharged.
//!
//! A silo that discharges at R spheres a minute renews its bed at that pace:
//! what the bed remembers of its fill (the packing's locked-in forces) goes
//! as spheres leave, not as seconds pass. Comparing rates at equal times
//! sets a bed that has lost a tenth of its spheres beside one that has
//! turned over; comparing them at equal counts discharged asks whether the
//! rate changes the flow itself. The count is the log's `removed` column
//! where it has one (silo's logs: exact, also for a branch at another rate);
//! else R t / 60 from the log's rate comment, counted from t = 0 (the start
//! of discharge in a silo run), and then the log of a branch that changed
//! its rate is refused.
//!
//! Each bin of `per` spheres gives the means of the two series with an error
//! bar from the scatter of `parts` equal consecutive parts of the bin about
//! a line through them (so that the fall inside a bin is not taken for
//! noise; the parts must outlast the series' memory). Only whole bins are reported: a
//! cut last bin would hold the start of a falling stretch only.

use super::error::{AnalysisError, Result};
use super::series::Log;
use super::stats::mean;
use super::trend::batch_line;
use serde::Serialize;

/// Default spheres a bin: a sixtieth of the paper bed's 15210.
pub const DEFAULT_PER: f64 = 250.0;
/// Default parts of a bin for its error bar.
pub const DEFAULT_PARTS: usize = 10;

/// A mean with its error bar.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Level {
    pub mean: f64,
    pub se: f64,
}

/// One bin of spheres discharged.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Bin {
    /// Spheres discharged at the bin's start and end.
    pub from: f64,
    pub to: f64,
    /// The bin's times, s (first and last sample).
    pub t_from: f64,
    pub t_to: f64,
    pub samples: usize,
    pub force: Level,
    pub speed: Level,
}

/// The bins of one log.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunLevels {
    pub source: String,
    pub label: String,
    /// The log's rate comment, when it has one.
    pub rate_per_min: Option<f64>,
    /// How the spheres discharged were counted: "removed column" or "R t / 60 from t = 0".
    pub counted: &'static str,
    /// Spheres a bin, and the parts of a bin behind its error bar.
    pub per: f64,
    pub parts: usize,
    pub bins: Vec<Bin>,
}

/// How the bins are cut.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LevelSpec {
    pub per: f64,
    pub parts: usize,
}

impl Default for LevelSpec {
    fn default() -> Self {
        LevelSpec {
            per: DEFAULT_PER,
            parts: DEFAULT_PARTS,
        }
    }
}

impl LevelSpec {
    /// Refuses settings that give no bins or no error bar, naming the option.
    pub fn check(&self) -> Result<()> {
        if !(self.per.is_finite() && self.per > 0.0) {
            return Err(AnalysisError::new(format!(
                "--per must be a positive number of spheres, got {}",
                self.per
            )));
        }
        if !(3..=1000).contains(&self.parts) {
            return Err(AnalysisError::new(format!(
                "--parts must be 3 to 1000 (the error bar is their scatter about a line), got {}",
                self.parts
            )));
        }
        Ok(())
    }
}

/// Spheres discharged by time t at `rate` a minute.
pub fn discharged(t: f64, rate_per_min: f64) -> f64 {
    rate_per_min * t / 60.0
}

/// Spheres discharged by each row of a log.
enum Count<'a> {
    /// The log's `removed` column.
    Removed(&'a [f64]),
    /// R t / 60 at this rate a minute.
    Rate(f64),
}

impl Count<'_> {
    fn name(&self) -> &'static str {
        match self {
            Count::Removed(_) => "removed column",
            Count::Rate(_) => "R t / 60 from t = 0",
        }
    }
}

/// How `log` is counted: its `removed` column, else its rate; an error
/// when it has neither, when the column falls or stays at 0, or for a
/// branch that changed its rate (no column, so R t / 60 would be wrong
/// before the branch).
fn count_of(log: &Log) -> Result<Count<'_>> {
    if let Some(r) = &log.removed {
        if let Some(k) = r.windows(2).position(|w| w[1] < w[0]) {
            return Err(AnalysisError::new(format!(
                "{}:{}: column `removed` falls ({} after {}): not a count of spheres discharged",
                log.source,
                log.line[k + 1],
                r[k + 1],
                r[k]
            )));
        }
        if r.last().is_some_and(|&c| c == 0.0) {
            return Err(AnalysisError::new(format!(
                "{}: column `removed` stays at 0: nothing was discharged",
                log.source
            )));
        }
        return Ok(Count::Removed(r));
    }
    let rate = log.rate_per_min.ok_or_else(|| {
        AnalysisError::new(format!(
            "{}: no `removed` column and no rate comment (# rate_per_min=...), so the spheres discharged are unknown",
            log.source
        ))
    })?;
    // A branch that changed its rate (`silo run --set`) discharged at
    // another rate before its branch point.
    if log.header.branch_sets("discharge.rate_per_min") {
        return Err(AnalysisError::new(format!(
            "{}: a branch at another rate without a `removed` column: its spheres discharged are not R t / 60 from t = 0",
            log.source
        )));
    }
    Ok(Count::Rate(rate))
}

/// The whole bins of `log`; an error when its count of spheres discharged
/// is unknown (see [`count_of`]).
pub fn levels(log: &Log, spec: &LevelSpec) -> Result<RunLevels> {
    spec.check()?;
    let count = count_of(log)?;
    let n = log.t.len();
    let mut bins = Vec::new();
    let mut start = 0;
    // Half a sample's tolerance at the ends: a log to 200 s at 1 ms holds
    // the bin ending at exactly 2000 spheres.
    let step = if n > 1 {
        (log.t[n - 1] - log.t[0]) / (n - 1) as f64
    } else {
        0.0
    };
    let mut b = 0usize;
    while start < n {
        let (lo, hi) = (b as f64 * spec.per, (b + 1) as f64 * spec.per);
        // The bin's rows run from `start` to `end`; `whole` when the log
        // holds its start (a log cut inside a bin leaves that bin out).
        let (end, whole) = match count {
            Count::Rate(rate) => {
                let t_hi = hi * 60.0 / rate;
                if t_hi > log.t[n - 1] + 0.5 * step {
                    break;
                }
                let end = start + log.t[start..].partition_point(|&t| t < t_hi - 0.5 * step);
                (end, log.t[start] <= lo * 60.0 / rate + 0.5 * step)
            }
            Count::Removed(r) => {
                if r[n - 1] < hi {
                    break;
                }
                let end = start + r[start..].partition_point(|&c| c < hi);
                // A log that starts at count lo started somewhere inside
                // it, unless nothing had left yet.
                (end, r[0] < lo || r[0] == 0.0)
            }
        };
        if whole && end - start >= spec.parts {
            let k = end - start;
            let level = |x: &[f64]| {
                // The parts' scatter about a line through them: a fall
                // inside the bin is not noise.
                let line = batch_line(&x[start..end], spec.parts);
                Level {
                    mean: mean(&x[start..end]),
                    se: line.map_or(f64::NAN, |l| {
                        (l.residual_variance() / spec.parts as f64).sqrt()
                    }),
                }
            };
            bins.push(Bin {
                from: lo,
                to: hi,
                t_from: log.t[start],
                t_to: log.t[end - 1],
                samples: k,
                force: level(&log.force),
                speed: level(&log.speed),
            });
        }
        start = end;
        b += 1;
    }
    Ok(RunLevels {
        source: log.source.clone(),
        label: log.label.clone(),
        rate_per_min: log.rate_per_min,
        counted: count.name(),
        per: spec.per,
        parts: spec.parts,
        bins,
    })
}

/// Spheres discharged by each row of `log`, as [`levels`] counts them; the
/// same error where it cannot.
pub fn discharged_rows(log: &Log) -> Result<Vec<f64>> {
    Ok(match count_of(log)? {
        Count::Removed(r) => r.to_vec(),
        Count::Rate(rate) => log.t.iter().map(|&t| discharged(t, rate)).collect(),
    })
}

/// Which level of a bin a block of the table shows.
type Pick = fn(&Bin) -> Level;

/// The `levels` table: a row per bin of spheres discharged (from the
/// lowest bin of any run to the highest), a column per run (mean +- se and
/// the bin's times), `<F>` then `<V>`.
pub fn levels_table(runs: &[RunLevels]) -> String {
    // Bins start at a multiple of the bin size, so rows are those multiples
    // (a branch's first bins are far from 0).
    let first = runs
        .iter()
        .filter_map(|r| r.bins.first())
        .map(|b| b.from)
        .fold(f64::INFINITY, f64::min);
    let last = runs
        .iter()
        .filter_map(|r| r.bins.last())
        .map(|b| b.from)
        .fold(f64::NEG_INFINITY, f64::max);
    let per = runs.first().map_or(DEFAULT_PER, |r| r.per);
    let starts: Vec<f64> = if first <= last {
        let rows = ((last - first) / per).round() as usize + 1;
        (0..rows).map(|j| first + j as f64 * per).collect()
    } else {
        Vec::new()
    };
    let mut s = String::new();
    let blocks: [(&str, Pick, usize); 2] =
        [("<F> (m g)", |b| b.force, 3), ("<V> (m/s)", |b| b.speed, 6)];
    for (name, pick, digits) in blocks {
        let cell = |r: &RunLevels, from: f64| match r
            .bins
            .iter()
            .find(|b| (b.from - from).abs() < 0.5 * per)
        {
            Some(b) => {
                let l = pick(b);
                format!(
                    "{:.*} +- {:.*} ({:.1}-{:.1} s)",
                    digits, l.mean, digits, l.se, b.t_from, b.t_to
                )
            }
            None => "-".to_string(),
        };
        let cells: Vec<Vec<String>> = starts
            .iter()
            .map(|&from| runs.iter().map(|r| cell(r, from)).collect())
            .collect();
        let width = cells
            .iter()
            .flatten()
            .map(String::len)
            .chain(runs.iter().map(|r| r.label.len()))
            .max()
            .unwrap_or(10);
        s.push_str(&format!("{name:<16}"));
        for r in runs {
            s.push_str(&format!("  {:>width$}", r.label));
        }
        s.push('\n');
        for (from, row) in starts.iter().zip(&cells) {
            let head = format!("{:.0}-{:.0}", from, from + per);
            s.push_str(&format!("{head:<16}"));
            for c in row {
                s.push_str(&format!("  {c:>width$}"));
            }
            s.push('\n');
        }
        s.push('\n');
    }
    if let Some(r) = runs.first() {
        let counted: Vec<String> = runs
            .iter()
            .map(|r| format!("{}: {}", r.label, r.counted))
            .collect();
        s.push_str(&format!(
            "bins of {:.0} spheres discharged ({}; whole bins only); +- from the scatter of {} equal parts of a bin about a line\n",
            r.per,
            counted.join(", "),
            r.parts
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::series::parse_log;

    fn log_of(rate: Option<f64>, t_end: f64, dt: f64, f: impl Fn(f64) -> f64) -> Log {
        let mut text = String::from("# silo test\n");
        if let Some(r) = rate {
            text.push_str(&format!("# rate_per_min={r}\n"));
        }
        text.push_str("t,mean_force,mean_speed\n");
        let n = (t_end / dt).round() as usize;
        for k in 0..=n {
            let t = k as f64 * dt;
            text.push_str(&format!("{t},{},{}\n", f(t), 1e-3 + f(t) * 1e-5));
        }
        parse_log(&text, "built").unwrap()
    }

    #[test]
    fn a_fall_set_by_the_count_is_one_curve_at_every_rate() {
        // <F> = 40 + 80 exp(-n / 500) with n = R t / 60: the same bins at
        // 600 and 6000 a minute, though one run is ten times the other.
        let fall = |rate: f64| move |t: f64| 40.0 + 80.0 * (-discharged(t, rate) / 500.0).exp();
        let spec = LevelSpec::default();
        let slow = levels(&log_of(Some(600.0), 200.0, 1e-3, fall(600.0)), &spec).unwrap();
        let fast = levels(&log_of(Some(6000.0), 20.0, 1e-4, fall(6000.0)), &spec).unwrap();
        assert_eq!(slow.bins.len(), 8);
        assert_eq!(fast.bins.len(), 8);
        for (a, b) in slow.bins.iter().zip(&fast.bins) {
            assert_eq!((a.from, a.to), (b.from, b.to));
            assert!((a.force.mean - b.force.mean).abs() < 1e-3, "{a:?} {b:?}");
        }
        // The first bin spans 0-25 s at 600/min, 0-2.5 s at 6000/min.
        assert!(
            (slow.bins[0].t_to - 25.0).abs() < 2e-3,
            "{:?}",
            slow.bins[0]
        );
        assert!((fast.bins[0].t_to - 2.5).abs() < 2e-4, "{:?}", fast.bins[0]);
        // The bin mean is the integral of the fall over the bin.
        let exact = 40.0 + 80.0 * 500.0 / 250.0 * (1.0 - (-0.5f64).exp());
        assert!((slow.bins[0].force.mean - exact).abs() < 0.01);
        // No noise: the parts lie near a line, and the error bar holds only
        // the fall's curvature, a fraction of the fall (31 over the bin).
        assert!(slow.bins[0].force.se < 1.0, "{:?}", slow.bins[0]);
        let table = levels_table(&[slow, fast]);
        assert!(
            table.contains("0-250") && table.contains("1750-2000"),
            "{table}"
        );
    }

    #[test]
    fn a_cut_last_bin_is_left_out() {
        let l = log_of(Some(600.0), 30.0, 1e-2, |_| 1.0);
        let r = levels(&l, &LevelSpec::default()).unwrap();
        // 300 spheres by 30 s: one whole bin of 250.
        assert_eq!(r.bins.len(), 1);
        assert_eq!(r.bins[0].force, Level { mean: 1.0, se: 0.0 });
        // A log cut at 26 s starts inside the second bin (25-50 s): it is
        // left out, the third is whole.
        let mut text = String::from("# rate_per_min=600\nt,mean_force,mean_speed\n");
        for k in 2600..=8000 {
            text.push_str(&format!("{},1,1\n", k as f64 * 1e-2));
        }
        let cut = levels(&parse_log(&text, "cut").unwrap(), &LevelSpec::default()).unwrap();
        assert_eq!(cut.bins.len(), 1, "{cut:?}");
        assert_eq!((cut.bins[0].from, cut.bins[0].t_from), (500.0, 50.0));
        // Its table row is the count of that bin, not its place in the run.
        let table = levels_table(&[cut]);
        assert!(
            table.contains("\n500-750 ") && !table.contains("\n0-250 "),
            "{table}"
        );
    }

    /// A silo-like log: `<F>` = f(t), the `removed` column `removed(t)`.
    fn counted_log(head: &str, t0: f64, t_end: f64, removed: impl Fn(f64) -> f64) -> Log {
        let mut text = format!("{head}t,mean_force,mean_speed,removed\n");
        let n = ((t_end - t0) / 1e-2).round() as usize;
        for k in 0..=n {
            let t = t0 + k as f64 * 1e-2;
            text.push_str(&format!("{t},{},1e-3,{}\n", 100.0 - t, removed(t)));
        }
        parse_log(&text, "counted").unwrap()
    }

    #[test]
    fn the_removed_column_counts_as_the_rate_does_and_carries_a_branch() {
        // A removal every 0.1 s from t = 0.1 s at 600/min: the column and
        // R t / 60 cut the same bins, to a sample at each edge.
        let spec = LevelSpec::default();
        let by_column = levels(
            &counted_log("# rate_per_min=600\n", 0.0, 80.0, |t| {
                (t * 10.0 + 1e-9).floor()
            }),
            &spec,
        )
        .unwrap();
        let by_rate = levels(&log_of(Some(600.0), 80.0, 1e-2, |t| 100.0 - t), &spec).unwrap();
        assert_eq!(by_column.counted, "removed column");
        assert_eq!(by_rate.counted, "R t / 60 from t = 0");
        assert_eq!(by_column.bins.len(), 3);
        assert_eq!(by_column.bins.len(), by_rate.bins.len());
        for (a, b) in by_column.bins.iter().zip(&by_rate.bins) {
            assert_eq!((a.from, a.to), (b.from, b.to));
            assert!((a.t_from - b.t_from).abs() <= 1.01e-2, "{a:?} {b:?}");
            assert!((a.force.mean - b.force.mean).abs() < 2e-2, "{a:?} {b:?}");
        }
        // A branch at 1200/min from t = 26 s, 260 out, to 65 s (1040 out):
        // its count goes on from the parent's, so the bin it starts in
        // (250-500) is left out, 500-750 begins where the 500th sphere
        // left (38 s) and 750-1000 ends before the 1000th (63 s).
        let branch = counted_log(
            "# rate_per_min=1200\n# branch of ck.h5 at t = 26 s: --set discharge.rate_per_min=1200\n",
            26.0,
            65.0,
            |t| 260.0 + ((t - 26.0) * 20.0 + 1e-9).floor(),
        );
        let r = levels(&branch, &spec).unwrap();
        assert_eq!(r.bins.len(), 2, "{r:?}");
        assert_eq!(r.bins[0].from, 500.0);
        assert!((r.bins[0].t_from - 38.0).abs() < 1e-6, "{:?}", r.bins[0]);
        assert!((r.bins[1].t_to - 62.99).abs() < 1e-6, "{:?}", r.bins[1]);
        // The table's rows are the counts, not the bins' places in a run.
        let table = levels_table(&[r, by_column]);
        assert!(
            table.contains("\n0-250 ") && table.contains("\n500-750 "),
            "{table}"
        );
        assert!(table.contains("1200/min: removed column"), "{table}");
        // A column that falls is no count.
        let e = levels(
            &counted_log("", 0.0, 1.0, |t| if t > 0.5 { 0.0 } else { 5.0 }),
            &spec,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("counted:") && e.contains("`removed` falls"),
            "{e}"
        );
        // A column that is not a count is dropped, not the log: the rate
        // counts instead.
        let mut text = String::from("# rate_per_min=600\nt,mean_force,mean_speed,removed\n");
        for k in 0..=3000 {
            let r = if k == 7 {
                "n/a".to_string()
            } else {
                (k / 10).to_string()
            };
            text.push_str(&format!("{},1,1,{r}\n", k as f64 * 1e-2));
        }
        let l = parse_log(&text, "odd").unwrap();
        assert!(l.removed.is_none());
        assert_eq!(levels(&l, &spec).unwrap().counted, "R t / 60 from t = 0");
        let e = levels(&counted_log("", 0.0, 1.0, |_| 0.0), &spec)
            .unwrap_err()
            .to_string();
        assert!(e.contains("stays at 0"), "{e}");
    }

    #[test]
    fn a_log_without_a_rate_or_bad_options_are_refused_by_name() {
        let l = log_of(None, 10.0, 1e-2, |_| 1.0);
        let e = levels(&l, &LevelSpec::default()).unwrap_err().to_string();
        assert!(e.contains("built") && e.contains("rate"), "{e}");
        let text = "# rate_per_min=600\n# branch of ck.h5 at t = 100 s: --set discharge.rate_per_min=600\nt,mean_force,mean_speed\n100,1,1\n101,1,1\n";
        let e = levels(&parse_log(text, "b").unwrap(), &LevelSpec::default()).unwrap_err();
        assert!(e.to_string().contains("another rate"), "{e}");
        let l = log_of(Some(600.0), 10.0, 1e-2, |_| 1.0);
        for (spec, name) in [
            (LevelSpec { per: 0.0, parts: 5 }, "--per"),
            (
                LevelSpec {
                    per: f64::NAN,
                    parts: 5,
                },
                "--per",
            ),
            (
                LevelSpec {
                    per: 10.0,
                    parts: 1,
                },
                "--parts",
            ),
        ] {
            let e = levels(&l, &spec).unwrap_err().to_string();
            assert!(e.contains(name), "{e}");
        }
    }
}
