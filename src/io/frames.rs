//! Frames (HDF5, one file per run, appended): every `frame_interval`, the
//! ids, positions, velocities, angular velocities and per-particle contact
//! force sums, one group per frame, with an XDMF sidecar for ParaView.
//! A restart drops the frames after the checkpoint's time and appends.
//!
//! This module is the one place that knows the layout: [`FrameWriter`]
//! writes it and [`open_frames`] reads it back, checked, for `silo info`
//! and `silo-tools field`.

use super::checkpoint::check_schema;
use super::h5::{
    dataset, get_attr, get_rows, group, open, put_attr, put_data, put_str_attr, waiting_for_lock,
    READER_PATIENCE, WRITER_PATIENCE,
};
use super::{IoError, IoErrorKind};
use crate::particles::Particles;
use std::fs::{File, OpenOptions, TryLockError};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Schema name and version of frames files.
pub const FRAMES_SCHEMA: &str = "silo-frames";
pub const FRAMES_VERSION: u32 = 1;

/// The names of the layout, shared by the writer, the sidecar and the reader.
const DEPTH: &str = "depth";
const FRAME_PREFIX: &str = "frame_";
const TIME: &str = "time";
const STEP: &str = "step";
const ID: &str = "id";
const POSITION: &str = "position";
const VELOCITY: &str = "velocity";
const ANGULAR_VELOCITY: &str = "angular_velocity";
const FORCE_SUM: &str = "force_sum";

/// silo's own lock on a frames file: `frames.h5.lock` beside it, taken
/// exclusive while the writer appends or trims frames and shared while a
/// reader opens the file or reads a frame, so that no silo reader sees a
/// frame half written. HDF5's own file locks are off (see
/// `h5::without_hdf5_file_locking`): they are held for as long as a file
/// is open, so a reader left open (h5py in a notebook) stopped the job.
/// A reader that does not know this lock (h5py) never blocks the writer;
/// it may see the last frame unfinished, and a reopen sees it whole.
struct FrameLock(File);

/// A held [`FrameLock`], released when dropped.
struct Held<'a>(&'a File);

impl Drop for Held<'_> {
    fn drop(&mut self) {
        let _ = self.0.unlock();
    }
}

impl FrameLock {
    fn path_of(frames: &Path) -> PathBuf {
        let mut p = frames.as_os_str().to_owned();
        p.push(".lock");
        PathBuf::from(p)
    }

    /// The writer's: the lock file is made if missing.
    fn for_writer(frames: &Path) -> Result<FrameLock, String> {
        let path = Self::path_of(frames);
        OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map(FrameLock)
            .map_err(|e| err(&path, e))
    }

    /// A reader's: none for a file without a lock file beside it (a copy,
    /// or a folder the reader may not write to); there is no writer to
    /// wait for then.
    fn for_reader(frames: &Path) -> Option<FrameLock> {
        File::open(Self::path_of(frames)).ok().map(FrameLock)
    }

    /// Take it, exclusive or shared, waiting at most `patience` (a silo
    /// process holds it for one frame's read or write).
    fn take(&self, exclusive: bool, patience: Duration) -> std::io::Result<Held<'_>> {
        let start = Instant::now();
        loop {
            let tried = if exclusive {
                self.0.try_lock()
            } else {
                self.0.try_lock_shared()
            };
            match tried {
                Ok(()) => return Ok(Held(&self.0)),
                Err(TryLockError::WouldBlock) if start.elapsed() < patience => {
                    std::thread::sleep(Duration::from_millis(5))
                }
                Err(TryLockError::WouldBlock) => {
                    return Err(std::io::Error::other(format!(
                        "another silo process held the frames lock for {} s",
                        patience.as_secs()
                    )))
                }
                Err(TryLockError::Error(e)) => return Err(e),
            }
        }
    }
}

