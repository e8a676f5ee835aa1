//! The flow-regime rule, on its own and end to end on constructed slow
//! (kinetic) and fast (kinematic) logs.

mod analysis_common;
use analysis_common::{gauss, log_text, rng, times};
use silo::analysis::regime::{classify, Regime, RHO_SIGNIFICANT};
use silo::analysis::report::{analyse, compare_table, SpectraSpec};
use silo::analysis::series::parse_log;
use silo::analysis::spectrum::Fundamental;

#[test]
fn rule_on_the_paper_table_values() {
    let (y, n) = (true, false);
    // 6000/min: rho 0.70 and a velocity fundamental.
    assert_eq!(
        classify(0.70, n, y, RHO_SIGNIFICANT).regime,
        Regime::Kinematic
    );
    // 600/min: rho 0.49 and a force fundamental.
    let c = classify(0.49, y, n, RHO_SIGNIFICANT);
    assert_eq!(c.regime, Regime::Kinetic);
    assert!(
        c.reason.contains("0.490") && c.reason.contains("<F>"),
        "{}",
        c.reason
    );
    // Significant correlation but no velocity fundamental, or neither: no call.
    assert_eq!(
        classify(0.70, n, n, RHO_SIGNIFICANT).regime,
        Regime::Indeterminate
    );
    assert_eq!(
        classify(0.40, false, false, RHO_SIGNIFICANT).regime,
        Regime::Indeterminate
    );
    // |rho| as in the paper's "0.5 < |rho| < 0.8".
    assert_eq!(
        classify(-0.7, false, y, RHO_SIGNIFICANT).regime,
        Regime::Kinematic
    );
}

#[test]
fn constructed_slow_flow_is_kinetic() {
    // <F> with an 8.2 s period (paper 600/min), <V> independent noise.
    let dt = 1e-3;
    let n = 200_001;
    let mut r = rng(600);
    let (nf, nv) = (gauss(&mut r, n), gauss(&mut r, n));
    let t = times(n, dt);
    let f: Vec<f64> = (0..n)
        .map(|k| 2.0 + 0.05 * (2.0 * std::f64::consts::PI * 0.122 * t[k]).sin() + 0.01 * nf[k])
        .collect();
    let v: Vec<f64> = (0..n).map(|k| 0.002 + 5e-4 * nv[k]).collect();
    let log = parse_log(&log_text(&["rate_per_min=600"], &t, &f, &v), "slow.csv").unwrap();
    let a = analyse(&log, &SpectraSpec::default()).unwrap();
    let rep = &a.report;
    assert_eq!(rep.samples, 100_001, "window t >= 100 s");
    assert_eq!(rep.regime.regime, Regime::Kinetic, "{}", rep.regime.reason);
    let ff = rep.force_fundamental.unwrap();
    assert!((ff.freq - 0.122).abs() <= rep.df, "f* {}", ff.freq);
    // Independent series: |rho| ~ 1/sqrt(n) = 0.003.
    assert!(rep.rho_df_v.abs() < 0.02, "rho {}", rep.rho_df_v);

    // The compare table: a row per quantity, a column per run, then the reasons.
    let table = compare_table(&[rep.clone(), rep.clone()]);
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines.len(), 22 + 2, "{table}");
    assert!(lines[0].starts_with("run ") && lines[0].matches("600/min").count() == 2);
    assert!(
        lines[1].starts_with("<F>, <V> columns")
            && lines[1].matches("mean_force, mean_speed").count() == 2,
        "{table}"
    );
    assert!(lines[9].starts_with("<F> trend (1/s)"), "{table}");
    assert!(lines[13].starts_with("ccf F,V lowest (lag s)"), "{table}");
    assert!(
        lines[21].starts_with("regime") && lines[21].ends_with("kinetic"),
        "{table}"
    );
    assert_eq!(lines[22], format!("600/min: {}", rep.regime.reason));

    // The curves: a line per lag and per frequency bin under a header.
    let dir = analysis_common::scratch("regime_curves");
    a.write_curves(&dir).unwrap();
    let acf = std::fs::read_to_string(dir.join("acf.csv")).unwrap();
    assert_eq!(acf.lines().next(), Some("lag,rho_force,rho_speed"));
    assert_eq!(acf.lines().count(), a.acf_force.len() + 1);
    let psd = std::fs::read_to_string(dir.join("psd.csv")).unwrap();
    assert_eq!(psd.lines().next(), Some("f,psd_force,psd_speed"));
    assert_eq!(psd.lines().count(), a.psd_force.power.len() + 1);
    let e = a.write_curves(&dir.join("absent")).unwrap_err().to_string();
    assert!(e.contains("acf.csv: cannot create"), "{e}");
}

