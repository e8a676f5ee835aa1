//! Small HDF5 helpers shared by the file formats: opening with a clear
//! diagnosis of what a bad file is, typed attributes, and datasets of rows
//! with a `units` attribute whose type and shape are checked on reading.

use super::{seal, IoError, IoErrorKind};
use hdf5::types::{FloatSize, IntSize, TypeDescriptor, VarLenUnicode};
use hdf5::{Dataset, Group, H5Type, Location};
use std::io::Read;
use std::path::Path;
use std::time::{Duration, Instant};

/// How long the frame writer of a running job waits for readers of its
/// file to let go of it.
pub const WRITER_PATIENCE: Duration = Duration::from_secs(60);

/// How long a reader waits for the writer of a running job's frames.
pub const READER_PATIENCE: Duration = Duration::from_secs(10);

/// The environment variable through which HDF5 (1.10.1 and later) turns
/// its own file locks off.
pub const HDF5_LOCKING_VAR: &str = "HDF5_USE_FILE_LOCKING";

/// Turn HDF5's file locking off for this process, unless the user set
/// `HDF5_USE_FILE_LOCKING` themselves. HDF5 locks a whole file for as long
/// as any process has it open, and refuses (never waits for) a locked
/// file: an h5py session left open on a running job's `frames.h5` would
/// stop the job at its next frame. silo's own writer and readers exclude
/// each other instead with a lock of their own beside the file, held only
/// while a frame is written or read (`frames::FrameLock`).
///
/// Call it first thing in `main`, while the process has one thread: it
/// sets an environment variable.
pub fn without_hdf5_file_locking() {
    if std::env::var_os(HDF5_LOCKING_VAR).is_none() {
        std::env::set_var(HDF5_LOCKING_VAR, "FALSE");
    }
}

/// An HDF5 error as one line a user can read: HDF5's I/O errors carry the
/// whole write call ("time = ..., file descriptor = 6, errno = 28, ...,
/// bytes actually written = 18446744073709551615, offset = 0"); this
/// keeps the failing call and the system's message ("No space left on
/// device").
pub fn brief(e: &dyn std::fmt::Display) -> String {
    let s = e.to_string().replace(['\n', '\r'], " ");
    let Some((head, detail)) = s.split_once(": time = ") else {
        return s.split_whitespace().collect::<Vec<_>>().join(" ");
    };
    let os = detail
        .split_once("error message = '")
        .and_then(|(_, m)| m.split_once('\''))
        .map(|(m, _)| m.trim());
    match os {
        Some(m) if !m.is_empty() => format!("{}: {m}", head.trim()),
        _ => head.trim().to_string(),
    }
}

/// Whether HDF5 refused a file because another process holds its lock.
fn is_lock_error(e: &hdf5::Error) -> bool {
    e.to_string().contains("unable to lock file")
}

/// `open` (the library's), retried while another process holds the file's
/// lock, for at most `patience`. HDF5 refuses a locked file at once rather
/// than waiting: without this, a reader of a running job's frames
/// (`silo info`, `silo-tools field`) that opened the file just as the job
/// appended a frame stopped the job. Other errors return at once.
pub fn waiting_for_lock<T>(
    patience: Duration,
    mut open: impl FnMut() -> hdf5::Result<T>,
) -> hdf5::Result<T> {
    let start = Instant::now();
    let mut pause = Duration::from_millis(2);
    loop {
        match open() {
            Err(e) if is_lock_error(&e) && start.elapsed() < patience => {
                std::thread::sleep(pause);
                pause = (2 * pause).min(Duration::from_millis(100));
            }
            done => return done,
        }
    }
}

/// The 8-byte signature that starts an HDF5 superblock.
const SIGNATURE: [u8; 8] = [0x89, b'H', b'D', b'F', b'\r', b'\n', 0x1a, b'\n'];

/// Whether the file holds an HDF5 signature where the library looks for one
/// (offset 0, then 512, 1024, 2048, ... for files with a user block).
fn has_signature(path: &Path) -> std::io::Result<bool> {
    let mut f = std::fs::File::open(path)?;
    let mut head = Vec::new();
    f.by_ref().take(1 << 16).read_to_end(&mut head)?;
    let mut at = 0usize;
    while at + 8 <= head.len() {
        if head[at..at + 8] == SIGNATURE {
            return Ok(true);
        }
        at = if at == 0 { 512 } else { 2 * at };
    }
    Ok(false)
}

