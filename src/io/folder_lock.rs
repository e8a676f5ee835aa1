//! One job per run folder: an exclusive lock on `OUT/.silo-lock`, held for
//! the whole run. Two `silo run -o SAME` jobs would otherwise truncate each
//! other's log and frames (and a SLURM job whose batch shell died could
//! leave an orphan writing into the folder its successor uses).
//!
//! The lock is an advisory `flock`-style lock on an open file (std's
//! `File::try_lock`): the kernel drops it when the process ends, however it
//! ends, so a killed job never leaves a stale lock behind. The file's text
//! names the holder (pid and host) for the refusal message; it is
//! only a label, the lock itself is what counts. On NFS the lock is as good
//! as the server's lock manager (Linux maps it to an NFS lock).

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// Name of the lock file inside a run folder.
pub const LOCK_FILE: &str = ".silo-lock";

/// A held run-folder lock; released when dropped (or when the process
/// ends).
#[derive(Debug)]
pub struct FolderLock {
    _file: File,
    path: PathBuf,
}

impl FolderLock {
    /// Take the folder's lock, or refuse with a message naming the job
    /// that holds it.
    pub fn acquire(dir: &Path) -> Result<FolderLock, String> {
        let path = dir.join(LOCK_FILE);
        let mut file = super::out_path::open_output(
            &path,
            OpenOptions::new()
                .create(true)
                .truncate(false)
                .read(true)
                .write(true),
        )
        .map_err(|e| format!("cannot open the run folder's lock: {e}"))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                let holder = holder.trim();
                let holder = if holder.is_empty() {
                    "another process (it has not written its name yet)".to_string()
                } else {
                    holder.to_string()
                };
                return Err(format!(
                    "{} is in use by another silo job: {holder}. Two jobs in one folder would overwrite each other's log and frames: wait for it, stop it, or give this run another -o",
                    dir.display()
                ));
            }
            Err(TryLockError::Error(e)) => {
                return Err(format!(
                    "cannot lock the run folder {} ({}): {e}",
                    dir.display(),
                    path.display()
                ))
            }
        }
        let label = format!(
            "silo run, pid {} on host {}\n",
            std::process::id(),
            host_name()
        );
        let labelled = file
            .set_len(0)
            .and_then(|_| file.seek(SeekFrom::Start(0)))
            .and_then(|_| file.write_all(label.as_bytes()))
            .and_then(|_| file.flush());
        labelled.map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        Ok(FolderLock { _file: file, path })
    }

    /// The lock file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// This machine's name, as the kernel has it (Linux), or from the
/// environment elsewhere.
fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}
