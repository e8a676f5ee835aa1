//! Production: resume from a checkpoint, integrate at the input's fixed dt
//! with recirculation, write the scalar log, frames and checkpoints, stop
//! cleanly on a signal or a wall-clock limit, and stop with a diagnostic
//! (keeping the last good checkpoint) when the state goes bad.

use crate::config::{Config, SumOrder};
use crate::diagnostics::Diagnostics;
use crate::diagnostics::{contact_force_sums, measure, worst_overlap};
use crate::io::frames::FrameWriter;
use crate::io::log::{Counters, ScalarLog};
use crate::io::{read_checkpoint, run_folder, write_checkpoint, Checkpoint, FolderLock};
use crate::math::Real;
use crate::particles::Particles;
use crate::restart::{checkpoint_of, resume_with};
use crate::state::RankLayout;
use crate::step::{Clock, Instability, Simulation, StageTimers};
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
    /// The order of the force sums from here on (default: the stored
    /// input's).
    pub sum_order: Option<SumOrder>,
    /// `FIELD=VALUE` changes of the stored input from here on: a branch
    /// (`restart::resume_with`), which starts its own output folder.
    pub sets: Vec<String>,
    /// Replace another run's checkpoint, log and frames in `out` (without
    /// it a fresh run into a folder that holds another run's checkpoint
    /// is refused; `io::run_folder`).
    pub overwrite: bool,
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
    /// On ranks: what the decomposition did (`decomp::SlabRun::report`).
    pub decomposition: Option<String>,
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

