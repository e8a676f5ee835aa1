//! Impulse events: sudden rises of `<F>`, like t1 = 72.4 s and t2 = 82.6 s of the
//! paper's Fig. 2A, each with its size and the lag to the nearest `<V>` peak.
//!
//! Definitions (docs/analysis.md repeats them):
//! - z_k = (dF/dt_k - mean) / std over the window (central differences, or
//!   the scheme of `EventSpec::difference`);
//! - samples with z_k > `threshold` are candidates; candidates closer than
//!   `dead_time` to the previous one belong to the same event;
//! - the event time is that of the largest dF/dt in the event;
//! - the rise runs from the last sample before the event where dF/dt <= 0 to
//!   the first sample after it where dF/dt <= 0; size = `<F>`(end) - `<F>`(start);
//! - `<V>` peaks are the maxima of the runs where `<V>` > mean + std of `<V>`; the lag
//!   is t(V peak) - t(event) for the nearest such peak (negative: V first, the
//!   paper's "pre-increase of velocity").

use super::error::{AnalysisError, Result};
use super::series::{Difference, Series};
use super::stats::{mean, sample_std_dev, std_dev};
use serde::Serialize;

/// Event detection parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventSpec {
    /// Threshold on `d<F>/dt` in standard deviations above its mean. Default 5:
    /// Gaussian noise exceeds it with probability 2.9e-7 per sample, so a
    /// 200 000-sample log of pure noise yields an event only 6 % of the time
    /// (at 4 it would yield about six).
    pub threshold: f64,
    /// Exceedances closer than this, s, are one event. Default 0.5 s, well
    /// below the paper's 10 s between t1 and t2, above one collision cascade.
    pub dead_time: f64,
    /// How d<F>/dt is taken (the event's time is the sample its largest
    /// difference pairs with).
    pub difference: Difference,
}

impl Default for EventSpec {
    fn default() -> Self {
        Self {
            threshold: 5.0,
            dead_time: 0.5,
            difference: Difference::Central,
        }
    }
}

impl EventSpec {
    /// A threshold must be positive and the dead time not negative.
    pub fn check(&self) -> Result<()> {
        let threshold_ok = self.threshold.is_finite() && self.threshold > 0.0;
        if !(threshold_ok && self.dead_time.is_finite() && self.dead_time >= 0.0) {
            return Err(AnalysisError::new(
                "--threshold must be > 0 and --dead-time >= 0",
            ));
        }
        Ok(())
    }
}

/// One impulse event.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Event {
    /// Time of the largest `d<F>/dt` in the event, s.
    pub time: f64,
    /// That largest `d<F>/dt`, 1/s.
    pub peak_rate: f64,
    /// Same, in standard deviations above the mean.
    pub z: f64,
    /// Rise of `<F>` from the start to the end of the rise.
    pub size: f64,
    /// Start and end of the rise, s.
    pub rise_from: f64,
    /// End of the rise, s.
    pub rise_to: f64,
    /// t(nearest `<V>` peak) - t(event), s; `None` if `<V>` has no peak.
    pub v_peak_lag: Option<f64>,
}

/// The events of a window, with the statistics of `d<F>/dt` that the
/// threshold is measured in (so a report states them as found).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Events {
    /// Interval one difference spans (2 dt central, dt forward or backward), s.
    pub derivative_interval: f64,
    /// Mean of `d<F>/dt` over the window, 1/s (NaN for a window too short
    /// for a derivative).
    pub rate_mean: f64,
    /// Its standard deviation, 1/s.
    pub rate_std: f64,
    /// The `d<F>/dt` a candidate exceeds: mean + threshold x std, 1/s.
    pub rate_threshold: f64,
    /// The events, in time order.
    pub events: Vec<Event>,
}

impl Events {
    /// The terminal table: the window of `source` searched, the statistics
    /// the threshold of `spec` was measured in, and a line per event.
    pub fn to_table(&self, source: &str, s: &Series, spec: &EventSpec) -> String {
        let mut out = format!(
            "{}: t = {:.4} .. {:.4} s, dt = {:.3e} s{}, derivative: {}\n",
            source,
            s.t0,
            s.time(s.len() - 1),
            s.dt,
            s.sampling_note(),
            spec.difference.describe(s.dt)
        );
        out.push_str(&format!(
            "d<F>/dt mean {:.4e} std {:.4e} 1/s; threshold {} std = {:.4e} 1/s; dead time {} s: {} events\n",
            self.rate_mean,
            self.rate_std,
            spec.threshold,
            self.rate_threshold,
            spec.dead_time,
            self.events.len()
        ));
        out.push_str(&format!(
            "{:>12} {:>12} {:>8} {:>12} {:>22} {:>14}\n",
            "t (s)", "dF/dt (1/s)", "z", "size dF", "rise (s)", "V-peak lag (s)"
        ));
        for e in &self.events {
            out.push_str(&format!(
                "{:>12.4} {:>12.4e} {:>8.2} {:>12.4e} {:>10.4}..{:<11.4} {:>14}\n",
                e.time,
                e.peak_rate,
                e.z,
                e.size,
                e.rise_from,
                e.rise_to,
                e.v_peak_lag.map_or("-".to_string(), |l| format!("{l:+.4}"))
            ));
        }
        if let Some(sp) = self.spacing() {
            let per_event = (s.time(s.len() - 1) - s.t0) / self.events.len() as f64;
            // One interval has no spread to give an error bar.
            let intervals = if sp.intervals == 1 {
                format!("1 interval of {:.3} s", sp.mean)
            } else {
                format!(
                    "{} intervals, mean {:.3} +- {:.3} s (sd {:.3} s, {:.3} .. {:.3} s)",
                    sp.intervals, sp.mean, sp.mean_se, sp.sd, sp.min, sp.max
                )
            };
            out.push_str(&format!(
                "spacing: {intervals}, one event every {per_event:.3} s of the window ({:.4} per s)\n",
                1.0 / per_event
            ));
        }
        out
    }