/// Open an existing HDF5 file for reading, telling a missing file, a file
/// that is not HDF5 and a damaged (for example truncated) one apart. A
/// sealed file (a checkpoint) is checked against its seal first.
pub fn open(path: &Path) -> Result<hdf5::File, IoError> {
    // The library prints its error stack to stderr unless told not to; our
    // errors carry the message instead.
    hdf5::silence_errors(true);
    let meta = std::fs::metadata(path)
        .map_err(|e| IoError::new(path, IoErrorKind::NotFound, format!("cannot open: {e}")))?;
    if !meta.is_file() {
        return Err(IoError::new(
            path,
            IoErrorKind::NotFound,
            "cannot open: not a regular file",
        ));
    }
    if meta.len() == 0 {
        return Err(IoError::new(
            path,
            IoErrorKind::NotHdf5,
            "not an HDF5 file (empty file)",
        ));
    }
    match seal::check(path) {
        Ok(_) => {}
        Err(m) => return Err(IoError::new(path, IoErrorKind::Damaged, m)),
    }
    let signed = has_signature(path)
        .map_err(|e| IoError::new(path, IoErrorKind::NotFound, format!("cannot read: {e}")))?;
    if !signed {
        return Err(IoError::new(
            path,
            IoErrorKind::NotHdf5,
            "not an HDF5 file (no HDF5 signature)",
        ));
    }
    waiting_for_lock(READER_PATIENCE, || hdf5::File::open(path)).map_err(|e| {
        IoError::new(
            path,
            IoErrorKind::Damaged,
            format!(
                "damaged or truncated HDF5 file ({} bytes): {}",
                meta.len(),
                brief(&e)
            ),
        )
    })
}

/// Write a scalar attribute.
pub fn put_attr<T: H5Type>(loc: &Location, name: &str, value: &T) -> hdf5::Result<()> {
    loc.new_attr::<T>()
        .shape(())
        .create(name)?
        .write_scalar(value)
}

/// Write a scalar string attribute (variable-length UTF-8, as h5py writes).
pub fn put_str_attr(loc: &Location, name: &str, value: &str) -> hdf5::Result<()> {
    let v: VarLenUnicode = value
        .parse()
        .map_err(|e| hdf5::Error::from(format!("attribute {name}: {e}")))?;
    put_attr(loc, name, &v)
}

/// Read a scalar attribute; the message names the object and the attribute.
pub fn get_attr<T: H5Type>(loc: &Location, name: &str) -> Result<T, String> {
    let a = loc
        .attr(name)
        .map_err(|_| format!("{} has no attribute `{name}`", obj_name(loc)))?;
    if !a.is_scalar() {
        return Err(format!(
            "attribute `{name}` of {} is not a scalar (shape {:?})",
            obj_name(loc),
            a.shape()
        ));
    }
    a.read_scalar::<T>()
        .map_err(|e| format!("cannot read attribute `{name}` of {}: {e}", obj_name(loc)))
}

/// Read a scalar string attribute.
pub fn get_str_attr(loc: &Location, name: &str) -> Result<String, String> {
    get_attr::<VarLenUnicode>(loc, name).map(|s| s.as_str().to_owned())
}

fn obj_name(loc: &Location) -> String {
    let n = loc.name();
    if n == "/" {
        "the root group".to_owned()
    } else {
        n
    }
}

/// Create a new file in the HDF5 1.8 format (metadata blocks carry
/// checksums, unlike the default earliest format) with a user block of
/// [`USERBLOCK`] bytes at its start for the seal (see `seal.rs`).
/// Readable by HDF5 >= 1.8, h5py and h5dump.
pub fn create(path: &Path) -> hdf5::Result<hdf5::File> {
    use hdf5::file::LibraryVersion;
    hdf5::File::with_options()
        .with_fapl(|p| p.libver_bounds(LibraryVersion::V18, LibraryVersion::V18))
        .with_fcpl(|p| p.userblock(USERBLOCK as u64))
        .create(path)
}

/// Size of the user block that holds the seal, bytes (HDF5's smallest).
pub const USERBLOCK: usize = 512;

/// Write `data` as a dataset of shape `shape` (row-major) with a `units`
/// attribute.
pub fn put_data<T: H5Type>(
    g: &Group,
    name: &str,
    data: &[T],
    shape: &[usize],
    units: &str,
) -> hdf5::Result<Dataset> {
    let ds = g.new_dataset::<T>().shape(shape).create(name)?;
    if !data.is_empty() {
        ds.write_raw(data)?;
    }
    put_str_attr(&ds, "units", units)?;
    Ok(ds)
}

/// Write a scalar string dataset with a `units` attribute.
pub fn put_text(g: &Group, name: &str, text: &str, units: &str) -> hdf5::Result<Dataset> {
    let v: VarLenUnicode = text
        .parse()
        .map_err(|e| hdf5::Error::from(format!("dataset {name}: {e}")))?;
    let ds = g.new_dataset::<VarLenUnicode>().shape(()).create(name)?;
    ds.write_scalar(&v)?;
    put_str_attr(&ds, "units", units)?;
    Ok(ds)
}

/// Read a scalar string dataset.
pub fn get_text(g: &Group, name: &str) -> Result<String, String> {
    let ds = dataset(g, name)?;
    if !ds.is_scalar() {
        return Err(format!(
            "dataset {} is not a scalar string (shape {:?})",
            ds.name(),
            ds.shape()
        ));
    }
    ds.read_scalar::<VarLenUnicode>()
        .map(|s| s.as_str().to_owned())
        .map_err(|e| format!("cannot read dataset {} as a string: {e}", ds.name()))
}

