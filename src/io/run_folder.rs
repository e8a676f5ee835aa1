//! The run folder as a safe place: what `silo run` writes there is checked
//! before anything is made, nothing of another run is replaced without
//! `--overwrite`, and a refusal after the folder was touched takes back
//! what it made.
//!
//! The guarantees (docs/long-jobs.md, "What the run folder guarantees"):
//! - a fresh run into a folder that holds another run's checkpoint is
//!   refused, naming that checkpoint and its time, unless `--overwrite`;
//!   resuming the folder's own checkpoint is the normal way in;
//! - every file silo writes there is a regular file under its own name,
//!   never a link it did not make (`out_path`);
//! - a refusal that can be decided from the inputs is decided before the
//!   folder, its lock or a file is made ([`check`]); one that comes later
//!   removes what this run made ([`Made`]).

use super::out_path::{check_output, utf8, Existing};
use super::read_checkpoint;
use super::LOCK_FILE;
use std::path::{Path, PathBuf};

/// Every name silo writes in a run folder: the checkpoint and its
/// temporary, the log, the frames with their lock, sidecar and the
/// temporaries of both, the folder's lock.
pub const RUN_FILES: [&str; 9] = [
    "checkpoint.h5",
    "checkpoint.h5.tmp",
    "log.csv",
    "frames.h5",
    "frames.h5.lock",
    "frames.h5.rebuild",
    "frames.xmf",
    "frames.xmf.tmp",
    LOCK_FILE,
];

/// Where a run starts: the checkpoint's path and its state's (time, step)
/// and stored input.
pub struct Start<'a> {
    pub path: &'a Path,
    pub time: f64,
    pub step: u64,
    pub input: &'a str,
}

/// Check the run folder `dir` before anything is made in it, for a run
/// from `start`: the path is UTF-8 and a folder (or nothing yet), each
/// file silo writes there is nothing or a regular file, and the folder's
/// checkpoint is not replaced unless `overwrite` or the run starts from it
/// (the file, or a copy: the same state of the same input). A start from
/// anything else (a pack, another run, an earlier state of this one) would
/// cut the folder's log and frames back and lose its checkpoint.
pub fn check(dir: &Path, start: &Start, overwrite: bool) -> Result<(), String> {
    let restart = start.path;
    utf8(dir, "-o")?;
    match std::fs::metadata(dir) {
        Ok(m) if !m.is_dir() => {
            return Err(format!(
                "-o {}: exists and is not a folder (silo writes a run's checkpoint, log and frames into a folder)",
                dir.display()
            ))
        }
        Ok(_) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(format!("-o {}: cannot be looked at: {e}", dir.display())),
    }
    for name in RUN_FILES {
        check_output(&dir.join(name))?;
    }
    let own = dir.join("checkpoint.h5");
    if overwrite || !own.exists() || same_file(&own, restart) {
        return Ok(());
    }
    let what = match read_checkpoint(&own) {
        Ok(ck)
            if (ck.state.time, ck.state.step) == (start.time, start.step)
                && ck.config_yaml == start.input =>
        {
            return Ok(());
        }
        Ok(ck) => format!(
            "a run's checkpoint at t = {} s (step {})",
            ck.state.time, ck.state.step
        ),
        Err(e) => format!("a checkpoint ({e})"),
    };
    Err(format!(
        "-o {}: holds {what} in {}; a run from {} would replace it, its log and its frames. Resume it with --restart {}, give another -o, or add --overwrite",
        dir.display(),
        own.display(),
        restart.display(),
        own.display()
    ))
}

/// Whether two paths name one file (links followed: the input may be one).
fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

/// What a run made in its folder, taken back by [`Made::undo`] when a
/// refusal comes after the folder was touched: the files that were not
/// there before, then the folder itself if this run made it and it is
/// empty again.
#[derive(Debug)]
pub struct Made {
    dir: Option<PathBuf>,
    files: Vec<PathBuf>,
}

impl Made {
    /// Note what is absent in `dir` now (call before making anything).
    pub fn before(dir: &Path) -> Made {
        let dir_made = (!dir.exists()).then(|| dir.to_path_buf());
        let files = RUN_FILES
            .iter()
            .map(|n| dir.join(n))
            .filter(|p| matches!(check_output(p), Ok(Existing::Nothing)))
            .collect();
        Made {
            dir: dir_made,
            files,
        }
    }

    /// Remove what this run made (best effort: a refusal is being
    /// reported, and its message matters more than a leftover).
    pub fn undo(&self) {
        for f in self.files.iter().rev() {
            if matches!(check_output(f), Ok(Existing::Regular)) {
                let _ = std::fs::remove_file(f);
            }
        }
        if let Some(d) = &self.dir {
            let _ = std::fs::remove_dir(d);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undo_removes_what_the_run_made_and_keeps_what_was_there() {
        let root = std::env::temp_dir().join(format!("silo-made-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        // A folder this run makes: everything goes, the folder too.
        let fresh = root.join("fresh");
        let made = Made::before(&fresh);
        std::fs::create_dir_all(&fresh).unwrap();
        for name in ["log.csv", LOCK_FILE, "frames.h5"] {
            std::fs::write(fresh.join(name), "new").unwrap();
        }
        made.undo();
        assert!(!fresh.exists());
        // A folder with a log and a note of the user's: both stay.
        let old = root.join("old");
        std::fs::create_dir_all(&old).unwrap();
        std::fs::write(old.join("log.csv"), "old").unwrap();
        std::fs::write(old.join("notes.txt"), "mine").unwrap();
        let made = Made::before(&old);
        std::fs::write(old.join("log.csv"), "old").unwrap();
        std::fs::write(old.join("frames.h5"), "new").unwrap();
        made.undo();
        assert!(!old.join("frames.h5").exists());
        assert_eq!(std::fs::read_to_string(old.join("log.csv")).unwrap(), "old");
        assert_eq!(
            std::fs::read_to_string(old.join("notes.txt")).unwrap(),
            "mine"
        );
        let _ = std::fs::remove_dir_all(&root);
    }
}