/// The frame groups of `file` in the order they were written (their names
/// count up).
fn frame_names(file: &hdf5::File) -> hdf5::Result<Vec<String>> {
    let mut names = file.member_names()?;
    names.retain(|n| n.starts_with(FRAME_PREFIX));
    names.sort();
    Ok(names)
}

/// A frames file being appended to. The HDF5 file is opened for each frame
/// and closed after it, so a crash cannot leave it open mid-write except
/// during that one frame; silo's readers wait for the frame being written
/// ([`FrameLock`]), other readers never stop the writer.
pub struct FrameWriter {
    path: PathBuf,
    lock: FrameLock,
    /// (group name, time, particles) of every frame in the file.
    frames: Vec<(String, f64, usize)>,
    flat: Vec<f64>,
}

fn err(path: &Path, e: impl std::fmt::Display) -> String {
    format!("{}: {e}", path.display())
}

impl FrameWriter {
    /// Create `path`, or open it and drop the frames later than `t_resume`.
    pub fn open(path: &Path, depth: f64, t_resume: f64) -> Result<FrameWriter, String> {
        let mut frames = Vec::new();
        let lock = FrameLock::for_writer(path)?;
        let _held = lock
            .take(true, WRITER_PATIENCE)
            .map_err(|e| err(&FrameLock::path_of(path), e))?;
        if path.exists() {
            let file = waiting_for_lock(WRITER_PATIENCE, || hdf5::File::open_rw(path))
                .map_err(|e| err(path, e))?;
            check_schema(path, &file, FRAMES_SCHEMA, &[FRAMES_VERSION])
                .map_err(|e| e.to_string())?;
            // Unlike the reader, tolerant of a frame without datasets (a
            // crash while it was written): it is dropped or kept, not refused.
            for name in frame_names(&file).map_err(|e| err(path, e))? {
                let g = file.group(&name).map_err(|e| err(path, e))?;
                let t: f64 = get_attr(&g, TIME).map_err(|e| err(path, e))?;
                let n = g.dataset(ID).map(|d| d.size()).unwrap_or(0);
                if t > t_resume + 1e-9 {
                    drop(g);
                    file.unlink(&name).map_err(|e| err(path, e))?;
                } else {
                    frames.push((name, t, n));
                }
            }
        } else {
            let file = hdf5::File::create(path).map_err(|e| err(path, e))?;
            put_str_attr(&file, "schema", FRAMES_SCHEMA).map_err(|e| err(path, e))?;
            put_attr(&file, "schema_version", &FRAMES_VERSION).map_err(|e| err(path, e))?;
            put_attr(&file, DEPTH, &depth).map_err(|e| err(path, e))?;
        }
        drop(_held);
        Ok(FrameWriter {
            path: path.to_path_buf(),
            lock,
            frames,
            flat: Vec::new(),
        })
    }

    /// Append a frame (the particles at `time`, `step`, with each one's sum
    /// of contact-force magnitudes), then rewrite the XDMF sidecar.
    pub fn write(
        &mut self,
        time: f64,
        step: u64,
        p: &Particles,
        force_sum: &[f64],
    ) -> Result<(), String> {
        let path = self.path.clone();
        let e = |x: hdf5::Error| err(&path, x);
        let name = format!("{FRAME_PREFIX}{:06}", self.frames.len());
        let _held = self
            .lock
            .take(true, WRITER_PATIENCE)
            .map_err(|x| err(&FrameLock::path_of(&path), x))?;
        let file = waiting_for_lock(WRITER_PATIENCE, || hdf5::File::open_rw(&path)).map_err(e)?;
        let g = file.create_group(&name).map_err(e)?;
        put_attr(&g, TIME, &time).map_err(e)?;
        put_attr(&g, STEP, &step).map_err(e)?;
        let n = p.len();
        assert_eq!(force_sum.len(), n, "a force sum per particle");
        let ids: Vec<u64> = p.id.iter().map(|&i| i as u64).collect();
        put_data(&g, ID, &ids, &[n], "1").map_err(e)?;
        for (field, v, units) in [
            (POSITION, &p.pos, "m"),
            (VELOCITY, &p.vel, "m/s"),
            (ANGULAR_VELOCITY, &p.omega, "rad/s"),
        ] {
            self.flat.clear();
            self.flat.extend(v.iter().flat_map(|x| [x.x, x.y, x.z]));
            put_data(&g, field, &self.flat, &[n, 3], units).map_err(e)?;
        }
        put_data(&g, FORCE_SUM, force_sum, &[n], "N").map_err(e)?;
        drop(g);
        file.close().map_err(e)?;
        drop(_held);
        self.frames.push((name, time, n));
        self.write_xdmf()
    }

