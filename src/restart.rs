//! Between a simulation and its checkpoint, both ways: the one place a run
//! is stored ([`checkpoint_of`]) and resumed ([`resume`]).
//!
//! Which time step a resumed run takes is settled here: the stored input's
//! `time.dt`. The checkpoint's `dt` records the step the state was
//! integrated with, which is the same number (`io::read_checkpoint` refuses
//! a checkpoint where they differ), so a plain resume always goes on at the
//! step it was run with. Only a branch (`--set time.dt=...`) takes another
//! step, checked against the stability bound as an input is; its steps are
//! renumbered onto the new step's clock ([`restep`]), so it resumes bit for
//! bit as any run.

use crate::clock::Clock;
use crate::config::{Config, SumOrder};
use crate::discharge::Discharge;
use crate::io::{Checkpoint, MAX_STEP};
use crate::step::{Phase, Simulation};

/// The checkpoint of a running simulation of input `cfg`, its recirculation
/// included.
pub fn checkpoint_of(cfg: &Config, sim: &Simulation) -> Checkpoint {
    let mut ck = Checkpoint::new(cfg.to_yaml(), sim.snapshot(), sim.dt());
    ck.discharge = sim.recirculation.as_ref().map(|(d, _)| d.state());
    ck
}

/// A stored run, resumed: see [`resume_with`], with the stored input as it is.
pub fn resume(
    ck: Checkpoint,
    rate: Option<f64>,
    sum_order: Option<SumOrder>,
) -> Result<(Config, Simulation), String> {
    resume_with(ck, rate, sum_order, &[]).map(|(cfg, sim, _)| (cfg, sim))
}

/// The sections of `old` that `new` changes, refusing a change a branch
/// (`silo run --set`) cannot make; `scheduled`: the state has a
/// recirculation schedule (a stored run, not a packed bed), whose rate a
/// branch may change but not to 0 (a closed bed would leave the spheres
/// waiting to be put back parked for good). A branch may change what acts
/// on the state from here on (the contact law, the walls' friction, the
/// rate and where spheres are removed and put back, whether spheres turn,
/// gravity, the output cadence); the rest made the state or is fixed with it.
fn branch_changes(
    old: &Config,
    new: &Config,
    sets: &[String],
    scheduled: bool,
) -> Result<Vec<&'static str>, String> {
    // Each section, whether `new` keeps it, and why a branch must (None:
    // it may change).
    // The spheres themselves, apart from whether they may turn.
    let spheres = |c: &Config| crate::config::ParticleSpec {
        lock_rotation: false,
        ..c.particles.clone()
    };
    let sections: [(&'static str, bool, Option<&str>); 14] = [
        (
            "geometry",
            old.geometry == new.geometry,
            Some("the state's spheres lie in this container"),
        ),
        (
            "particles",
            spheres(old) == spheres(new),
            Some("the state holds the spheres; particles.lock_rotation may change"),
        ),
        (
            "particles.lock_rotation",
            old.particles.lock_rotation == new.particles.lock_rotation,
            None,
        ),
        (
            "time",
            old.time.end_time == new.time.end_time,
            Some("give the run's end with --until; time.dt may change"),
        ),
        ("time.dt", old.time.dt == new.time.dt, None),
        (
            "neighbor",
            old.neighbor == new.neighbor,
            Some("the state's neighbour lists were built with it"),
        ),
        (
            "packing",
            old.packing == new.packing,
            Some("the bed is packed already"),
        ),
        (
            "seed",
            old.seed == new.seed,
            Some("the recirculation's random stream is stored in the checkpoint"),
        ),
        (
            "sum_order",
            old.sum_order == new.sum_order,
            Some("use --sum-order"),
        ),
        ("material", old.material == new.material, None),
        ("discharge", old.discharge == new.discharge, None),
        ("gravity", old.gravity == new.gravity, None),
        ("output", old.output == new.output, None),
        ("name", old.name == new.name, None),
    ];
    // The --set arguments that touch a section, to name in a refusal.
    let named = |section: &str| {
        let of: Vec<&str> = sets
            .iter()
            .map(String::as_str)
            .filter(|s| s.split(['.', '=']).next() == Some(section))
            .collect();
        if of.is_empty() {
            format!("{section}.*")
        } else {
            of.join(" --set ")
        }
    };
    if let Some((name, _, Some(why))) = sections
        .iter()
        .find(|(_, same, why)| !same && why.is_some())
    {
        let free: Vec<&str> = sections
            .iter()
            .filter(|(_, _, why)| why.is_none())
            .map(|(n, _, _)| *n)
            .collect();
        return Err(format!(
            "--set {}: a branch of a stored run cannot change {name} ({why}); it may change {}",
            named(name),
            free.join(", ")
        ));
    }
    if scheduled
        && old.discharge.rate_per_min != new.discharge.rate_per_min
        && new.discharge.rate_per_min <= 0.0
    {
        return Err(format!(
            "--set {}: a branch of a discharging run cannot close its bed (its removed spheres wait to be put back); give a rate above 0",
            named("discharge")
        ));
    }
    Ok(sections
        .iter()
        .filter(|(_, same, _)| !same)
        .map(|(name, _, _)| *name)
        .collect())
}