/// Open a dataset; the message names its full path.
pub fn dataset(g: &Group, name: &str) -> Result<Dataset, String> {
    g.dataset(name).map_err(|_| {
        let parent = g.name();
        let sep = if parent.ends_with('/') { "" } else { "/" };
        format!("missing dataset {parent}{sep}{name}")
    })
}

/// Open a group; the message names it.
pub fn group(g: &Group, name: &str) -> Result<Group, String> {
    g.group(name).map_err(|_| format!("missing group /{name}"))
}

/// The element types this module writes, to check a dataset against.
pub trait Stored: H5Type + Copy {
    const DESCRIPTOR: TypeDescriptor;
    const NAME: &'static str;
}

impl Stored for f64 {
    const DESCRIPTOR: TypeDescriptor = TypeDescriptor::Float(FloatSize::U8);
    const NAME: &'static str = "f64";
}

impl Stored for u32 {
    const DESCRIPTOR: TypeDescriptor = TypeDescriptor::Unsigned(IntSize::U4);
    const NAME: &'static str = "u32";
}

impl Stored for u64 {
    const DESCRIPTOR: TypeDescriptor = TypeDescriptor::Unsigned(IntSize::U8);
    const NAME: &'static str = "u64";
}

impl Stored for u8 {
    const DESCRIPTOR: TypeDescriptor = TypeDescriptor::Unsigned(IntSize::U1);
    const NAME: &'static str = "u8";
}

/// Read dataset `name` of `T` (exactly that element type, any byte order:
/// no lossy conversion) whose shape is `rows` x `cols` (`cols` = None: a
/// 1-D dataset); `rows` = None accepts any row count. Returns the data in
/// row-major order and the row count.
pub fn get_rows<T: Stored>(
    g: &Group,
    name: &str,
    rows: Option<usize>,
    cols: Option<usize>,
) -> Result<(Vec<T>, usize), String> {
    let ds = dataset(g, name)?;
    let path = ds.name();
    let dtype = ds
        .dtype()
        .and_then(|t| t.to_descriptor())
        .map_err(|e| format!("cannot read the type of dataset {path}: {e}"))?;
    if dtype != T::DESCRIPTOR {
        return Err(format!(
            "dataset {path} holds {dtype}, expected {}",
            T::NAME
        ));
    }
    let shape = ds.shape();
    let want = |r: String| match cols {
        Some(c) => format!("[{r}, {c}]"),
        None => format!("[{r}]"),
    };
    let ok_rank = shape.len() == if cols.is_some() { 2 } else { 1 };
    let ok_cols = cols.is_none_or(|c| shape.get(1) == Some(&c));
    let ok_rows = rows.is_none_or(|r| shape.first() == Some(&r));
    if !(ok_rank && ok_cols && ok_rows) {
        let r = rows.map_or("N".to_owned(), |r| r.to_string());
        return Err(format!(
            "dataset {path} has shape {shape:?}, expected {}",
            want(r)
        ));
    }
    let data = ds
        .read_raw::<T>()
        .map_err(|e| format!("cannot read dataset {path}: {e}"))?;
    Ok((data, shape[0]))
}

/// Check the root `schema` and `schema_version` attributes: the version,
/// one of `versions`.
pub fn check_schema(
    path: &Path,
    file: &hdf5::File,
    schema: &str,
    versions: &[u32],
) -> Result<u32, IoError> {
    let found = file.attr_names().map_err(|e| {
        IoError::new(
            path,
            IoErrorKind::Damaged,
            format!("cannot list the root attributes: {e}"),
        )
    })?;
    if !found.iter().any(|a| a == "schema") {
        return Err(IoError::new(
            path,
            IoErrorKind::Foreign,
            format!("an HDF5 file but not a {schema} file (no root attribute `schema`)"),
        ));
    }
    let got = get_str_attr(file, "schema").map_err(|m| {
        IoError::new(
            path,
            IoErrorKind::Foreign,
            format!("not a {schema} file: {m}"),
        )
    })?;
    if got != schema {
        return Err(IoError::new(
            path,
            IoErrorKind::Foreign,
            format!("a \"{got}\" file, not a {schema} file"),
        ));
    }
    let v: u32 = get_attr(file, "schema_version")
        .map_err(|m| IoError::new(path, IoErrorKind::Invalid, m))?;
    if !versions.contains(&v) {
        let read = match versions {
            [one] => format!("version {one} only"),
            _ => format!(
                "versions {}",
                versions
                    .iter()
                    .map(u32::to_string)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        };
        return Err(IoError::new(
            path,
            IoErrorKind::Version,
            format!(
                "{schema} schema version {v}; this build of silo {} reads {read}",
                env!("CARGO_PKG_VERSION")
            ),
        ));
    }
    Ok(v)
}