/// The run's time step in one line: how many steps a collision lasts, its
/// share of the stability bound, and the step of the run it branched from
/// when that was another (`stored_dt`).
pub fn step_line(cfg: &Config, stored_dt: f64) -> String {
    let dt = cfg.time.dt;
    let bound = crate::config::stability_bound(cfg);
    let from = if stored_dt != dt {
        format!("; a branch of a run at dt = {stored_dt:e} s")
    } else {
        String::new()
    };
    format!(
        "dt = {dt:e} s, {:.1} steps a particle-particle collision ({:.3e} s), {:.2} of the stability bound {:.3e} s{from}",
        bound.collision_time_pp / dt,
        bound.collision_time_pp,
        dt / bound.dt_max,
        bound.dt_max
    )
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

/// Where a frame goes: (time, step, particles, per-particle contact force
/// sums) into the frames file.
pub type FrameSink<'a> = dyn FnMut(f64, u64, &Particles, &[Real]) -> Result<(), String> + 'a;

/// What the production loop drives: one simulation in this process
/// ([`Single`]), or this rank's slab of a decomposed one
/// (`decomp::SlabRun`). Methods marked collective are called on every rank
/// in the same order; on one process they are plain calls.
pub trait Engine {
    /// Steps taken since the bed was packed.
    fn step_index(&self) -> u64;
    /// Simulated time, s.
    fn time(&self) -> f64;
    /// Spheres in the whole bed.
    fn bed_len(&self) -> usize;
    /// Record the slot forces every `every` steps (the log's and frames'
    /// cadence; `Simulation::record_every`).
    fn set_record_every(&mut self, every: u64);
    /// Take `n` steps. Collective.
    fn advance(&mut self, n: u64) -> Result<(), Instability>;
    /// The log's scalars of the whole bed. Collective.
    fn diagnostics(&mut self) -> Diagnostics;
    /// The worst overlap of the whole bed: (id, partner id or a wall,
    /// overlap / d). Collective.
    fn worst_overlap(&self) -> (u32, Option<u32>, Real);
    /// The log's counters. Collective.
    fn counters(&self) -> Counters;
    /// Is `flag` set on any rank? Collective: every rank stops, or
    /// checkpoints, at the same step.
    fn any(&self, flag: bool) -> bool;
    /// Does this process write the files (rank 0)?
    fn writes(&self) -> bool;
    /// Hand the frame of this step (time, step, particles, per-particle
    /// contact force sums) to `write` on the writing rank. Collective.
    fn frame(&mut self, write: &mut FrameSink) -> Result<(), String>;
    /// The checkpoint of this step, on the writing rank. Collective.
    fn checkpoint(&self, cfg: &Config) -> Option<Checkpoint>;
    /// Stage times of this process's steps.
    fn timers(&self) -> StageTimers;
    /// What the decomposition did, one line (collective; none on one
    /// process).
    fn report(&self) -> Option<String> {
        None
    }
}

/// One simulation on the threads of this process.
pub struct Single {
    pub sim: Simulation,
    force_sum: Vec<Real>,
}

impl Single {
    pub fn new(sim: Simulation) -> Self {
        let force_sum = Vec::with_capacity(sim.particles.len());
        Single { sim, force_sum }
    }
}

impl Engine for Single {
    fn step_index(&self) -> u64 {
        self.sim.step
    }
    fn time(&self) -> f64 {
        self.sim.time
    }
    fn bed_len(&self) -> usize {
        self.sim.particles.len()
    }
    fn set_record_every(&mut self, every: u64) {
        self.sim.record_every = every;
    }
    fn advance(&mut self, n: u64) -> Result<(), Instability> {
        self.sim.run_steps(n)
    }
    fn diagnostics(&mut self) -> Diagnostics {
        measure(&self.sim)
    }
    fn worst_overlap(&self) -> (u32, Option<u32>, Real) {
        worst_overlap(&self.sim)
    }
    fn counters(&self) -> Counters {
        let s = &self.sim;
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
    }
    fn any(&self, flag: bool) -> bool {
        flag
    }
    fn writes(&self) -> bool {
        true
    }
    fn frame(&mut self, write: &mut FrameSink) -> Result<(), String> {
        contact_force_sums(&self.sim, &mut self.force_sum);
        write(
            self.sim.time,
            self.sim.step,
            &self.sim.particles,
            &self.force_sum,
        )
    }
    fn checkpoint(&self, cfg: &Config) -> Option<Checkpoint> {
        Some(checkpoint_of(cfg, &self.sim))
    }
    fn timers(&self) -> StageTimers {
        self.sim.timers
    }
}

/// Run production on the threads of this process. `stop` is raised by
/// signal handlers; `progress` gets (simulated time, target time,
/// particle-steps/s) now and then.
pub fn run(
    opts: &RunOptions,
    stop: &AtomicBool,
    progress: impl FnMut(f64, f64, f64),
) -> Result<RunSummary, String> {
    run_with(opts, stop, progress, |_, sim, layout| {
        if let Some(l) = layout {
            eprintln!(
                "silo: note: {} was written by a run on {} ranks in the list order of the sums; on threads it goes on with other bits than those ranks give (only a restart on {} ranks continues it bit for bit)",
                opts.restart.display(),
                l.ranks.len(),
                l.ranks.len()
            );
        }
        Ok(Single::new(sim))
    })
}

/// Run production on the engine `engine_of` makes of the resumed input and
/// simulation (and the checkpoint's rank layout, if it has one): the one
/// loop of threads and ranks alike. On ranks, only
/// rank 0 touches the output folder; every decision that changes what the
/// ranks do next (stop, checkpoint) is agreed through `Engine::any`.
pub fn run_with<E: Engine>(
    opts: &RunOptions,
    stop: &AtomicBool,
    mut progress: impl FnMut(f64, f64, f64),
    engine_of: impl FnOnce(&Config, Simulation, Option<RankLayout>) -> Result<E, String>,
) -> Result<RunSummary, String> {
    let mut ck = read_checkpoint(&opts.restart).map_err(|e| e.to_string())?;
    let layout = ck.layout.take();
    let stored_dt = ck.dt;
    let from = (ck.state.time, ck.state.step, ck.config_yaml.clone());
    let (cfg, sim, changed) = resume_with(ck, opts.rate, opts.sum_order, &opts.sets)
        .map_err(|e| format!("{}: {e}", opts.restart.display()))?;
    // The step count on the run's own clock (a branch at another step is
    // renumbered onto it).
    let (stored_time, stored_step) = (sim.time, sim.step);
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
            decomposition: None,
        });
    }
    let n = sim.particles.len();
    let mut engine = engine_of(&cfg, sim, layout)?;
    // A branch's log and frames are its own: appended to the run it
    // branched from, they would hold two inputs under one header. The
    // writing rank looks; all ranks agree to stop.
    let taken = engine.writes() && !changed.is_empty() && opts.out.join("log.csv").exists();
    if engine.any(taken) {
        return Err(format!(
            "--set changes the stored input ({}): a branch starts its own output folder, and {} holds a log already (give -o another folder)",
            changed.join(", "),
            opts.out.display()
        ));
    }
    // The folder, looked at before anything is made in it (the writing
    // rank looks; all ranks agree).
    let folder = if engine.writes() {
        let start = run_folder::Start {
            path: &opts.restart,
            time: from.0,
            step: from.1,
            input: &from.2,
        };
        run_folder::check(&opts.out, &start, opts.overwrite)
    } else {
        Ok(())
    };
    if engine.any(folder.is_err()) {
        return Err(folder
            .err()
            .unwrap_or_else(|| "rank 0 refused the output folder".into()));
    }
    // A stored state that overlaps beyond the limit already would stop at
    // the first log row: refused before the folder is touched.
    let limit = cfg.output.max_overlap_fraction;
    let (a, b, o) = engine.worst_overlap();
    if o > limit {
        let with = b
            .map(|b| format!("particle id {b}"))
            .unwrap_or("a wall".into());
        return Err(format!(
            "{}: the stored state is unstable already: particle id {a} overlaps {with} by {o:.4} d, above output.max_overlap_fraction = {limit}",
            opts.restart.display()
        ));
    }
    let ck_path = opts.out.join("checkpoint.h5");
    // The files, on the writing rank; the others learn whether it could
    // open them. A failure takes back what the opening made.
    let made = engine.writes().then(|| run_folder::Made::before(&opts.out));
    let opened = if engine.writes() {
        Some(Outputs::open(opts, &cfg, &engine))
    } else {
        None
    };
    let failed = matches!(opened, Some(Err(_)));
    if engine.any(failed) {
        if let Some(m) = &made {
            m.undo();
        }
        return Err(match opened {
            Some(Err(e)) => e,
            _ => "rank 0 could not open the output folder".into(),
        });
    }
    let mut out = opened.and_then(Result::ok);
    if out.is_some() {
        // The step is a choice the user should see first, once the run
        // has passed every refusal.
        eprintln!("silo run: {}", step_line(&cfg, stored_dt));
        for w in cfg.warnings() {
            eprintln!("warning: {w}");
        }
    }
    let repaired = out
        .as_mut()
        .map(|o| std::mem::take(&mut o.frames.repaired))
        .unwrap_or_default();
    let dt = cfg.time.dt;
    let (log_every, frame_every, ck_every) = (
        steps_of(cfg.output.log_interval, dt),
        steps_of(cfg.output.frame_interval, dt),
        steps_of(cfg.output.checkpoint_interval, dt),
    );
    engine.set_record_every(record_cadence(&cfg));
    // An output that fails stops the run: say what is left to resume from.
    let stopped = |e: String| format!("{e}; stopped, {}", kept(&ck_path));
    if engine.step_index() == 0 {
        let (d, c) = (engine.diagnostics(), engine.counters());
        if let Some(o) = out.as_mut() {
            o.log.row(engine.time(), &d, &c)?;
        }
        write_frame(&mut engine, out.as_mut())?;
    }
    let start = Instant::now();
    let (step0, mut last_ck_wall, mut last_report) =
        (engine.step_index(), Instant::now(), Instant::now());
    let timers0 = engine.timers();
    let mut output = Duration::ZERO;
    let mut interrupted = false;
    while engine.step_index() < end_step {
        let step = engine.step_index();
        // Fused steps up to the next output, the end, or a look at the
        // clock and the signals.
        let next = [log_every, frame_every, ck_every]
            .iter()
            .map(|e| (step / e + 1) * e)
            .fold(end_step.min(step + BATCH), u64::min);
        engine
            .advance(next - step)
            .map_err(|e| format!("{e}; stopped, {}", kept(&ck_path)))?;
        let step = engine.step_index();
        let t_out = Instant::now();
        if step.is_multiple_of(log_every) {
            let d = engine.diagnostics();
            if d.max_overlap_d > limit {
                let (a, b, o) = engine.worst_overlap();
                let with = b
                    .map(|b| format!("particle id {b}"))
                    .unwrap_or("a wall".into());
                return Err(format!(
                    "unstable at step {step} (t = {:.6} s): particle id {a} overlaps {with} by {o:.4} d, above output.max_overlap_fraction = {limit}; stopped, {}",
                    engine.time(),
                    kept(&ck_path)
                ));
            }
            let c = engine.counters();
            if let Some(o) = out.as_mut() {
                o.log.row(engine.time(), &d, &c).map_err(&stopped)?;
            }
        }
        if step.is_multiple_of(frame_every) {
            write_frame(&mut engine, out.as_mut()).map_err(&stopped)?;
        }
        let wall_due =
            engine.any(last_ck_wall.elapsed().as_secs_f64() >= cfg.output.checkpoint_wall_interval);
        let asked = engine.any(
            stop.load(Ordering::Relaxed)
                || opts
                    .wall_limit
                    .is_some_and(|w| start.elapsed().as_secs_f64() >= w),
        );
        if step.is_multiple_of(ck_every) || wall_due || asked {
            save_checkpoint(&engine, &cfg, out.as_mut(), &ck_path).map_err(&stopped)?;
            last_ck_wall = Instant::now();
        }
        output += t_out.elapsed();
        if asked {
            interrupted = true;
            break;
        }
        if last_report.elapsed().as_secs_f64() >= 1.0 {
            let speed = (step - step0) as f64 * n as f64 / start.elapsed().as_secs_f64();
            progress(engine.time(), until, speed);
            last_report = Instant::now();
        }
    }
    let t_out = Instant::now();
    if interrupted {
        if let Some(o) = out.as_mut() {
            o.log.flush()?;
        }
    } else {
        save_checkpoint(&engine, &cfg, out.as_mut(), &ck_path)?;
    }
    output += t_out.elapsed();
    let wall = start.elapsed();
    let secs = wall.as_secs_f64().max(1e-9);
    let steps = engine.step_index() - step0;
    Ok(RunSummary {
        time: engine.time(),
        steps,
        interrupted,
        already_done: false,
        checkpoint: ck_path,
        speed: steps as f64 * n as f64 / secs,
        split: engine.timers().since(&timers0),
        output,
        wall,
        repaired,
        decomposition: engine.report(),
    })
}