/// The step number of a state at `time` on the zero clock of a new step
/// `dt`: a branch at another step counts its steps as if it had run at `dt`
/// from t = 0, so its time stays n / (1/dt) with one rounding (as every run
/// from a pack) and a resume of the branch finds the same clock again. The
/// time of a state stored at N steps of the old step is N / (1/dt_old), the
/// same rational as n / (1/dt) when the branch point is a whole number of
/// new steps, so it is one double either way. Refused, naming the field,
/// when the state's time is not a whole number of new steps.
pub fn restep(time: f64, dt: f64) -> Result<u64, String> {
    let n = (time / dt).round();
    if n.is_finite() && n >= 0.0 && n <= MAX_STEP as f64 {
        let n = n as u64;
        if Clock::default().at(n, dt) == time {
            return Ok(n);
        }
    }
    Err(format!(
        "--set time.dt={dt:e}: the state's time {time} s is not a whole number of steps of {dt:e} s (branch from a checkpoint at such a time, e.g. a whole millisecond)"
    ))
}

/// A stored run, resumed: its input and the simulation, bit for bit where
/// it stopped, with recirculation on when the input discharges (from the
/// stored schedule when there is one). `rate` sets the discharge rate of a
/// state that has no recirculation yet (a packed bed); a stored run keeps
/// its own, and another `rate` is refused (a branch's
/// `discharge.rate_per_min` changes it, removals at the new period from
/// the checkpoint's time on). `sum_order` replaces the stored
/// input's order of the force sums from here on (it changes the rounding,
/// not the model; the next checkpoint records it). `sets` (`FIELD=VALUE`,
/// as `silo pack --set`) change the stored input from here on: a branch of
/// the run, for a what-if from a developed state; only what acts on the
/// state from here on may change (`branch_changes`), and the sections changed are returned (empty when `sets`
/// restate the stored values). A branch at another `time.dt` is
/// renumbered onto the new step's clock ([`restep`]); its tangential
/// springs (displacements) carry over as they are. The next checkpoint
/// stores the changed input and step, so the branch resumes bit for bit as
/// any run.
pub fn resume_with(
    mut ck: Checkpoint,
    rate: Option<f64>,
    sum_order: Option<SumOrder>,
    sets: &[String],
) -> Result<(Config, Simulation, Vec<&'static str>), String> {
    if ck.settling.is_some() {
        return Err(format!(
            "a pack still settling (kept at t = {} s of packing, before its bed came to rest): finish it with `silo pack --resume`, then run from the settled bed",
            ck.state.time
        ));
    }
    let mut cfg = Config::from_yaml(&ck.config_yaml).map_err(|e| format!("stored input: {e}"))?;
    let stored_rate = cfg.discharge.rate_per_min;
    let changed = if sets.is_empty() {
        Vec::new()
    } else {
        let new = Config::from_yaml_with(&ck.config_yaml, sets).map_err(|e| e.to_string())?;
        let changed = branch_changes(&cfg, &new, sets, ck.discharge.is_some())?;
        if new.time.dt != cfg.time.dt {
            ck.state.step = restep(ck.state.time, new.time.dt)?;
        }
        cfg = new;
        changed
    };
    if let Some(order) = sum_order {
        cfg.sum_order = order;
    }
    let mut stored = ck
        .discharge
        .as_ref()
        .map(Discharge::from_state)
        .transpose()?;
    // A branch at another rate: the stored counters, queue and random
    // stream go on, removals at the new period from the branch point.
    if let Some(d) = stored.as_mut() {
        if cfg.discharge.rate_per_min != stored_rate {
            d.reschedule(cfg.discharge.rate_per_min, ck.state.time);
        }
    }
    if let Some(r) = rate {
        if stored.is_some() && r != cfg.discharge.rate_per_min {
            return Err(format!(
                "--rate {r} differs from the rate {} this run was started with; start a new run from the packed bed instead",
                cfg.discharge.rate_per_min
            ));
        }
        cfg.set_rate(r)?;
    }
    if cfg.particles.lock_rotation {
        // A branch that locks rotation stops every sphere's spin here (a
        // locked run's are zero already: no bit changes on its resume).
        ck.state.particles.omega.fill(crate::math::Vec3::zeros());
    }
    let scene = cfg.scene().map_err(|e| e.to_string())?;
    let mut sim = Simulation::resume(&cfg, Phase::Production, scene, ck.state);
    if cfg.discharge.rate_per_min > 0.0 {
        sim.enable_discharge(&cfg, stored)
            .map_err(|e| e.to_string())?;
    }
    Ok((cfg, sim, changed))
}
