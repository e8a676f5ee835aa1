//! What `silo pack` keeps of a pack that has not come to rest: the bed at
//! its last look at the speeds, in a settling checkpoint beside the output
//! (`OUT.settling.h5`, written atomically as every checkpoint), on a
//! signal, every `output.checkpoint_wall_interval` of wall time, and when
//! `packing.max_time` runs out. A pack of a full core takes hours; a killed
//! or failed one used to keep nothing. `silo pack --resume` goes on from it
//! bit for bit (`pack::resume`).

use crate::config::Config;
use crate::io::{write_checkpoint, Checkpoint};
use crate::math::Real;
use crate::pack::Keeper;
use crate::state::Settling;
use crate::step::Simulation;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Where `silo pack -o OUT` keeps a pack still settling: `OUT` with its
/// `.h5` (if any) replaced by `.settling.h5`, in the same folder.
pub fn kept_path(output: &Path) -> PathBuf {
    let name = output
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stem = name.strip_suffix(".h5").unwrap_or(&name);
    output.with_file_name(format!("{stem}.settling.h5"))
}

/// The settled bed's path for a pack resumed from `kept` with no `-o`:
/// `OUT.settling.h5` gives `OUT.h5`, `NAME.h5` gives `NAME.settled.h5`.
pub fn settled_path(kept: &Path) -> PathBuf {
    let name = kept
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    match name.strip_suffix(".settling.h5") {
        Some(stem) => kept.with_file_name(format!("{stem}.h5")),
        None => {
            let stem = name.strip_suffix(".h5").unwrap_or(&name);
            kept.with_file_name(format!("{stem}.settled.h5"))
        }
    }
}

/// Keeps a pack in its settling checkpoint (`kept_path`); on ranks every
/// call is collective and rank 0 writes.
pub struct FileKeeper<'a> {
    cfg_yaml: String,
    path: PathBuf,
    /// The `-o` of the pack, for the command that goes on.
    output: PathBuf,
    stop: &'a AtomicBool,
    every: Duration,
    since: Instant,
    /// Where the state last kept is, and its simulated time: this
    /// keeper's file, or on a resume the file resumed from until the
    /// first keep.
    pub kept: Option<(PathBuf, Real)>,
    /// A failure's message already says where the state was kept (`keep`).
    pub noted: bool,
}

impl<'a> FileKeeper<'a> {
    /// A keeper of the pack of `cfg` into `kept_path(output)`, which stops
    /// when `stop` is raised (a signal handler's flag); `kept`: the file
    /// and time of a kept state this pack resumes from.
    pub fn new(
        cfg: &Config,
        output: &Path,
        stop: &'a AtomicBool,
        kept: Option<(PathBuf, Real)>,
    ) -> Self {
        FileKeeper {
            cfg_yaml: cfg.to_yaml(),
            path: kept_path(output),
            output: output.to_path_buf(),
            stop,
            every: Duration::from_secs_f64(cfg.output.checkpoint_wall_interval),
            since: Instant::now(),
            kept,
            noted: false,
        }
    }

    /// The settling checkpoint's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The command that goes on from the kept state.
    pub fn resume_command(&self) -> String {
        format!(
            "silo pack --resume {} -o {}",
            self.path.display(),
            self.output.display()
        )
    }

    fn write(&mut self, bed: &Simulation, at: &Settling) -> Result<(), String> {
        // Collective: every rank gathers, rank 0 writes, all agree.
        let state = bed.whole_state();
        let failed = if bed.writes_files() {
            let mut ck = Checkpoint::new(self.cfg_yaml.clone(), state, bed.dt());
            ck.settling = Some(Settling {
                top: bed.scene().top(),
                ..*at
            });
            write_checkpoint(&self.path, &ck)
                .err()
                .map(|e| e.to_string())
        } else {
            None
        };
        if bed.agree_any(failed.is_some()) {
            return Err(failed.unwrap_or_else(|| {
                format!("rank 0 could not keep the pack in {}", self.path.display())
            }));
        }
        self.since = Instant::now();
        self.kept = Some((self.path.clone(), bed.time()));
        Ok(())
    }
}

impl Keeper for FileKeeper<'_> {
    fn look(&mut self, bed: &Simulation, at: &Settling) -> Result<bool, String> {
        let due = bed.agree_any(self.since.elapsed() >= self.every);
        let stop = bed.agree_any(self.stop.load(Ordering::Relaxed));
        if due || stop {
            self.write(bed, at)?;
        }
        Ok(stop)
    }

    fn keep(&mut self, bed: &Simulation, at: &Settling) -> Result<String, String> {
        self.write(bed, at)?;
        self.noted = true;
        Ok(format!(
            "the bed at t = {} s is kept in {}: go on with `{} --set packing.max_time=T`",
            bed.time(),
            self.path.display(),
            self.resume_command()
        ))
    }
}
