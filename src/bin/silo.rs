//! `silo`: pack a bed, run production, benchmark the step loop.

use clap::{Parser, Subcommand};
use silo::config::Config;
use silo::pack::{pack, PackStats};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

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
    /// Time the step loop on a settled bed: particle-steps per second.
    Bench {
        /// Scene input (YAML); the bed is packed first unless --bed is given.
        input: PathBuf,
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

fn run(cli: Cli) -> Result<(), String> {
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
            let (_bed, stats) = silo::threads::with_threads(cli.threads, || settle(&cfg))?;
            print_stats(&stats);
            println!(
                "(checkpoint {} not written: HDF5 output lands with the checkpoint module)",
                output.display()
            );
            Ok(())
        }
        Command::Bench {
            input,
            steps,
            repeats,
            warmup,
            thread_counts,
        } => {
            let cfg = load(&input)?;
            eprintln!("packing the bed of {} ...", input.display());
            let (bed, stats) = silo::threads::with_threads(cli.threads, || settle(&cfg))?;
            print_stats(&stats);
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
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("silo: {e}");
            ExitCode::FAILURE
        }
    }
}
