//! Reading the scalar log: by column name, with clear errors naming the file,
//! line and column; windowing, resampling and derivatives.

mod analysis_common;
use analysis_common::{log_text, times};
use silo::analysis::series::{central_derivative, parse_log, window, WindowSpec, MIN_SAMPLES};

fn spec(from: f64) -> WindowSpec {
    WindowSpec {
        from,
        ..WindowSpec::default()
    }
}

#[test]
fn columns_are_read_by_name_in_any_order_with_extras() {
    let text = "# silo 0.1.0\n# rate_per_min=600\nextra,mean_speed,t,junk,mean_force\n1,0.5,0.0,x,2.0\n1,0.6,0.001,y,2.1\n";
    let log = parse_log(text, "run.csv").unwrap();
    assert_eq!(log.t, vec![0.0, 0.001]);
    assert_eq!(log.force, vec![2.0, 2.1]);
    assert_eq!(log.speed, vec![0.5, 0.6]);
    assert_eq!(log.label, "600/min");
    assert_eq!(log.comments[0], "silo 0.1.0");
    let plain = parse_log("t,mean_force,mean_speed\n0,1,1\n", "runs/r6000/log.csv").unwrap();
    assert_eq!(
        plain.label, "runs/r6000/log.csv",
        "no rate comment: label is the path"
    );
    let rate = parse_log("# rate=1200\nt,mean_force,mean_speed\n0,1,1\n", "a").unwrap();
    assert_eq!(rate.label, "1200/min");
}

#[test]
fn missing_column_names_file_line_and_column() {
    let e = parse_log("# c\nt,mean_force,ke_rot\n0,1,2\n", "r600/log.csv").unwrap_err();
    let m = e.to_string();
    assert!(m.starts_with("r600/log.csv:2:"), "{m}");
    assert!(m.contains("`mean_speed`"), "{m}");
    assert!(!m.contains('\n'), "one line: {m}");
}

#[test]
fn text_in_a_number_field_names_file_line_and_column() {
    let text = "t,mean_force,mean_speed\n0,1,1\n0.001,abc,1\n";
    let m = parse_log(text, "log.csv").unwrap_err().to_string();
    assert!(m.starts_with("log.csv:3:"), "{m}");
    assert!(m.contains("`mean_force`") && m.contains("`abc`"), "{m}");
    let m = parse_log("t,mean_force,mean_speed\n0,1,nan\n", "log.csv")
        .unwrap_err()
        .to_string();
    assert!(
        m.contains("log.csv:2:") && m.contains("`mean_speed`"),
        "{m}"
    );
    let m = parse_log("t,mean_force,mean_speed\n0,1\n", "log.csv")
        .unwrap_err()
        .to_string();
    assert!(m.contains("log.csv:2:") && m.contains("2 fields"), "{m}");
}

#[test]
fn too_short_a_window_is_a_clear_error() {
    let n = 500;
    let t = times(n, 1e-3);
    let text = log_text(&[], &t, &vec![1.0; n], &vec![1.0; n]);
    let log = parse_log(&text, "short.csv").unwrap();
    let m = window(&log, &spec(100.0)).unwrap_err().to_string();
    assert!(
        m.starts_with("short.csv:") && m.contains("0 samples"),
        "{m}"
    );
    assert!(m.contains("0 .. 0.499"), "says what the log spans: {m}");
    let m = window(&log, &spec(0.5 - 1e-3 * (MIN_SAMPLES as f64 - 2.0)))
        .unwrap_err()
        .to_string();
    assert!(m.contains(&format!("at least {MIN_SAMPLES}")), "{m}");
    assert!(window(&log, &spec(0.0)).is_ok());
}

#[test]
fn duplicated_or_non_uniform_time_errors_or_resamples() {
    let mut t = times(200, 1e-3);
    t[100] = t[99];
    let text = log_text(&[], &t, &vec![1.0; 200], &vec![1.0; 200]);
    let log = parse_log(&text, "dup.csv").unwrap();
    let m = window(&log, &spec(0.0)).unwrap_err().to_string();
    // Header is line 1, so sample 100 is line 102.
    assert!(
        m.starts_with("dup.csv:102:") && m.contains("repeats"),
        "{m}"
    );

    let mut t = times(200, 1e-3);
    for v in t.iter_mut().skip(100) {
        *v += 0.0005;
    }
    let f: Vec<f64> = t.iter().map(|x| 3.0 * x).collect();
    let text = log_text(&[], &t, &f, &f);
    let log = parse_log(&text, "gap.csv").unwrap();
    let m = window(&log, &spec(0.0)).unwrap_err().to_string();
    assert!(
        m.starts_with("gap.csv:102:") && m.contains("--resample"),
        "{m}"
    );
    let s = window(
        &log,
        &WindowSpec {
            from: 0.0,
            to: None,
            resample: Some(2e-3),
        },
    )
    .unwrap();
    assert!(s.resampled);
    assert_eq!(s.dt, 2e-3);
    // Linear interpolation of a linear signal is exact up to round-off.
    for k in 0..s.len() {
        assert!((s.force[k] - 3.0 * s.time(k)).abs() < 1e-12, "sample {k}");
    }
}

#[test]
fn window_bounds_are_inclusive_and_rounded_times_pass() {
    // Times printed with 3 decimals, as a log at 1e-3 s would write them.
    let text = log_text(
        &[],
        &(0..3000)
            .map(|k| format!("{:.3}", k as f64 * 1e-3).parse().unwrap())
            .collect::<Vec<f64>>(),
        &vec![1.0; 3000],
        &vec![1.0; 3000],
    );
    let log = parse_log(&text, "r.csv").unwrap();
    let s = window(
        &log,
        &WindowSpec {
            from: 1.0,
            to: Some(2.0),
            resample: None,
        },
    )
    .unwrap();
    assert_eq!(s.len(), 1001);
    assert!((s.t0 - 1.0).abs() < 1e-12);
    assert!((s.dt - 1e-3).abs() < 1e-12);
}

#[test]
fn central_derivative_is_exact_on_a_quadratic() {
    // (x_{k+1} - x_{k-1}) / 2dt is exact for polynomials up to degree 2.
    let dt = 0.01;
    let x: Vec<f64> = (0..50).map(|k| (k as f64 * dt).powi(2)).collect();
    let d = central_derivative(&x, dt);
    assert_eq!(d.len(), 48);
    for (j, v) in d.iter().enumerate() {
        let t = (j + 1) as f64 * dt;
        assert!((v - 2.0 * t).abs() < 1e-12, "j {j}");
    }
}
