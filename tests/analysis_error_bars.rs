//! The error bars `spectra` quotes against the scatter they claim to
//! measure: on a constructed stationary series with memory, consecutive
//! windows analysed on their own must scatter by about the standard error
//! each of them quotes (tools/error-bar-check.sh does the same on a run).

mod analysis_common;
use analysis_common::{gauss, log_text, rng, times};
use silo::analysis::report::{analyse, SpectraSpec};
use silo::analysis::series::{parse_log, WindowSpec};

/// sd of the windows' values over the rms of their quoted se.
fn scatter_over_quoted(values: &[f64], ses: &[f64]) -> f64 {
    let n = values.len() as f64;
    let m = values.iter().sum::<f64>() / n;
    let sd = (values.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let rms = (ses.iter().map(|s| s * s).sum::<f64>() / n).sqrt();
    sd / rms
}

#[test]
fn consecutive_windows_scatter_as_their_error_bars_say() {
    // <V>: AR(1) with a 50 ms memory at 1 ms; d<F>/dt follows <V> with
    // noise (rho about 0.5), and <F> is its running sum.
    let (windows, per) = (64, 10_000);
    let n = windows * per + 2;
    let dt = 1e-3;
    let mut r = rng(41);
    let (e, w) = (gauss(&mut r, n), gauss(&mut r, n));
    let phi = (-dt / 0.05f64).exp();
    let mut x = 0.0;
    let v: Vec<f64> = e
        .iter()
        .map(|e| {
            x = phi * x + (1.0 - phi * phi).sqrt() * e;
            x
        })
        .collect();
    let mut acc = 40.0;
    let f: Vec<f64> = v
        .iter()
        .zip(&w)
        .map(|(v, w)| {
            acc += (v + 1.7 * w) * dt;
            acc
        })
        .collect();
    let speed: Vec<f64> = v.iter().map(|x| 8e-3 + 2e-3 * x).collect();
    let log = parse_log(
        &log_text(&["rate_per_min=6000"], &times(n, dt), &f, &speed),
        "constructed.csv",
    )
    .unwrap();
    let mut rho = (Vec::new(), Vec::new());
    let mut rho_dv = (Vec::new(), Vec::new());
    let mut vmean = (Vec::new(), Vec::new());
    let mut blind = Vec::new();
    for j in 0..windows {
        let spec = SpectraSpec {
            window: WindowSpec {
                from: (j * per) as f64 * dt,
                to: Some(((j + 1) * per) as f64 * dt),
                resample: None,
                average: None,
            },
            ..SpectraSpec::default()
        };
        let u = analyse(&log, &spec).unwrap().report.uncertainty;
        // The control: blocks of one sample and no sub-windows, an error
        // bar blind to the 50 ms memory.
        let mut naive = spec;
        naive.uncertainty.block = Some(dt);
        naive.uncertainty.subwindows = 0;
        naive.uncertainty.replicates = 100;
        blind.push(
            analyse(&log, &naive)
                .unwrap()
                .report
                .uncertainty
                .speed_mean
                .se,
        );
        rho.0.push(u.rho_df_v.value);
        rho.1.push(u.rho_df_v.se);
        rho_dv.0.push(u.rho_df_dv.value);
        rho_dv.1.push(u.rho_df_dv.se);
        vmean.0.push(u.speed_mean.value);
        vmean.1.push(u.speed_mean.se);
    }
    // 64 windows place a standard deviation to about 9 %; the quoted se is
    // the larger of two estimates, so it runs a little high (0.73-1.11 of
    // the scatter over six seeds).
    for (name, (values, ses)) in [
        ("rho(dF/dt, V)", &rho),
        ("rho(dF/dt, dV/dt)", &rho_dv),
        ("<V> mean", &vmean),
    ] {
        let ratio = scatter_over_quoted(values, ses);
        assert!(
            (0.6..=1.4).contains(&ratio),
            "{name}: the windows scatter {ratio:.2} times their quoted se ({values:?} +- {ses:?})"
        );
    }
    // The check can fail: the blind error bar is several times too small.
    let ratio = scatter_over_quoted(&vmean.0, &blind);
    assert!(ratio > 3.0, "blind error bar: scatter {ratio:.2} times it");
    // The constructed correlation is there: rho(dF/dt, V) near 0.5.
    let mean_rho = rho.0.iter().sum::<f64>() / windows as f64;
    assert!((0.35..0.65).contains(&mean_rho), "{mean_rho}");
}