    /// The intervals between consecutive events (the paper reads its T* =
    /// 8.2 s at 600/min as the period of the force structure's instability:
    /// set it beside their mean). `None` with fewer than two events.
    pub fn spacing(&self) -> Option<Spacing> {
        let gaps: Vec<f64> = self
            .events
            .windows(2)
            .map(|w| w[1].time - w[0].time)
            .collect();
        if gaps.is_empty() {
            return None;
        }
        let sd = sample_std_dev(&gaps);
        Some(Spacing {
            intervals: gaps.len(),
            mean: mean(&gaps),
            sd,
            mean_se: sd / (gaps.len() as f64).sqrt(),
            min: gaps.iter().copied().fold(f64::INFINITY, f64::min),
            max: gaps.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        })
    }
}

/// The intervals between consecutive events, s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spacing {
    pub intervals: usize,
    pub mean: f64,
    /// Sample standard deviation (n - 1) of the intervals.
    pub sd: f64,
    /// sd / sqrt(intervals): the mean's standard error if the intervals are
    /// independent (events of a renewal process).
    pub mean_se: f64,
    pub min: f64,
    pub max: f64,
}

/// Finds impulse events in a window.
pub fn find_events(s: &Series, spec: &EventSpec) -> Events {
    let diff = spec.difference;
    let d = diff.derivative(&s.force, s.dt);
    let (m, sd) = (mean(&d), std_dev(&d));
    let mut found = Events {
        derivative_interval: diff.span() as f64 * s.dt,
        rate_mean: m,
        rate_std: sd,
        rate_threshold: m + spec.threshold * sd,
        events: Vec::new(),
    };
    // No derivative, or a constant one: nothing rises above the rest.
    if d.is_empty() || sd <= 0.0 {
        return found;
    }
    // d[j] pairs with sample j + first (the scheme's pairing).
    let first = diff.paired(s.len()).start;
    let time_d = |j: usize| s.time(j + first);
    let dead = (spec.dead_time / s.dt).round() as usize;
    let mut groups: Vec<(usize, usize)> = Vec::new();
    for (j, &v) in d.iter().enumerate() {
        if (v - m) / sd > spec.threshold {
            match groups.last_mut() {
                Some(g) if j - g.1 <= dead => g.1 = j,
                _ => groups.push((j, j)),
            }
        }
    }
    let v_peaks = speed_peaks(&s.speed);
    found.events = groups
        .into_iter()
        .map(|(a, b)| {
            let jmax = (a..=b).max_by(|&x, &y| d[x].total_cmp(&d[y])).unwrap_or(a);
            let mut start = a;
            while start > 0 && d[start - 1] > 0.0 {
                start -= 1;
            }
            let mut end = b;
            while end + 1 < d.len() && d[end + 1] > 0.0 {
                end += 1;
            }
            // The rise spans derivative samples start..=end, i.e. series samples
            // start .. end + span (difference j uses samples j and j + span).
            let (i0, i1) = (start, end + diff.span());
            let time = time_d(jmax);
            let v_peak_lag = v_peaks
                .iter()
                .map(|&k| s.time(k) - time)
                .min_by(|x, y| x.abs().total_cmp(&y.abs()));
            Event {
                time,
                peak_rate: d[jmax],
                z: (d[jmax] - m) / sd,
                size: s.force[i1] - s.force[i0],
                rise_from: s.time(i0),
                rise_to: s.time(i1),
                v_peak_lag,
            }
        })
        .collect();
    found
}

/// Sample indices of the `<V>` peaks: the maximum of each run above mean + std.
pub fn speed_peaks(v: &[f64]) -> Vec<usize> {
    let level = mean(v) + std_dev(v);
    let mut peaks = Vec::new();
    let mut current: Option<usize> = None;
    for (k, &x) in v.iter().enumerate() {
        if x > level {
            current = match current {
                Some(c) if v[c] >= x => Some(c),
                _ => Some(k),
            };
        } else if let Some(c) = current.take() {
            peaks.push(c);
        }
    }
    peaks.extend(current);
    peaks
}