    fn write_xdmf(&self) -> Result<(), String> {
        let h5 = self
            .path
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mut x = String::from(
            "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n<Domain>\n<Grid Name=\"frames\" GridType=\"Collection\" CollectionType=\"Temporal\">\n",
        );
        for (name, t, n) in &self.frames {
            x += &format!(
                "<Grid Name=\"{name}\"><Time Value=\"{t}\"/>\n<Topology TopologyType=\"Polyvertex\" NumberOfElements=\"{n}\"/>\n<Geometry GeometryType=\"XYZ\"><DataItem Dimensions=\"{n} 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">{h5}:/{name}/{POSITION}</DataItem></Geometry>\n"
            );
            for (a, kind, dims) in [
                (VELOCITY, "Vector", format!("{n} 3")),
                (ANGULAR_VELOCITY, "Vector", format!("{n} 3")),
                (FORCE_SUM, "Scalar", format!("{n}")),
            ] {
                x += &format!("<Attribute Name=\"{a}\" AttributeType=\"{kind}\" Center=\"Node\"><DataItem Dimensions=\"{dims}\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">{h5}:/{name}/{a}</DataItem></Attribute>\n");
            }
            x += &format!("<Attribute Name=\"{ID}\" AttributeType=\"Scalar\" Center=\"Node\"><DataItem Dimensions=\"{n}\" NumberType=\"UInt\" Precision=\"8\" Format=\"HDF\">{h5}:/{name}/{ID}</DataItem></Attribute>\n</Grid>\n");
        }
        x += "</Grid>\n</Domain>\n</Xdmf>\n";
        let side = self.path.with_extension("xmf");
        let tmp = self.path.with_extension("xmf.tmp");
        std::fs::write(&tmp, x).map_err(|e| err(&tmp, e))?;
        std::fs::rename(&tmp, &side).map_err(|e| err(&side, e))
    }

    /// Frames in the file.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }
}

/// A frame as listed in a frames file.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameInfo {
    /// Group name, e.g. `frame_000724`.
    pub name: String,
    /// Simulated time, s.
    pub time: f64,
    /// Time step number.
    pub step: u64,
    /// Particles in the frame (rows of its `id`).
    pub particles: usize,
}

/// One frame's particles: the fields analysis reads (the angular
/// velocities and force sums are for ParaView).
#[derive(Debug, Clone)]
pub struct Frame {
    /// Where it came from.
    pub info: FrameInfo,
    /// Particle ids.
    pub id: Vec<u64>,
    /// Positions (x, y, z), m.
    pub position: Vec<[f64; 3]>,
    /// Velocities, m/s.
    pub velocity: Vec<[f64; 3]>,
}

/// An open frames file whose schema, version, depth and frame list are
/// checked; [`FramesFile::read`] reads a frame. The file stays open until
/// this is dropped; a running job's writer waits only while a frame is
/// read.
pub struct FramesFile {
    path: PathBuf,
    file: hdf5::File,
    lock: Option<FrameLock>,
    /// Depth of the bed (x extent), m.
    pub depth: f64,
    /// The frames in the order written (time increasing).
    pub frames: Vec<FrameInfo>,
}

