//! Impulse events on a constructed <F> with an injected step.

mod analysis_common;
use analysis_common::{gauss, rng};
use silo::analysis::events::{find_events, speed_peaks, EventSpec};
use silo::analysis::series::Series;

const DT: f64 = 1e-3;
const N: usize = 20_000;
const NOISE: f64 = 0.005;

fn series(step_at: &[(f64, f64)], v_bump_at: Option<f64>, seed: u64) -> Series {
    let mut r = rng(seed);
    let nf = gauss(&mut r, N);
    let nv = gauss(&mut r, N);
    let t0 = 60.0;
    let force = (0..N)
        .map(|k| {
            let t = t0 + k as f64 * DT;
            let steps: f64 = step_at
                .iter()
                .filter(|s| t >= s.0 - 1e-9)
                .map(|s| s.1)
                .sum();
            2.0 + steps + NOISE * nf[k]
        })
        .collect();
    let speed = (0..N)
        .map(|k| {
            let t = t0 + k as f64 * DT;
            let bump = v_bump_at.map_or(0.0, |tb| 0.01 * (-((t - tb) / 0.02).powi(2)).exp());
            0.002 + 1e-4 * nv[k] + bump
        })
        .collect();
    Series {
        t0,
        dt: DT,
        resampled: false,
        averaged: 1,
        force,
        speed,
    }
}

#[test]
fn injected_step_is_found_at_its_time_with_its_size() {
    let (t1, h) = (72.4, 0.2);
    let s = series(&[(t1, h)], Some(t1 - 0.05), 724);
    let ev = find_events(&s, &EventSpec::default()).events;
    assert_eq!(ev.len(), 1, "{ev:?}");
    let e = ev[0];
    // The two central differences straddling the step both see h/(2 dt): the
    // event is at the step sample or one before it.
    assert!((e.time - t1).abs() <= 1.01 * DT, "event at {}", e.time);
    // Size is F(end) - F(start) of the rise: h plus the difference of two noise
    // samples (std NOISE sqrt 2 = 0.007); 0.035 is 5 of those.
    assert!((e.size - h).abs() < 0.035, "size {}", e.size);
    // The <V> bump peaks 0.05 s before the step (the paper's pre-increase of V).
    let lag = e.v_peak_lag.expect("V has a peak");
    assert!((lag + 0.05).abs() <= 2.0 * DT, "lag {lag}");
}

#[test]
fn dead_time_merges_close_rises_and_keeps_distant_ones() {
    let s = series(&[(62.0, 0.2), (62.2, 0.2), (72.4, 0.3)], None, 725);
    let ev = find_events(&s, &EventSpec::default()).events;
    assert_eq!(ev.len(), 2, "0.2 s apart merge within 0.5 s: {ev:?}");
    assert!((ev[1].time - 72.4).abs() <= 1.01 * DT);
    let ev = find_events(
        &s,
        &EventSpec {
            dead_time: 0.1,
            ..EventSpec::default()
        },
    )
    .events;
    assert_eq!(ev.len(), 3, "with 0.1 s dead time they separate: {ev:?}");
}

#[test]
fn pure_noise_gives_no_event_at_the_default_threshold() {
    // 5 standard deviations: 2e4 Gaussian samples exceed it with probability 0.6 %.
    let s = series(&[], None, 726);
    let found = find_events(&s, &EventSpec::default());
    assert!(found.events.is_empty(), "{:?}", found.events);
    // The statistics the threshold was applied in come back with the events:
    // a central difference of white noise has std NOISE sqrt(2) / (2 dt);
    // 3 % is six times the sampling error 1 / sqrt(2 N) of a std over N samples.
    let expected = NOISE * 2f64.sqrt() / (2.0 * DT);
    assert!(
        (found.rate_std / expected - 1.0).abs() < 0.03,
        "std {} vs {expected}",
        found.rate_std
    );
    assert_eq!(found.rate_threshold, found.rate_mean + 5.0 * found.rate_std);
    assert_eq!(found.derivative_interval, 2.0 * DT);
}

