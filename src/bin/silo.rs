//! `silo`: pack a bed, run production, benchmark the step loop.

use clap::{Parser, Subcommand};
use signal_hook::consts::{SIGINT, SIGTERM, SIGUSR1};
use silo::config::Config;
use silo::io::{describe, read_checkpoint, write_checkpoint, Checkpoint};
use silo::pack::{pack, PackStats};
use silo::run::{run, RunOptions};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

#[derive(Parser)]
#[command(
    name = "silo",
    version,
    about = "Discrete-element simulation of dense granular flow in silos"
)]
struct Cli {
    /// Threads for the force loops (0 = one per core).
    #[arg(long, global = true, default_value_t = 0)]
    threads: usize,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Build the random initial bed: place, settle under gravity, report.
    Pack {
        /// Scene input (YAML).
        input: PathBuf,
        /// Checkpoint to write.
        #[arg(short, long, default_value = "pack.h5")]
        output: PathBuf,
        /// Seed of the random placement (default: the input's `seed`).
        #[arg(long)]
        seed: Option<u64>,
    },
    /// Production from a checkpoint: recirculation, log, frames, checkpoints.
    Run {
        /// Checkpoint to start from (`silo pack` output or a run's checkpoint.h5).
        #[arg(long)]
        restart: PathBuf,
        /// Output directory (default: runs/r<rate>).
        #[arg(short, long)]
        out: Option<PathBuf>,
        /// Discharge rate R_d, particles per minute (default: the input's).
        #[arg(long)]
        rate: Option<f64>,
        /// Simulated time to stop at, s (default: the input's end_time).
        #[arg(long)]
        until: Option<f64>,
        /// Wall-clock limit, s: checkpoint and exit 0 when reached.
        #[arg(long)]
        wall_limit: Option<f64>,
    },
    /// Print what a checkpoint or frames file holds.
    Info {
        /// An HDF5 file written by silo.
        file: PathBuf,
    },
    /// Time the step loop on a settled bed: particle-steps per second.
    Bench {
        /// Scene input (YAML); the bed is packed first unless --bed is given.
        input: PathBuf,
        /// A packed bed (checkpoint) to time instead of packing one.
        #[arg(long)]
        bed: Option<PathBuf>,
        /// Steps per timed repeat.
        #[arg(long, default_value_t = 2000)]
        steps: u64,
        /// Timed repeats (the median is reported).
        #[arg(long, default_value_t = 5)]
        repeats: usize,
        /// Untimed steps before timing.
        #[arg(long, default_value_t = 200)]
        warmup: u64,
        /// Thread counts to time, comma separated.
        #[arg(long, value_delimiter = ',', default_values_t = vec![1usize, 2])]
        thread_counts: Vec<usize>,
    },
}

fn load(path: &Path) -> Result<Config, String> {
    let cfg = Config::from_file(path).map_err(|e| e.to_string())?;
    for w in cfg.warnings() {
        eprintln!("warning: {w}");
    }
    Ok(cfg)
}

fn print_stats(s: &PackStats) {
    println!("bulk solid fraction     {:.4}", s.bulk_fraction);
    println!("bed height              {:.4} m", s.bed_height);
    println!("mean coordination (p-p) {:.3}", s.coordination);
    println!("max overlap / d         {:.4e}", s.max_overlap_d);
    println!(
        "settling time           {:.3} s simulated, {:.1} s wall ({} steps)",
        s.settle_time, s.wall_time, s.steps
    );
}

fn settle(cfg: &Config) -> Result<(silo::step::Simulation, PackStats), String> {
    let mut last = std::time::Instant::now();
    pack(cfg, |t, mean, max| {
        if last.elapsed().as_secs_f64() > 2.0 {
            eprintln!("packing: t = {t:.2} s, mean speed {mean:.2e} m/s, max {max:.2e} m/s");
            last = std::time::Instant::now();
        }
    })
    .map_err(|e| e.to_string())
}