/// Open a frames file and list its frames. Each failure is one line naming
/// the file and the problem, with the kind that the checkpoint reader gives
/// for it: missing, not HDF5, truncated or damaged, another schema, another
/// schema version, a missing or mistyped attribute or `id`.
pub fn open_frames(path: impl AsRef<Path>) -> Result<FramesFile, IoError> {
    let path = path.as_ref();
    let lock = FrameLock::for_reader(path);
    let held = lock
        .as_ref()
        .map(|l| l.take(false, READER_PATIENCE))
        .transpose()
        .map_err(|e| locked(path, e))?;
    let file = open(path)?;
    check_schema(path, &file, FRAMES_SCHEMA, &[FRAMES_VERSION])?;
    let invalid = |m: String| IoError::new(path, IoErrorKind::Invalid, m);
    let depth: f64 = get_attr(&file, DEPTH).map_err(invalid)?;
    let frames = list_frames(&file).map_err(invalid)?;
    drop(held);
    Ok(FramesFile {
        path: path.to_path_buf(),
        file,
        lock,
        depth,
        frames,
    })
}

/// The frames lock could not be had: named after the lock file.
fn locked(path: &Path, e: std::io::Error) -> IoError {
    let lock = FrameLock::path_of(path);
    IoError::new(
        path,
        IoErrorKind::NotFound,
        format!("{}: {e}", lock.display()),
    )
}

/// Name, time, step and particle count of every frame. Only the shape of
/// `id` is looked at, so listing a long run does not read its data.
fn list_frames(file: &hdf5::File) -> Result<Vec<FrameInfo>, String> {
    let names = frame_names(file).map_err(|e| format!("cannot list the frames: {e}"))?;
    names
        .into_iter()
        .map(|name| {
            let g = group(file, &name)?;
            let ids = dataset(&g, ID)?;
            let particles = match ids.shape()[..] {
                [n] => n,
                ref shape => {
                    return Err(format!(
                        "dataset {} has shape {shape:?}, expected [N]",
                        ids.name()
                    ))
                }
            };
            Ok(FrameInfo {
                time: get_attr(&g, TIME)?,
                step: get_attr(&g, STEP)?,
                name,
                particles,
            })
        })
        .collect()
}

impl FramesFile {
    /// The file's path, as opened.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The frame whose time is nearest `t` (the earlier one on a tie); an
    /// error when the file holds no frames.
    pub fn nearest(&self, t: f64) -> Result<&FrameInfo, IoError> {
        let mut frames = self.frames.iter();
        let first = frames.next().ok_or_else(|| {
            IoError::new(
                &self.path,
                IoErrorKind::Invalid,
                format!("holds no frames (no {FRAME_PREFIX}* groups)"),
            )
        })?;
        Ok(frames.fold(first, |best, f| {
            if (f.time - t).abs() < (best.time - t).abs() {
                f
            } else {
                best
            }
        }))
    }

    /// Read a listed frame's ids, positions and velocities, each checked for
    /// its type and for `info.particles` rows.
    pub fn read(&self, info: &FrameInfo) -> Result<Frame, IoError> {
        let _held = self
            .lock
            .as_ref()
            .map(|l| l.take(false, READER_PATIENCE))
            .transpose()
            .map_err(|e| locked(&self.path, e))?;
        let read = || -> Result<Frame, String> {
            let g = group(&self.file, &info.name)?;
            let n = Some(info.particles);
            let triples = |name: &str| {
                get_rows::<f64>(&g, name, n, Some(3))
                    .map(|(v, _)| v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
            };
            Ok(Frame {
                info: info.clone(),
                id: get_rows::<u64>(&g, ID, n, None)?.0,
                position: triples(POSITION)?,
                velocity: triples(VELOCITY)?,
            })
        };
        read().map_err(|m| IoError::new(&self.path, IoErrorKind::Invalid, m))
    }
}