#[test]
fn spectra_settings_the_analysis_cannot_honour_name_their_option() {
    let ok = SpectraSpec::default();
    assert!(ok.check().is_ok());
    let mut cases: Vec<(SpectraSpec, &str)> = Vec::new();
    let mut s = ok;
    (s.peak.f_min, s.peak.f_max) = (Some(3.0), Some(1.0));
    cases.push((s, "--fmin 3 must be below --fmax 1"));
    let mut s = ok;
    s.peak.f_max = Some(-1.0);
    cases.push((s, "--fmax must be a frequency >= 0 in Hz, got -1"));
    let mut s = ok;
    s.tapers = 0;
    cases.push((s, "--tapers must be 1 to 64, got 0"));
    let mut s = ok;
    s.false_alarm = 1.0;
    cases.push((s, "--false-alarm must lie strictly between 0 and 1, got 1"));
    let mut s = ok;
    s.uncertainty.subwindows = 1;
    cases.push((s, "--subwindows must be 0 (none) or 2 to 1000, got 1"));
    let mut s = ok;
    s.uncertainty.block = Some(0.0);
    cases.push((s, "--block must be a positive time in s, got 0"));
    let mut s = ok;
    s.uncertainty.replicates = 0;
    cases.push((s, "--replicates must be 1 to 100000, got 0"));
    for (spec, want) in cases {
        assert_eq!(spec.check().unwrap_err().to_string(), want);
    }
}

#[test]
fn constructed_fast_flow_is_kinematic() {
    // <V> with a 0.3 s period (paper 6000/min) plus noise; <F> integrates <V>
    // (paper Eq. 7, dF/dt ~ k V), so dF/dt follows V.
    let dt = 5e-3;
    let n = 40_001;
    let mut r = rng(6000);
    let (nf, nv) = (gauss(&mut r, n), gauss(&mut r, n));
    let t = times(n, dt);
    let v: Vec<f64> = (0..n)
        .map(|k| 0.01 + 0.002 * (2.0 * std::f64::consts::PI * 3.333 * t[k]).sin() + 1e-3 * nv[k])
        .collect();
    let mut f = vec![0.0; n];
    let mut acc = 2.0;
    for k in 0..n {
        acc += 10.0 * (v[k] - 0.01) * dt;
        f[k] = acc + 1e-5 * nf[k];
    }
    let log = parse_log(&log_text(&["rate_per_min=6000"], &t, &f, &v), "fast.csv").unwrap();
    let a = analyse(&log, &SpectraSpec::default()).unwrap();
    let rep = &a.report;
    assert_eq!(
        rep.regime.regime,
        Regime::Kinematic,
        "{}",
        rep.regime.reason
    );
    let vf = rep.speed_fundamental.unwrap();
    assert!((vf.freq - 3.333).abs() <= rep.df, "f* {}", vf.freq);
    assert!(rep.rho_df_v > 0.5, "rho {}", rep.rho_df_v);
    assert_eq!(rep.derivative_interval, 2.0 * dt);
}

#[test]
fn a_line_at_the_discharge_frequency_is_recognised_as_the_schedule() {
    use silo::analysis::report::discharge_harmonic;
    let at = |freq: f64| Fundamental {
        freq,
        period: 1.0 / freq,
        bin: 0,
        prominence: 100.0,
        background: 1.0,
        threshold: 20.0,
        evident: true,
    };
    // 6000/min: f_d = 100 Hz; bins of 0.01 Hz (100 s window).
    let fd = Some(100.0);
    assert_eq!(discharge_harmonic(&at(100.0), fd, 0.01), Some(1));
    assert_eq!(discharge_harmonic(&at(200.005), fd, 0.01), Some(2));
    assert_eq!(
        discharge_harmonic(&at(3.333), fd, 0.01),
        None,
        "the paper's velocity f*"
    );
    assert_eq!(
        discharge_harmonic(&at(100.0), None, 0.01),
        None,
        "rate unknown"
    );
    let log = parse_log("# rate_per_min=6000\nt,mean_force,mean_speed\n0,1,1\n", "a").unwrap();
    assert_eq!(log.rate_per_min, Some(6000.0));
}
