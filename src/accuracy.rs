//! Speed against error: the same scene at several time steps (and skins),
//! each measured against a small-step reference, with its particle-steps/s.
//!
//! Three probes (spec section 5): (a) a head-on binary impact at the
//! input's material (restitution, contact time, largest overlap); (b) the
//! settled random packing (bulk solid fraction, mean force, largest
//! overlap); (c) a short production run with recirculation from one common
//! packed bed (means and standard deviations of `<F>` and `<V>`). And the
//! stability bound: computed from the contact law, and found by running a
//! dense bed at steps around it.

use crate::config::{stability_bound, Config};
use crate::diagnostics::measure;
use crate::math::{Real, Vec3};
use crate::pack::{pack, PackError};
use crate::particles::Particles;
use crate::step::{force_params, Phase, Simulation};
use std::path::Path;
use std::time::Instant;
use Shown::{Fixed, Sci};

/// The binary-impact probe at one dt.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Impact {
    pub restitution: Real,
    pub contact_time: Real,
    pub max_overlap: Real,
}

/// The packing probe at one dt.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Packing {
    pub bulk_fraction: Real,
    pub mean_force: Real,
    pub max_overlap_d: Real,
}

/// The production probe at one setting.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Production {
    pub force_mean: Real,
    pub force_std: Real,
    pub speed_mean: Real,
    pub speed_std: Real,
    /// Particle-steps per second of the steps (sampling excluded).
    pub speed: Real,
}

/// Head-on impact of two spheres at relative speed `v0`, no gravity, far
/// from walls, with the input's material and time step `dt`.
pub fn impact(cfg: &Config, dt: Real, v0: Real) -> Impact {
    let mut c = cfg.clone();
    c.gravity = [0.0; 3];
    c.discharge.rate_per_min = 0.0;
    c.time.dt = dt;
    let scene = c.scene().expect("validated input");
    let r = c.radius();
    let (lo, hi) = scene.bounds();
    let mid = Vec3::new(
        0.5 * (lo[0] + hi[0]),
        0.5 * (lo[1] + hi[1]),
        0.5 * scene.top(),
    );
    let gap = 0.01 * r;
    let mut p = Particles::at_rest(vec![
        mid - Vec3::new(0.0, r + gap, 0.0),
        mid + Vec3::new(0.0, r + gap, 0.0),
    ]);
    p.vel[0].y = 0.5 * v0;
    p.vel[1].y = -0.5 * v0;
    let mut sim = Simulation::new(&c, Phase::Production, scene, p);
    let (mut on, mut max_overlap) = (0u64, 0.0f64);
    let limit = (1.0 / dt) as u64; // 1 s: far beyond any contact time
    for _ in 0..limit {
        if sim.advance(1).is_err() {
            break;
        }
        let d = (sim.particles.pos[1] - sim.particles.pos[0]).norm();
        max_overlap = max_overlap.max(2.0 * r - d);
        if sim
            .contact_forces
            .pair_force
            .iter()
            .any(|f| f.force != Vec3::zeros())
        {
            on += 1;
        }
        if d > 2.0 * (r + gap) {
            break;
        }
    }
    let p = &sim.particles;
    let (a, b) = if p.id[0] == 0 { (0, 1) } else { (1, 0) };
    Impact {
        restitution: (p.vel[b] - p.vel[a]).y / v0,
        contact_time: on as Real * dt,
        max_overlap,
    }
}

/// Pack the input's bed with packing step `dt`.
pub fn packing(cfg: &Config, dt: Real) -> Result<(Simulation, Packing), PackError> {
    let mut c = cfg.clone();
    c.packing.dt = dt;
    let (bed, stats) = pack(&c, |_, _, _| {})?;
    let d = measure(&bed);
    Ok((
        bed,
        Packing {
            bulk_fraction: stats.bulk_fraction,
            mean_force: d.mean_force,
            max_overlap_d: stats.max_overlap_d,
        },
    ))
}

fn mean_std(v: &[Real]) -> (Real, Real) {
    let n = v.len().max(1) as Real;
    let m = v.iter().sum::<Real>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<Real>() / n;
    (m, var.sqrt())
}

