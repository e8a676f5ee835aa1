//! Files: the restart checkpoint (HDF5), the frames (HDF5 + XDMF, written
//! and read in `frames`), the scalar log (CSV), the coarse velocity fields
//! of `silo-tools field` (HDF5, `fields`), the run folder's lock
//! (`folder_lock`), and `describe`, the summary of
//! a checkpoint or frames file that `silo info` prints.
//!
//! HDF5 is called from one thread only: the library serialises every call
//! behind one global lock, so the physics keeps rayon and the output waits.
//! The file layouts are documented in `docs/checkpoint.md`.

mod checkpoint;
mod describe;
pub mod dump;
pub mod fields;
mod folder_lock;
pub mod frames;
mod h5;
mod input_file;
pub mod log;
pub mod out_path;
pub mod run_folder;
mod seal;

pub use checkpoint::{
    check_writable, read_checkpoint, reseal, write_checkpoint, Checkpoint, MAX_STEP, SCHEMA,
    SCHEMA_VERSION,
};
pub use describe::describe;
pub use fields::{FIELDS_SCHEMA, FIELDS_VERSION};
pub use folder_lock::{FolderLock, LOCK_FILE};
pub use frames::{FRAMES_SCHEMA, FRAMES_VERSION};
pub use h5::{
    waiting_for_lock, without_hdf5_file_locking, HDF5_LOCKING_VAR, READER_PATIENCE, WRITER_PATIENCE,
};
pub use input_file::{read_text, MAX_LOG_BYTES, MAX_YAML_BYTES};

use std::fmt;
use std::path::{Path, PathBuf};

/// What went wrong with a file, for callers that react differently
/// (for example, a missing checkpoint on a first start is not an error).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IoErrorKind {
    /// The file does not exist or cannot be opened by the OS.
    NotFound,
    /// Not an HDF5 file at all (no HDF5 signature).
    NotHdf5,
    /// An HDF5 file that the library cannot read: truncated or damaged.
    Damaged,
    /// A valid HDF5 file that is not of the expected schema.
    Foreign,
    /// The expected schema at a schema version this code does not read.
    Version,
    /// Missing fields, wrong types or shapes, inconsistent contents.
    Invalid,
    /// Writing failed (the previous file under the final name is untouched).
    Write,
}

/// A file error: the file and the problem, displayed as one line.
#[derive(Debug, Clone, PartialEq)]
pub struct IoError {
    pub path: PathBuf,
    pub kind: IoErrorKind,
    /// The problem, one line, without the file name.
    pub message: String,
}

impl IoError {
    pub(crate) fn new(path: &Path, kind: IoErrorKind, message: impl Into<String>) -> Self {
        // HDF5 and YAML messages can span lines; the report is one line.
        let message = message
            .into()
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .collect::<Vec<_>>()
            .join(" ");
        IoError {
            path: path.to_path_buf(),
            kind,
            message,
        }
    }
}

impl fmt::Display for IoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.message)
    }
}

impl std::error::Error for IoError {}