#[test]
fn speed_peaks_are_maxima_of_runs_above_mean_plus_std() {
    let v = [0.0, 0.0, 5.0, 6.0, 5.5, 0.0, 0.0, 0.0, 7.0, 0.0];
    assert_eq!(speed_peaks(&v), vec![3, 8]);
}

#[test]
fn spec_check_and_table() {
    assert!(EventSpec::default().check().is_ok());
    for (threshold, dead_time) in [
        (0.0, 0.5),
        (f64::NAN, 0.5),
        (5.0, -1.0),
        (5.0, f64::INFINITY),
    ] {
        let e = EventSpec {
            threshold,
            dead_time,
            ..EventSpec::default()
        }
        .check()
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "--threshold must be > 0 and --dead-time >= 0"
        );
    }
    let s = series(&[(72.4, 0.2)], Some(72.35), 725);
    let spec = EventSpec::default();
    let found = find_events(&s, &spec);
    let table = found.to_table("log.csv", &s, &spec);
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines.len(), 3 + found.events.len(), "{table}");
    assert!(
        lines[0].starts_with(
            "log.csv: t = 60.0000 .. 79.9990 s, dt = 1.000e-3 s, derivative: central difference over 2 dt"
        ),
        "{table}"
    );
    assert!(
        lines[1].ends_with(&format!(
            "threshold 5 std = {:.4e} 1/s; dead time 0.5 s: 1 events",
            found.rate_threshold
        )),
        "{table}"
    );
    let t: f64 = lines[3].split_whitespace().next().unwrap().parse().unwrap();
    assert!((t - 72.4).abs() <= 1.01e-3, "{table}");
}

#[test]
fn the_spacing_of_events_is_their_intervals_mean_and_spread() {
    // Steps at 62, 66, 72.4 and 78.4 s: intervals 4, 6.4 and 6 s.
    let s = series(
        &[(62.0, 0.2), (66.0, 0.2), (72.4, 0.3), (78.4, 0.2)],
        None,
        727,
    );
    let found = find_events(&s, &EventSpec::default());
    assert_eq!(found.events.len(), 4, "{:?}", found.events);
    let sp = found.spacing().unwrap();
    assert_eq!(sp.intervals, 3);
    assert!((sp.mean - 16.4 / 3.0).abs() < 3.0 * DT, "{sp:?}");
    let m: f64 = 16.4 / 3.0;
    let sd = (((4.0 - m).powi(2) + (6.4 - m).powi(2) + (6.0 - m).powi(2)) / 2.0).sqrt();
    assert!((sp.sd - sd).abs() < 3.0 * DT, "{sp:?} vs sd {sd}");
    assert!((sp.mean_se - sd / 3f64.sqrt()).abs() < 3.0 * DT);
    assert!((sp.min - 4.0).abs() < 3.0 * DT && (sp.max - 6.4).abs() < 3.0 * DT);
    let table = found.to_table("x.csv", &s, &EventSpec::default());
    assert!(table.contains("spacing: 3 intervals, mean 5.46"), "{table}");
    // Two events: one interval, no spread to print.
    let s2 = series(&[(62.0, 0.2), (66.0, 0.2)], None, 729);
    let two = find_events(&s2, &EventSpec::default());
    assert_eq!(two.events.len(), 2, "{:?}", two.events);
    let table = two.to_table("x.csv", &s2, &EventSpec::default());
    assert!(table.contains("spacing: 1 interval of 3.99"), "{table}");
    assert!(!table.contains("NaN"), "{table}");
    // One event has no interval.
    let one = find_events(&series(&[(72.4, 0.3)], None, 728), &EventSpec::default());
    assert_eq!(one.events.len(), 1);
    assert!(one.spacing().is_none());
}
