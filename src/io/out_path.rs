//! Output paths that stay where they are named. silo writes a file only as
//! a regular file under its own name: never through a symbolic link it did
//! not make (a link at `log.csv` or `checkpoint.h5.tmp` would carry the
//! data out of the run folder, a dangling one would create a file
//! elsewhere), never over a device, a FIFO or a folder. Input paths may be
//! links; output paths may not.
//!
//! Files silo opens itself are opened with `O_NOFOLLOW`, so a link made
//! between the check and the open still fails. Files HDF5 creates by name
//! are first made by [`fresh_file`] (`O_CREAT | O_EXCL | O_NOFOLLOW`: a new
//! regular file of this process) and then truncated by HDF5, and replace
//! their final name by a rename inside the folder, which replaces a link
//! rather than following it.

use std::fs::{File, OpenOptions};
use std::os::unix::fs::OpenOptionsExt;
use std::path::Path;

/// What stands at an output path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Existing {
    /// Nothing: the file will be made.
    Nothing,
    /// A regular file (not a link).
    Regular,
}

/// Refuse `path` as an output unless nothing is there or a regular file
/// is: a symbolic link (even to a regular file), a folder, a device, a
/// FIFO or a socket is named and refused.
pub fn check_output(path: &Path) -> Result<Existing, String> {
    let meta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Existing::Nothing),
        Err(e) => return Err(format!("{}: cannot be looked at: {e}", path.display())),
    };
    let kind = meta.file_type();
    if kind.is_symlink() {
        return Err(format!(
            "{}: is a symbolic link; silo writes no output through a link (it could lead out of the folder): remove it",
            path.display()
        ));
    }
    if !kind.is_file() {
        return Err(format!(
            "{}: exists and is {}, not a regular file; silo will not replace it: remove it or give another path",
            path.display(),
            kind_name(&meta)
        ));
    }
    Ok(Existing::Regular)
}

/// What a non-regular file is, in words.
fn kind_name(meta: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_dir() {
        "a folder"
    } else if t.is_symlink() {
        "a symbolic link"
    } else if t.is_char_device() || t.is_block_device() {
        "a device"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

/// Open an output file with `options` (create, append, ...) without
/// following a link at its name, refusing anything but a regular file.
pub fn open_output(path: &Path, options: &mut OpenOptions) -> Result<File, String> {
    check_output(path)?;
    options
        .custom_flags(libc::O_NOFOLLOW)
        .open(path)
        .map_err(|e| match e.raw_os_error() {
            Some(libc::ELOOP) => format!(
                "{}: is a symbolic link; silo writes no output through a link",
                path.display()
            ),
            _ => format!("{}: cannot create: {e}", path.display()),
        })
}

/// Create (or truncate) an output file for writing, as [`open_output`].
pub fn create_output(path: &Path) -> Result<File, String> {
    open_output(
        path,
        OpenOptions::new().write(true).create(true).truncate(true),
    )
}

/// Make `path` a new, empty regular file of this process, for HDF5 to
/// write by name: a stale temporary or a link there is removed first (the
/// link itself, never what it points to); a folder or other non-regular
/// file is refused.
pub fn fresh_file(path: &Path) -> Result<File, String> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_file() || m.file_type().is_symlink() => {
            std::fs::remove_file(path)
                .map_err(|e| format!("cannot remove the stale {}: {e}", path.display()))?;
        }
        Ok(m) => {
            return Err(format!(
                "cannot create {}: it exists and is {}, not a regular file; silo will not replace it: remove it",
                path.display(),
                kind_name(&m)
            ))
        }
        Err(_) => {}
    }
    OpenOptions::new()
        .write(true)
        .create_new(true)
        .custom_flags(libc::O_NOFOLLOW)
        .open(path)
        .map_err(|e| format!("cannot create {}: {e}", path.display()))
}

/// The path as UTF-8, which HDF5 and the run's messages need: a path that
/// is not is refused before anything is made.
pub fn utf8<'a>(path: &'a Path, what: &str) -> Result<&'a str, String> {
    path.to_str().ok_or_else(|| {
        format!(
            "{what} {}: is not valid UTF-8; give a path in UTF-8",
            path.display()
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("silo-outpath-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn links_folders_and_fifos_are_refused_and_regular_files_pass() {
        let d = scratch("check");
        let outside = d.join("outside");
        std::fs::write(&outside, "keep").unwrap();
        std::os::unix::fs::symlink(&outside, d.join("link")).unwrap();
        std::os::unix::fs::symlink(d.join("nowhere"), d.join("dangling")).unwrap();
        std::fs::create_dir(d.join("folder")).unwrap();
        let fifo = std::ffi::CString::new(d.join("fifo").to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path; mkfifo only makes a node.
        assert_eq!(unsafe { libc::mkfifo(fifo.as_ptr(), 0o600) }, 0);
        assert_eq!(check_output(&outside), Ok(Existing::Regular));
        assert_eq!(check_output(&d.join("none")), Ok(Existing::Nothing));
        for (name, says) in [
            ("link", "symbolic link"),
            ("dangling", "symbolic link"),
            ("folder", "a folder"),
            ("fifo", "a FIFO"),
        ] {
            let e = check_output(&d.join(name)).unwrap_err();
            assert!(e.contains(says), "{name}: {e}");
            let e = open_output(&d.join(name), OpenOptions::new().create(true).append(true))
                .unwrap_err();
            assert!(e.contains(says), "{name}: {e}");
        }
        assert_eq!(std::fs::read_to_string(&outside).unwrap(), "keep");
        assert!(!d.join("nowhere").exists());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_fresh_file_replaces_a_link_not_its_target() {
        let d = scratch("fresh");
        let outside = d.join("outside");
        std::fs::write(&outside, "keep").unwrap();
        let tmp = d.join("x.tmp");
        std::os::unix::fs::symlink(&outside, &tmp).unwrap();
        use std::io::Write;
        fresh_file(&tmp).unwrap().write_all(b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&outside).unwrap(), "keep");
        assert_eq!(std::fs::read_to_string(&tmp).unwrap(), "new");
        assert!(!std::fs::symlink_metadata(&tmp)
            .unwrap()
            .file_type()
            .is_symlink());
        std::fs::create_dir(d.join("dir.tmp")).unwrap();
        let e = fresh_file(&d.join("dir.tmp")).unwrap_err();
        assert!(e.contains("a folder"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
