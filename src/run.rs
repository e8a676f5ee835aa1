//! Production: resume from a checkpoint, integrate at the input's fixed dt
//! with recirculation, write the scalar log, frames and checkpoints, stop
//! cleanly on a signal or a wall-clock limit, and stop with a diagnostic
//! (keeping the last good checkpoint) when the state goes bad.

use crate::config::Config;
use crate::diagnostics::{contact_force_sums, measure, worst_overlap};
use crate::io::frames::FrameWriter;
use crate::io::log::{Counters, ScalarLog};
use crate::io::{read_checkpoint, write_checkpoint, FolderLock};
use crate::restart::{checkpoint_of, resume};
use crate::step::{Clock, Simulation, StageTimers};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Most steps between two looks at the clock and the signals (about 0.1 s
/// of wall time on the paper bed); between outputs the steps run fused
/// (`Simulation::run_steps`).
const BATCH: u64 = 200;

/// What `silo run` was asked to do.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    /// Checkpoint to start from (a pack or an earlier run).
    pub restart: PathBuf,
    /// Output directory (log.csv, frames.h5, checkpoint.h5).
    pub out: PathBuf,
    /// Discharge rate override, particles per minute.
    pub rate: Option<f64>,
    /// Simulated time to stop at (default: the input's end_time).
    pub until: Option<f64>,
    /// Wall-clock seconds after which to checkpoint and stop.
    pub wall_limit: Option<f64>,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    pub time: f64,
    pub steps: u64,
    /// True when it stopped early (signal or wall limit) and can be resumed.
    pub interrupted: bool,
    /// True when the checkpoint was already at `--until`: no step was
    /// taken and nothing was written.
    pub already_done: bool,
    pub checkpoint: PathBuf,
    /// Particle-steps per second of this process.
    pub speed: f64,
    /// Stage times of this process's steps.
    pub split: StageTimers,
    /// Time spent on output: diagnostics, log rows, frames, checkpoints.
    pub output: Duration,
    /// Wall time of the step loop (steps and output).
    pub wall: Duration,
    /// What was repaired in the outputs before the run went on (damaged
    /// frames dropped), one line each.
    pub repaired: Vec<String>,
}

impl RunSummary {
    /// The time split as one line: each stage's share of the loop's wall
    /// time.
    pub fn split_line(&self) -> String {
        let s = self.split.shares(self.wall, self.output);
        format!(
            "time split: forces {:.1} % (pairs {:.1} %, walls {:.1} %), sums and kicks {:.1} %, drift {:.1} %, neighbours {:.1} %, recirculation {:.1} %, output {:.1} %, other {:.1} %",
            s.forces, s.pairs, s.walls, s.sums, s.integrate, s.neighbor, s.discharge, s.output, s.other,
        )
    }
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a.max(1)
    } else {
        gcd(b, a % b)
    }
}

fn steps_of(interval: f64, dt: f64) -> u64 {
    ((interval / dt).round() as u64).max(1)
}

/// Production's `Simulation::record_every`: slot forces only on the steps
/// where the log or a frame reads them.
pub fn record_cadence(cfg: &Config) -> u64 {
    let dt = cfg.time.dt;
    gcd(
        steps_of(cfg.output.log_interval, dt),
        steps_of(cfg.output.frame_interval, dt),
    )
}

/// Write the checkpoint of `sim` atomically.
pub fn save(path: &Path, cfg: &Config, sim: &Simulation) -> Result<(), String> {
    write_checkpoint(path, &checkpoint_of(cfg, sim)).map_err(|e| e.to_string())
}

/// What a failed run leaves to resume from, said truthfully: a fresh folder
/// has no checkpoint of its own yet.
fn kept(ck_path: &Path) -> String {
    if ck_path.exists() {
        format!("the last good checkpoint {} is kept", ck_path.display())
    } else {
        format!(
            "no checkpoint was written yet ({} does not exist): start again from the same --restart",
            ck_path.display()
        )
    }
}

/// The step a run to `until` ends at: the one whose time is nearest
/// `until` on the clock of the stored state. Errors name `--until`.
fn end_step_of(until: f64, time: f64, step: u64, dt: f64) -> Result<u64, String> {
    if !until.is_finite() {
        return Err(format!(
            "--until must be a finite time in seconds, got {until}"
        ));
    }
    let clock = Clock::resumed(time, step, dt);
    let end = clock.step_at(until, dt);
    match end {
        Some(end) if end >= step => Ok(end),
        Some(_) => Err(format!(
            "--until {until} s is before the checkpoint's time {} s (step {})",
            time, step
        )),
        None if until < time => Err(format!(
            "--until {until:e} s is before the checkpoint's time {} s (step {})",
            time, step
        )),
        None => Err(format!(
            "--until {until:e} s is more than 2^53 steps of dt = {dt:e} s away"
        )),
    }
}

