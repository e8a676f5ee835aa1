//! Between a simulation and its checkpoint, both ways: the one place a run
//! is stored ([`checkpoint_of`]) and resumed ([`resume`]).
//!
//! Which time step a resumed run takes is settled here: the stored input's
//! `time.dt`. The checkpoint's `dt` records the step the state was
//! integrated with, which is the same number (`io::read_checkpoint` refuses
//! a checkpoint where they differ), so no input can change the step of a
//! stored run; a new step means a new run from the packed bed.

use crate::config::{Config, SumOrder};
use crate::discharge::Discharge;
use crate::io::Checkpoint;
use crate::step::Simulation;

/// The checkpoint of a running simulation of input `cfg`, its recirculation
/// included.
pub fn checkpoint_of(cfg: &Config, sim: &Simulation) -> Checkpoint {
    let mut ck = Checkpoint::new(cfg.to_yaml(), sim.snapshot(), sim.dt);
    ck.discharge = sim.recirculation.as_ref().map(|(d, _)| d.state());
    ck
}

/// A stored run, resumed: its input and the simulation, bit for bit where
/// it stopped, with recirculation on when the input discharges (from the
/// stored schedule when there is one). `rate` sets the discharge rate of a
/// state that has no recirculation yet (a packed bed); a stored run keeps
/// its own, and another rate is refused. `sum_order` replaces the stored
/// input's order of the force sums from here on (it changes the rounding,
/// not the model; the next checkpoint records it).
pub fn resume(
    ck: Checkpoint,
    rate: Option<f64>,
    sum_order: Option<SumOrder>,
) -> Result<(Config, Simulation), String> {
    let mut cfg = Config::from_yaml(&ck.config_yaml).map_err(|e| format!("stored input: {e}"))?;
    if let Some(order) = sum_order {
        cfg.sum_order = order;
    }
    let stored = ck
        .discharge
        .as_ref()
        .map(Discharge::from_state)
        .transpose()?;
    if let Some(r) = rate {
        if stored.is_some() && r != cfg.discharge.rate_per_min {
            return Err(format!(
                "--rate {r} differs from the rate {} this run was started with; start a new run from the packed bed instead",
                cfg.discharge.rate_per_min
            ));
        }
        cfg.set_rate(r)?;
    }
    let scene = cfg.scene().map_err(|e| e.to_string())?;
    let mut sim = Simulation::resume(&cfg, scene, ck.state, cfg.time.dt);
    if cfg.discharge.rate_per_min > 0.0 {
        sim.enable_discharge(&cfg, stored)
            .map_err(|e| e.to_string())?;
    }
    Ok((cfg, sim))
}
