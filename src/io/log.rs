//! The scalar log (CSV, spec section 3): one row every `log_interval` of
//! simulated time, flushed every few seconds of wall time. A restart cuts the
//! file back to the checkpoint's time and appends, so rows have no gap and
//! no duplicate.

use crate::diagnostics::Diagnostics;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Column names, in order. Columns are only ever added at the end, so that
/// the header of an older log is a prefix of this one: a run resumed on such
/// a log keeps writing the columns its header names (`LEGACY_COLUMNS`).
pub const COLUMNS: [&str; 17] = [
    "t",
    "mean_force",
    "mean_force_pp",
    "mean_force_wall",
    "mean_speed",
    "ke_trans",
    "ke_rot",
    "contacts_pp",
    "contacts_wall",
    "max_overlap_d",
    "removed",
    "inserted",
    "queued",
    "rebuilds",
    "mean_speed_bed",
    "mean_speed_free",
    "free",
];

/// How many of `COLUMNS` the logs before the speed's parts held.
pub const LEGACY_COLUMNS: usize = 14;

/// Flush at least this often.
const FLUSH_EVERY: Duration = Duration::from_secs(2);

/// An open scalar log.
pub struct ScalarLog {
    path: PathBuf,
    out: BufWriter<File>,
    last_flush: Instant,
    /// How many of `COLUMNS` each row holds: all, unless the run resumed
    /// on a log with an older header.
    columns: usize,
}

/// Recirculation and neighbour counters that go with a row.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Counters {
    pub removed: u64,
    pub inserted: u64,
    pub queued: u64,
    pub rebuilds: u64,
}

fn err(path: &Path, e: impl std::fmt::Display) -> String {
    format!("{}: {e}", path.display())
}

/// A `# key=value` comment of an existing log whose key this run sets to
/// another value (a log holds one run: rows at 600/min under a 6000/min
/// header would be misread), as a message.
fn setting_clash(line: &str, comments: &[String]) -> Option<String> {
    let (key, old) = line.trim_start_matches('#').trim().split_once('=')?;
    let new = comments
        .iter()
        .find_map(|c| c.split_once('=').filter(|(k, _)| *k == key))?
        .1;
    (new != old).then(|| {
        format!(
            "was written by a run with {key}={old}, and this one has {key}={new}: a log holds one run, so give this one another output folder (-o)"
        )
    })
}

/// How many of `COLUMNS` a header names, when it is one this build writes.
fn header_columns(header: &str) -> Option<usize> {
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    [COLUMNS.len(), LEGACY_COLUMNS]
        .into_iter()
        .find(|&k| names == COLUMNS[..k])
}

impl ScalarLog {
    /// Open `path` for a run resuming at time `t_resume`: a new file gets the
    /// comment lines and the header; an existing one is cut back after its
    /// last row with t <= t_resume (rows written after the checkpoint the run
    /// resumes from are dropped, they will be written again).
    pub fn open(path: &Path, comments: &[String], t_resume: f64) -> Result<ScalarLog, String> {
        let exists = path.exists();
        let mut file = super::out_path::open_output(
            path,
            OpenOptions::new()
                .create(true)
                .read(true)
                .write(true)
                .truncate(false),
        )?;
        if exists && t_resume == f64::NEG_INFINITY {
            // A run from the start: the old log, header included, goes.
            file.set_len(0).map_err(|e| err(path, e))?;
        }
        if exists && t_resume > f64::NEG_INFINITY {
            let mut keep: u64 = 0;
            let mut header = false;
            let mut columns = COLUMNS.len();
            let mut reader = BufReader::new(&mut file);
            let mut line = String::new();
            let mut offset: u64 = 0;
            loop {
                line.clear();
                let n = reader.read_line(&mut line).map_err(|e| err(path, e))?;
                if n == 0 {
                    break;
                }
                offset += n as u64;
                let text = line.trim_end();
                if text.starts_with('#') || text.is_empty() {
                    if let Some(clash) = setting_clash(text, comments) {
                        return Err(err(path, clash));
                    }
                    keep = offset;
                    continue;
                }
                if !header {
                    if !text.starts_with("t,") {
                        return Err(err(path, "exists but is not a silo scalar log"));
                    }
                    columns = header_columns(text).ok_or_else(|| {
                        err(
                            path,
                            format!(
                                "its header `{text}` is not one this build writes (`{}`, or its first {LEGACY_COLUMNS} columns): give this run another output folder (-o)",
                                COLUMNS.join(",")
                            ),
                        )
                    })?;
                    header = true;
                    keep = offset;
                    continue;
                }
                let t: f64 = match text.split(',').next().and_then(|v| v.parse().ok()) {
                    Some(t) => t,
                    None => break, // a row cut by a crash: drop it and what follows
                };
                if t > t_resume + 5e-10 || !line.ends_with('\n') {
                    break;
                }
                keep = offset;
            }
            drop(reader);
            file.set_len(keep).map_err(|e| err(path, e))?;
            file.seek(SeekFrom::End(0)).map_err(|e| err(path, e))?;
            let mut log = ScalarLog {
                path: path.to_path_buf(),
                out: BufWriter::new(file),
                last_flush: Instant::now(),
                columns,
            };
            if !header {
                log.write_header(comments)?;
            }
            Ok(log)
        } else {
            let mut log = ScalarLog {
                path: path.to_path_buf(),
                out: BufWriter::new(file),
                last_flush: Instant::now(),
                columns: COLUMNS.len(),
            };
            log.write_header(comments)?;
            Ok(log)
        }
    }

    fn write_header(&mut self, comments: &[String]) -> Result<(), String> {
        for c in comments {
            writeln!(self.out, "# {c}").map_err(|e| err(&self.path, e))?;
        }
        writeln!(self.out, "{}", COLUMNS[..self.columns].join(","))
            .map_err(|e| err(&self.path, e))?;
        self.flush()
    }

    /// Append one row; flushes when the last flush is a few seconds old.
    pub fn row(&mut self, t: f64, d: &Diagnostics, c: &Counters) -> Result<(), String> {
        write!(
            self.out,
            "{t},{:e},{:e},{:e},{:e},{:e},{:e},{},{},{:e},{},{},{},{}",
            d.mean_force,
            d.mean_force_pp,
            d.mean_force_wall,
            d.mean_speed,
            d.ke_trans,
            d.ke_rot,
            d.contacts_pp,
            d.contacts_wall,
            d.max_overlap_d,
            c.removed,
            c.inserted,
            c.queued,
            c.rebuilds
        )
        .map_err(|e| err(&self.path, e))?;
        if self.columns > LEGACY_COLUMNS {
            write!(
                self.out,
                ",{:e},{:e},{}",
                d.mean_speed_bed, d.mean_speed_free, d.free
            )
            .map_err(|e| err(&self.path, e))?;
        }
        writeln!(self.out).map_err(|e| err(&self.path, e))?;
        if self.last_flush.elapsed() >= FLUSH_EVERY {
            self.flush()?;
        }
        Ok(())
    }

    /// Write everything buffered to the file.
    pub fn flush(&mut self) -> Result<(), String> {
        self.last_flush = Instant::now();
        self.out.flush().map_err(|e| err(&self.path, e))
    }
}