/// Run production. `stop` is raised by signal handlers; `progress` gets
/// (simulated time, target time, particle-steps/s) now and then.
pub fn run(
    opts: &RunOptions,
    stop: &AtomicBool,
    mut progress: impl FnMut(f64, f64, f64),
) -> Result<RunSummary, String> {
    let ck = read_checkpoint(&opts.restart).map_err(|e| e.to_string())?;
    let (stored_time, stored_step) = (ck.state.time, ck.state.step);
    let (cfg, mut sim) =
        resume(ck, opts.rate).map_err(|e| format!("{}: {e}", opts.restart.display()))?;
    let until = opts.until.unwrap_or(cfg.time.end_time);
    let end_step = end_step_of(until, stored_time, stored_step, cfg.time.dt)?;
    if end_step == stored_step {
        // A finished job started again: nothing to do, nothing rewritten.
        return Ok(RunSummary {
            time: stored_time,
            steps: 0,
            interrupted: false,
            already_done: true,
            checkpoint: opts.restart.clone(),
            speed: 0.0,
            split: StageTimers::default(),
            output: Duration::ZERO,
            wall: Duration::ZERO,
            repaired: Vec::new(),
        });
    }
    std::fs::create_dir_all(&opts.out)
        .map_err(|e| format!("cannot create {}: {e}", opts.out.display()))?;
    // Held to the end of the run: one job per folder.
    let _lock = FolderLock::acquire(&opts.out)?;
    let ck_path = opts.out.join("checkpoint.h5");
    let comments = vec![
        format!("silo {}", env!("CARGO_PKG_VERSION")),
        format!("rate_per_min={}", cfg.discharge.rate_per_min),
        format!("dt={:e}", cfg.time.dt),
        format!("particles={}", sim.particles.len()),
    ];
    // A run from step 0 (a packed bed) starts its outputs afresh, rows at
    // t = 0 included; a resumed one keeps what came before its checkpoint.
    let keep_until = if sim.step == 0 {
        f64::NEG_INFINITY
    } else {
        sim.time
    };
    let mut log = ScalarLog::open(&opts.out.join("log.csv"), &comments, keep_until)?;
    let mut frames =
        FrameWriter::open(&opts.out.join("frames.h5"), cfg.geometry.depth, keep_until)?;
    let repaired = std::mem::take(&mut frames.repaired);
    let dt = cfg.time.dt;
    let (log_every, frame_every, ck_every) = (
        steps_of(cfg.output.log_interval, dt),
        steps_of(cfg.output.frame_interval, dt),
        steps_of(cfg.output.checkpoint_interval, dt),
    );
    sim.record_every = record_cadence(&cfg);
    let limit = cfg.output.max_overlap_fraction;
    let counters = |s: &Simulation| {
        let (removed, inserted, queued) = s
            .recirculation
            .as_ref()
            .map(|(d, _)| (d.removed, d.inserted, d.queue.len() as u64))
            .unwrap_or_default();
        Counters {
            removed,
            inserted,
            queued,
            rebuilds: s.rebuilds,
        }
    };
    let mut force_sum = Vec::with_capacity(sim.particles.len());
    let mut frame = |frames: &mut FrameWriter, sim: &Simulation| {
        contact_force_sums(sim, &mut force_sum);
        frames.write(sim.time, sim.step, &sim.particles, &force_sum)
    };
    if sim.step == 0 {
        log.row(sim.time, &measure(&sim), &counters(&sim))?;
        frame(&mut frames, &sim)?;
    }
    // An output that fails stops the run: say what is left to resume from.
    let stopped = |e: String| format!("{e}; stopped, {}", kept(&ck_path));
    let start = Instant::now();
    let (step0, mut last_ck_wall, mut last_report) = (sim.step, Instant::now(), Instant::now());
    let timers0 = sim.timers;
    let mut output = Duration::ZERO;
    let mut interrupted = false;
    while sim.step < end_step {
        // Fused steps up to the next output, the end, or a look at the
        // clock and the signals.
        let next = [log_every, frame_every, ck_every]
            .iter()
            .map(|e| (sim.step / e + 1) * e)
            .fold(end_step.min(sim.step + BATCH), u64::min);
        sim.run_steps(next - sim.step)
            .map_err(|e| format!("{e}; stopped, {}", kept(&ck_path)))?;
        let t_out = Instant::now();
        if sim.step.is_multiple_of(log_every) {
            let d = measure(&sim);
            if d.max_overlap_d > limit {
                let (a, b, o) = worst_overlap(&sim);
                let with = b
                    .map(|b| format!("particle id {b}"))
                    .unwrap_or("a wall".into());
                return Err(format!(
                    "unstable at step {} (t = {:.6} s): particle id {a} overlaps {with} by {o:.4} d, above output.max_overlap_fraction = {limit}; stopped, {}",
                    sim.step,
                    sim.time,
                    kept(&ck_path)
                ));
            }
            log.row(sim.time, &d, &counters(&sim)).map_err(&stopped)?;
        }
        if sim.step.is_multiple_of(frame_every) {
            frame(&mut frames, &sim).map_err(&stopped)?;
        }
        let wall_due = last_ck_wall.elapsed().as_secs_f64() >= cfg.output.checkpoint_wall_interval;
        let asked = stop.load(Ordering::Relaxed)
            || opts
                .wall_limit
                .is_some_and(|w| start.elapsed().as_secs_f64() >= w);
        if sim.step.is_multiple_of(ck_every) || wall_due || asked {
            log.flush().map_err(&stopped)?;
            save(&ck_path, &cfg, &sim).map_err(&stopped)?;
            last_ck_wall = Instant::now();
        }
        output += t_out.elapsed();
        if asked {
            interrupted = true;
            break;
        }
        if last_report.elapsed().as_secs_f64() >= 1.0 {
            let speed = (sim.step - step0) as f64 * sim.particles.len() as f64
                / start.elapsed().as_secs_f64();
            progress(sim.time, until, speed);
            last_report = Instant::now();
        }
    }
    let t_out = Instant::now();
    log.flush()?;
    if !interrupted {
        save(&ck_path, &cfg, &sim)?;
    }
    output += t_out.elapsed();
    let wall = start.elapsed();
    let secs = wall.as_secs_f64().max(1e-9);
    Ok(RunSummary {
        time: sim.time,
        steps: sim.step - step0,
        interrupted,
        already_done: false,
        checkpoint: ck_path,
        speed: (sim.step - step0) as f64 * sim.particles.len() as f64 / secs,
        split: sim.timers.since(&timers0),
        output,
        wall,
        repaired,
    })
}