/// The output folder of a run: held by a lock to the end, its log and
/// frames open.
struct Outputs {
    _lock: FolderLock,
    log: ScalarLog,
    frames: FrameWriter,
}

impl Outputs {
    fn open(opts: &RunOptions, cfg: &Config, engine: &impl Engine) -> Result<Outputs, String> {
        std::fs::create_dir_all(&opts.out)
            .map_err(|e| format!("cannot create {}: {e}", opts.out.display()))?;
        // Held to the end of the run: one job per folder.
        let lock = FolderLock::acquire(&opts.out)?;
        let mut comments = vec![
            format!("silo {}", env!("CARGO_PKG_VERSION")),
            format!("rate_per_min={}", cfg.discharge.rate_per_min),
            format!("dt={:e}", cfg.time.dt),
            format!("particles={}", engine.bed_len()),
        ];
        if !opts.sets.is_empty() {
            comments.push(format!(
                "branch of {} at t = {} s: --set {}",
                opts.restart.display(),
                engine.time(),
                opts.sets.join(" --set ")
            ));
        }
        // A run from step 0 (a packed bed) starts its outputs afresh, rows
        // at t = 0 included; a resumed one keeps what came before its
        // checkpoint.
        let keep_until = if engine.step_index() == 0 {
            f64::NEG_INFINITY
        } else {
            engine.time()
        };
        let log = ScalarLog::open(&opts.out.join("log.csv"), &comments, keep_until)?;
        let frames =
            FrameWriter::open(&opts.out.join("frames.h5"), cfg.geometry.depth, keep_until)?;
        Ok(Outputs {
            _lock: lock,
            log,
            frames,
        })
    }
}

fn write_frame(engine: &mut impl Engine, out: Option<&mut Outputs>) -> Result<(), String> {
    match out {
        Some(o) => engine.frame(&mut |t, step, p, f| o.frames.write(t, step, p, f)),
        None => engine.frame(&mut |_, _, _, _| Ok(())),
    }
}

/// The log flushed, then the checkpoint written atomically (collective).
fn save_checkpoint(
    engine: &impl Engine,
    cfg: &Config,
    out: Option<&mut Outputs>,
    path: &Path,
) -> Result<(), String> {
    let ck = engine.checkpoint(cfg);
    if let (Some(o), Some(ck)) = (out, ck) {
        o.log.flush()?;
        write_checkpoint(path, &ck).map_err(|e| e.to_string())?;
    }
    Ok(())
}