/// Run `duration` s of recirculation from `bed` at step `dt` and skin
/// `skin`, sampling `<F>` and `<V>` every `sample` s after `settle` s.
pub fn production(
    cfg: &Config,
    bed: &Simulation,
    dt: Real,
    skin: Real,
    settle: Real,
    duration: Real,
    sample: Real,
) -> Production {
    let mut c = cfg.clone();
    c.neighbor.skin = Some(skin);
    c.time.dt = dt;
    let mut sim = Simulation::resume(&c, Phase::Production, bed.scene().clone(), bed.snapshot());
    if c.discharge.rate_per_min > 0.0 {
        // The scene has an orifice when the input asks for discharge.
        let _ = sim.enable_discharge(&c, None);
    }
    let every = ((sample / dt).round() as u64).max(1);
    let total = ((settle + duration) / dt).round() as u64;
    let first = (settle / dt).round() as u64;
    let (mut f, mut v) = (Vec::new(), Vec::new());
    let mut stepping = 0.0;
    // Batches up to each sample, as production runs (same bits as single
    // steps).
    let mut k = 0;
    while k < total {
        let n = (every - k % every).min(total - k);
        let t0 = Instant::now();
        let ok = sim.advance(n).is_ok();
        stepping += t0.elapsed().as_secs_f64();
        if !ok {
            break;
        }
        k += n;
        if k >= first && k % every == 0 {
            let d = measure(&sim);
            f.push(d.mean_force);
            v.push(d.mean_speed);
        }
    }
    let secs = stepping.max(1e-9);
    let (force_mean, force_std) = mean_std(&f);
    let (speed_mean, speed_std) = mean_std(&v);
    Production {
        force_mean,
        force_std,
        speed_mean,
        speed_std,
        speed: sim.steps_taken() as Real * sim.particles.len() as Real / secs,
    }
}