fn dispatch(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Pack {
            input,
            output,
            seed,
        } => {
            let mut cfg = load(&input)?;
            if let Some(s) = seed {
                cfg.seed = s;
            }
            let (bed, stats) = silo::threads::with_threads(cli.threads, || settle(&cfg))?;
            print_stats(&stats);
            let mut ck = Checkpoint::from_simulation(&cfg, &bed);
            ck.pack_stats = Some(stats);
            write_checkpoint(&output, &ck).map_err(|e| e.to_string())?;
            println!("wrote {}", output.display());
            Ok(())
        }
        Command::Run {
            restart,
            out,
            rate,
            until,
            wall_limit,
        } => {
            let out = match out {
                Some(o) => o,
                None => {
                    // A run's own checkpoint continues in its directory.
                    let is_run_dir = restart.file_name().is_some_and(|f| f == "checkpoint.h5");
                    match (is_run_dir, restart.parent()) {
                        (true, Some(dir)) => dir.to_path_buf(),
                        _ => PathBuf::from(format!(
                            "runs/r{}",
                            rate.map(|r| r.to_string())
                                .unwrap_or_else(|| "input".into())
                        )),
                    }
                }
            };
            let stop = Arc::new(AtomicBool::new(false));
            for sig in [SIGTERM, SIGINT, SIGUSR1] {
                signal_hook::flag::register(sig, Arc::clone(&stop))
                    .map_err(|e| format!("cannot install a signal handler: {e}"))?;
            }
            let opts = RunOptions {
                restart: restart.clone(),
                out,
                rate,
                until,
                wall_limit,
            };
            let tty = std::io::stderr().is_terminal();
            let bar = tty.then(|| {
                let b = indicatif::ProgressBar::new(1000);
                b.set_style(
                    indicatif::ProgressStyle::with_template("{bar:40} t = {msg} eta {eta}")
                        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
                b
            });
            let mut last_line = std::time::Instant::now();
            let summary = silo::threads::with_threads(cli.threads, || {
                run(&opts, &stop, |t, until, speed| {
                    if let Some(b) = &bar {
                        b.set_position((1000.0 * t / until.max(1e-12)) as u64);
                        b.set_message(format!("{t:.3} / {until} s, {speed:.3e} particle-steps/s"));
                    } else if last_line.elapsed().as_secs_f64() >= 10.0 {
                        eprintln!("t = {t:.3} / {until} s, {speed:.3e} particle-steps/s");
                        last_line = std::time::Instant::now();
                    }
                })
            });
            if let Some(b) = &bar {
                b.finish_and_clear();
            }
            let s = summary?;
            println!(
                "t = {:.4} s after {} steps at {:.3e} particle-steps/s; checkpoint {}",
                s.time,
                s.steps,
                s.speed,
                s.checkpoint.display()
            );
            if s.interrupted {
                println!(
                    "stopped early; resume with: silo run --restart {}",
                    s.checkpoint.display()
                );
            }
            Ok(())
        }
        Command::Info { file } => {
            print!("{}", describe(&file).map_err(|e| e.to_string())?);
            Ok(())
        }
        Command::Bench {
            input,
            bed,
            steps,
            repeats,
            warmup,
            thread_counts,
        } => {
            let cfg = load(&input)?;
            let bed = match bed {
                Some(path) => {
                    let ck = read_checkpoint(&path).map_err(|e| e.to_string())?;
                    let scene = silo::step::scene_of(&cfg).map_err(|e| e.to_string())?;
                    silo::step::Simulation::resume(&cfg, scene, ck.state, cfg.time.dt)
                }
                None => {
                    eprintln!("packing the bed of {} ...", input.display());
                    let (bed, stats) = silo::threads::with_threads(cli.threads, || settle(&cfg))?;
                    print_stats(&stats);
                    bed
                }
            };
            println!("\n{} particles, dt = {:e} s, {steps} steps x {repeats} repeats after {warmup} warm-up steps", bed.particles.len(), bed.dt);
            println!(
                "{:>7} {:>14} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
                "threads",
                "p-steps/s",
                "pairs %",
                "walls %",
                "sums %",
                "integr %",
                "neigh %",
                "rebuilds"
            );
            let mut base = None;
            for &t in &thread_counts {
                let r = silo::bench::time_steps(&cfg, &bed, t, warmup, steps, repeats);
                let s = r.split;
                let total = (s.pairs + s.walls + s.sums + s.integrate + s.neighbor)
                    .as_secs_f64()
                    .max(1e-12);
                let pc = |d: std::time::Duration| 100.0 * d.as_secs_f64() / total;
                println!(
                    "{:>7} {:>14.4e} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9}",
                    t,
                    r.median,
                    pc(s.pairs),
                    pc(s.walls),
                    pc(s.sums),
                    pc(s.integrate),
                    pc(s.neighbor),
                    r.rebuilds
                );
                let b = *base.get_or_insert(r.median);
                if t != thread_counts[0] {
                    println!(
                        "        speed-up over {} thread(s): {:.2}x",
                        thread_counts[0],
                        r.median / b
                    );
                }
            }
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    match dispatch(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("silo: {e}");
            ExitCode::FAILURE
        }
    }
}