/// The largest step at which a dense bed stays stable, found by bisection
/// on multiples of the computed bound: stable means no non-finite state and
/// no overlap above 10 % of d over `steps` steps.
pub fn stable_dt_found(cfg: &Config, bed: &Simulation, steps: u64) -> Real {
    let bound = stability_bound(cfg).dt_max;
    let stable = |dt: Real| {
        let mut c = cfg.clone();
        c.time.dt = dt;
        let mut sim =
            Simulation::resume(&c, Phase::Production, bed.scene().clone(), bed.snapshot());
        // Checked after steps 1, 51, 101, ...: one step, then batches.
        let mut done = 0;
        while done < steps {
            let n = if done == 0 { 1 } else { 50.min(steps - done) };
            if sim.advance(n).is_err() {
                return false;
            }
            done += n;
            if (done - 1) % 50 == 0 && measure(&sim).max_overlap_d > 0.1 {
                return false;
            }
        }
        measure(&sim).max_overlap_d <= 0.1
    };
    let (mut lo, mut hi) = (0.05 * bound, 2.0 * bound);
    if !stable(lo) {
        return 0.0;
    }
    if stable(hi) {
        return hi;
    }
    for _ in 0..8 {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// Relative error of `x` against `reference`.
pub fn rel(x: Real, reference: Real) -> Real {
    if reference == 0.0 {
        x.abs()
    } else {
        (x - reference) / reference
    }
}

/// How a table shows a value: fixed or scientific, with this many digits.
#[derive(Clone, Copy)]
enum Shown {
    Fixed(usize),
    Sci(usize),
}

/// Table cells ` value | error |` of `values` shown as `shown`, the error
/// relative to the same place in `refs`.
fn errors(values: &[Real], refs: &[Real], shown: &[Shown]) -> String {
    let cell = |(x, r, s): (&Real, &Real, &Shown)| match *s {
        Shown::Fixed(p) => format!(" {x:.p$} | {:+.2e} |", rel(*x, *r)),
        Shown::Sci(p) => format!(" {x:.p$e} | {:+.2e} |", rel(*x, *r)),
    };
    values
        .iter()
        .zip(refs)
        .zip(shown)
        .map(|((x, r), s)| cell((x, r, s)))
        .collect()
}

/// What `silo accuracy` compares: time steps in units of 1e-5 s, skins in
/// particle diameters (tested at dt = 1e-5 s), the impact speed in m/s and
/// the production's settling and sampled seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct AccuracySpec {
    pub dts: Vec<Real>,
    pub reference: Real,
    pub skins: Vec<Real>,
    pub v0: Real,
    pub settle: Real,
    pub duration: Real,
}

impl AccuracySpec {
    /// Every step, the reference's included, must lie in (0, bound]: a step
    /// past the stability bound would only measure a blow-up.
    pub fn check(&self, cfg: &Config) -> Result<(), String> {
        let bound = stability_bound(cfg);
        let named = self.dts.iter().map(|k| ("--dts", *k));
        for (name, k) in named.chain(std::iter::once(("--reference", self.reference))) {
            let dt = k * 1e-5;
            if !(dt > 0.0 && dt <= bound.dt_max) {
                return Err(format!(
                    "{name}: {dt:e} s is not in (0, {:.4e}] (the stability bound)",
                    bound.dt_max
                ));
            }
        }
        // Each of these made a table of NaN that exited 0.
        for &k in &self.skins {
            if !(k.is_finite() && k > 0.0) {
                return Err(format!(
                    "--skins must be positive numbers of particle diameters, got {k}"
                ));
            }
        }
        for (name, v, zero_ok) in [
            ("--v0", self.v0, false),
            ("--duration", self.duration, false),
            ("--settle", self.settle, true),
        ] {
            if !(v.is_finite() && (v > 0.0 || zero_ok && v == 0.0)) {
                let what = if zero_ok {
                    "zero or positive"
                } else {
                    "positive"
                };
                return Err(format!("{name} must be a {what} number, got {v}"));
            }
        }
        Ok(())
    }
}

/// The markdown report of the three probes and the stability bound, handed
/// to `print` a line at a time as each is measured (the runs take long).
/// `stage` hears which probe starts; `pack_progress` is `pack`'s progress
/// for the production bed.
pub fn report(
    cfg: &Config,
    input: &Path,
    spec: &AccuracySpec,
    mut print: impl FnMut(&str),
    mut stage: impl FnMut(&str),
    pack_progress: impl FnMut(Real, Real, Real),
) -> Result<(), String> {
    let (dts, reference, skins) = (&spec.dts, spec.reference, &spec.skins);
    let (v0, settle, duration) = (spec.v0, spec.settle, spec.duration);
    spec.check(cfg)?;
    let bound = stability_bound(cfg);
    let mut all: Vec<Real> = dts.iter().map(|k| k * 1e-5).collect();
    all.sort_by(Real::total_cmp);
    let dt_ref = reference * 1e-5;
    let d = cfg.particles.diameter;
    print(&format!("# Speed against error: {}\n", input.display()));
    print(&format!("{} particles; reference dt = {dt_ref:e} s; rate {} /min; command: `silo accuracy {} --dts {} --reference {reference} --duration {duration}`\n",
        cfg.particles.count, cfg.discharge.rate_per_min, input.display(),
        dts.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(",")));

    stage("accuracy: binary impacts");
    let fp = force_params(cfg).pair;
    let ir = impact(cfg, dt_ref, v0);
    print(&format!("## (a) Binary impact at {v0} m/s\n"));
    if fp.hertz.is_none() {
        let a = crate::contact::analytic::head_on(fp.kn, fp.beta_n, fp.m_eff, v0);
        print(&format!(
            "Closed form (clamped model): e = {:.6}, contact {:.5e} s, max overlap {:.5e} m.\n",
            a.restitution, a.contact_time, a.max_overlap
        ));
    } else {
        let a = crate::contact::analytic::hertz_head_on(fp.kn, d, fp.m_eff, v0);
        print(&format!(
            "Hertzian law: no closed form with damping; undamped, contact {:.5e} s, max overlap {:.5e} m.\n",
            a.contact_time, a.max_overlap
        ));
    }
    print("| dt (s) | restitution | error | contact time (s) | error | max overlap (m) | error |");
    print("|---|---|---|---|---|---|---|");
    let mark = |dt: Real| if dt == dt_ref { " (ref)" } else { "" };
    for &dt in all.iter().chain(std::iter::once(&dt_ref)) {
        let m = if dt == dt_ref {
            ir
        } else {
            impact(cfg, dt, v0)
        };
        let cells = errors(
            &[m.restitution, m.contact_time, m.max_overlap],
            &[ir.restitution, ir.contact_time, ir.max_overlap],
            &[Fixed(6), Sci(5), Sci(5)],
        );
        print(&format!("| {dt:e}{} |{cells}", mark(dt)));
    }

    stage("accuracy: packings");
    print("\n## (b) Settled packing (packing dt varied)\n");
    print("| dt (s) | bulk solid fraction | error | mean force (m g) | error | max overlap / d | error | pack wall time (s) |");
    print("|---|---|---|---|---|---|---|---|");
    let t0 = Instant::now();
    let (_, pr) = packing(cfg, dt_ref).map_err(|e| e.to_string())?;
    let tr = t0.elapsed().as_secs_f64();
    for &dt in all.iter().chain(std::iter::once(&dt_ref)) {
        let t0 = Instant::now();
        let (m, secs) = if dt == dt_ref {
            (pr, tr)
        } else {
            let m = packing(cfg, dt).map_err(|e| e.to_string())?.1;
            (m, t0.elapsed().as_secs_f64())
        };
        let cells = errors(
            &[m.bulk_fraction, m.mean_force, m.max_overlap_d],
            &[pr.bulk_fraction, pr.mean_force, pr.max_overlap_d],
            &[Fixed(4), Fixed(3), Sci(4)],
        );
        print(&format!("| {dt:e}{} |{cells} {secs:.1} |", mark(dt)));
    }

    stage("accuracy: production runs");
    let (bed, _) = pack(cfg, pack_progress).map_err(|e| e.to_string())?;
    let skin0 = cfg.skin();
    let pref = production(cfg, &bed, dt_ref, skin0, settle, duration, 1e-3);
    print(&format!("\n## (c) Production: {duration} s of recirculation after {settle} s, from one packed bed\n"));
    print("| dt (s) | skin / d | <F> mean | error | <F> std | error | <V> mean (m/s) | error | <V> std | error | particle-steps/s |");
    print("|---|---|---|---|---|---|---|---|---|---|---|");
    let mut row = |dt: Real, skin: Real, m: &Production, r: bool| {
        let cells = errors(
            &[m.force_mean, m.force_std, m.speed_mean, m.speed_std],
            &[
                pref.force_mean,
                pref.force_std,
                pref.speed_mean,
                pref.speed_std,
            ],
            &[Fixed(4), Fixed(4), Sci(4), Sci(4)],
        );
        let mark = if r { " (ref)" } else { "" };
        print(&format!(
            "| {dt:e}{mark} | {:.3} |{cells} {:.3e} |",
            skin / d,
            m.speed
        ));
    };
    for &dt in &all {
        let m = production(cfg, &bed, dt, skin0, settle, duration, 1e-3);
        row(dt, skin0, &m, false);
    }
    for &s in skins {
        if (s * d - skin0).abs() > 1e-12 {
            let m = production(cfg, &bed, 1e-5, s * d, settle, duration, 1e-3);
            row(1e-5, s * d, &m, false);
        }
    }
    row(dt_ref, skin0, &pref, true);

    stage("accuracy: stability bound");
    let found = stable_dt_found(cfg, &bed, 3000);
    print("\n## Stability bound\n");
    print(&format!("Computed from the contact law ({} mode): {:.4e} s. Found on the settled bed (3000 steps without a non-finite state or an overlap above 0.1 d, bisection): {found:.4e} s ({:.2} of the computed bound).",
        bound.mode, bound.dt_max, found / bound.dt_max));
    Ok(())
}
