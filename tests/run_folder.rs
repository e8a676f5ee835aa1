//! The output folder as a safe place (docs/long-jobs.md, "What the run
//! folder guarantees"): a finished run is never replaced without
//! `--overwrite`, no output is written through a link or over anything but
//! a regular file, a checkpoint missing a group it needs is refused by
//! name, and a refusal leaves nothing behind.

use silo::io::{read_checkpoint, reseal, write_checkpoint};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

const SILO: &str = env!("CARGO_BIN_EXE_silo");

const BED: &str = "geometry:
  depth: 0.04
  silo: {width: 0.12, height: 0.3, hopper_angle_deg: 30, orifice_width: 0.036}
particles: {count: 400, diameter: 0.012, density: 2500}
material: {stiffness: 1.0e4, restitution: 0.9, friction: 0.3}
time: {dt: 1.0e-5, end_time: 0.2}
discharge: {rate_per_min: 6000}
output: {log_interval: 1.0e-3, frame_interval: 0.05, checkpoint_interval: 0.05}
seed: 4
";

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("silo-folder-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn silo(args: &[&str]) -> Output {
    Command::new(SILO).args(args).output().unwrap()
}

fn ok(out: Output) -> Output {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A refused command: not successful, and one line on stderr that holds
/// `says`.
fn refused(out: Output, says: &str) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "accepted: {err}");
    assert!(err.contains(says), "wanted `{says}`: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    err
}

/// The packed bed shared by this file's tests.
fn pack() -> &'static Path {
    static PACK: OnceLock<PathBuf> = OnceLock::new();
    PACK.get_or_init(|| {
        let d = scratch("pack");
        std::fs::write(d.join("bed.yaml"), BED).unwrap();
        let p = d.join("pack.h5");
        ok(silo(&[
            "pack",
            d.join("bed.yaml").to_str().unwrap(),
            "-o",
            p.to_str().unwrap(),
        ]));
        p
    })
}

fn run(restart: &Path, out: &Path, until: &str, extra: &[&str]) -> Output {
    let mut a = vec![
        "--threads",
        "1",
        "run",
        "--restart",
        restart.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--until",
        until,
    ];
    a.extend_from_slice(extra);
    silo(&a)
}

/// Each entry of `dir` with its kind and, for a regular file, its bytes:
/// what "nothing changed" compares.
fn listing(dir: &Path) -> Option<Vec<(String, String, Vec<u8>)>> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .ok()?
        .map(|e| {
            let e = e.unwrap();
            let m = std::fs::symlink_metadata(e.path()).unwrap();
            let kind = format!("{:?}", m.file_type());
            let bytes = if m.is_file() {
                std::fs::read(e.path()).unwrap()
            } else {
                Vec::new()
            };
            (e.file_name().to_string_lossy().into_owned(), kind, bytes)
        })
        .collect();
    v.sort();
    Some(v)
}

#[test]
fn a_fresh_run_never_replaces_another_runs_checkpoint_without_overwrite() {
    let d = scratch("finished");
    let done = d.join("done");
    ok(run(pack(), &done, "0.1", &[]));
    let before = listing(&done);
    let err = refused(run(pack(), &done, "0.05", &[]), "--overwrite");
    assert!(
        err.contains("holds a run's checkpoint at t = 0.1 s (step 10000)"),
        "{err}"
    );
    assert_eq!(listing(&done), before, "the finished run was touched");
    // Another run's checkpoint, not only a pack, is refused the same way.
    let other = d.join("other");
    ok(run(pack(), &other, "0.02", &[]));
    refused(
        run(&other.join("checkpoint.h5"), &done, "0.05", &[]),
        "holds a run's checkpoint",
    );
    assert_eq!(listing(&done), before);
    // So is an earlier state of the folder's own run: it would cut the
    // log and frames back to it.
    let early = d.join("early");
    ok(run(pack(), &early, "0.05", &[]));
    let at = d.join("at-0.05.h5");
    std::fs::copy(early.join("checkpoint.h5"), &at).unwrap();
    ok(run(&early.join("checkpoint.h5"), &early, "0.08", &[]));
    let ahead = listing(&early);
    refused(run(&at, &early, "0.1", &[]), "at t = 0.08 s");
    assert_eq!(listing(&early), ahead);
    // A copy of the folder's checkpoint is the same state: it resumes.
    let copy = d.join("copy.h5");
    std::fs::copy(early.join("checkpoint.h5"), &copy).unwrap();
    ok(run(&copy, &early, "0.1", &[]));
    // Resuming the folder's own checkpoint is the way in.
    ok(run(&done.join("checkpoint.h5"), &done, "0.12", &[]));
    assert_eq!(
        read_checkpoint(done.join("checkpoint.h5"))
            .unwrap()
            .state
            .time,
        0.12
    );
    // --overwrite takes the risk: a new run from the pack.
    ok(run(pack(), &done, "0.05", &["--overwrite"]));
    let ck = read_checkpoint(done.join("checkpoint.h5")).unwrap();
    assert_eq!(ck.state.time, 0.05);
    let rows = std::fs::read_to_string(done.join("log.csv")).unwrap();
    assert_eq!(rows.lines().filter(|l| !l.starts_with('#')).count(), 52);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn no_output_is_written_through_a_link_or_over_a_file_that_is_not_silos() {
    let d = scratch("links");
    let outside = d.join("outside.txt");
    std::fs::write(&outside, "keep").unwrap();
    for name in [
        "checkpoint.h5.tmp",
        "log.csv",
        "frames.h5",
        "frames.h5.lock",
        "frames.xmf",
        ".silo-lock",
    ] {
        let dir = d.join(format!("run-{}", name.trim_start_matches('.')));
        std::fs::create_dir(&dir).unwrap();
        std::os::unix::fs::symlink(&outside, dir.join(name)).unwrap();
        let before = listing(&dir);
        refused(run(pack(), &dir, "0.01", &[]), "is a symbolic link");
        assert_eq!(listing(&dir), before, "{name}");
        assert_eq!(std::fs::read_to_string(&outside).unwrap(), "keep", "{name}");
    }
    // A dangling link: nothing is made where it points.
    let dir = d.join("dangling");
    std::fs::create_dir(&dir).unwrap();
    let nowhere = d.join("nowhere.h5");
    std::os::unix::fs::symlink(&nowhere, dir.join("frames.h5")).unwrap();
    refused(run(pack(), &dir, "0.01", &[]), "is a symbolic link");
    assert!(!nowhere.exists());

    // `silo pack -o`: a FIFO, a device (as root), a link, a file that is
    // not a silo checkpoint are refused and left as they were; a silo
    // checkpoint is replaced.
    std::fs::write(d.join("bed.yaml"), BED).unwrap();
    let bed = d.join("bed.yaml");
    let pack_to = |out: &Path| silo(&["pack", bed.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    let node = |name: &str, mode: libc::mode_t, dev: libc::dev_t| {
        let p = d.join(name);
        let c = std::ffi::CString::new(p.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path; mknod only makes a node.
        (unsafe { libc::mknod(c.as_ptr(), mode | 0o644, dev) } == 0).then_some(p)
    };
    let fifo = node("fifo", libc::S_IFIFO, 0).unwrap();
    refused(pack_to(&fifo), "is a FIFO");
    // /dev/null's numbers (1, 3); only root may make it.
    if let Some(dev) = node("device", libc::S_IFCHR, libc::makedev(1, 3)) {
        refused(pack_to(&dev), "is a device");
        use std::os::unix::fs::FileTypeExt;
        assert!(std::fs::symlink_metadata(&dev)
            .unwrap()
            .file_type()
            .is_char_device());
    }
    refused(pack_to(&outside), "is not a silo checkpoint");
    assert_eq!(std::fs::read_to_string(&outside).unwrap(), "keep");
    let link = d.join("link.h5");
    std::os::unix::fs::symlink(&outside, &link).unwrap();
    refused(pack_to(&link), "is a symbolic link");
    assert_eq!(std::fs::read_to_string(&outside).unwrap(), "keep");
    let again = d.join("again.h5");
    std::fs::copy(pack(), &again).unwrap();
    ok(pack_to(&again));
    let _ = std::fs::remove_dir_all(&d);
}

/// Edit a copy of `from` with the HDF5 library, then seal it again (as a
/// hand edit with h5py and `silo-tools reseal` would).
fn edited(from: &Path, to: &Path, edit: impl FnOnce(&hdf5::File)) {
    std::fs::copy(from, to).unwrap();
    let f = hdf5::File::open_rw(to).unwrap();
    edit(&f);
    f.close().unwrap();
    reseal(to).unwrap();
}

#[test]
fn a_checkpoint_without_a_group_its_schema_requires_is_refused_by_name() {
    let d = scratch("groups");
    let r = d.join("r");
    ok(run(pack(), &r, "0.02", &[]));
    let ck = r.join("checkpoint.h5");
    for (group, says) in [
        ("discharge", "the group /discharge is missing"),
        ("contacts", "contacts"),
        ("particles", "particles"),
    ] {
        let damaged = d.join(format!("no-{group}.h5"));
        edited(&ck, &damaged, |f| f.unlink(group).unwrap());
        let out = d.join(format!("out-{group}"));
        refused(run(&damaged, &out, "0.03", &[]), says);
        assert!(!out.exists(), "{group}: the refusal made {}", out.display());
        let info = silo(&["info", damaged.to_str().unwrap()]);
        assert!(!info.status.success(), "silo info read it whole");
    }
    // A packed bed has no recirculation yet: no /discharge is right there.
    assert!(read_checkpoint(pack()).unwrap().discharge.is_none());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_refusal_leaves_nothing_behind() {
    let d = scratch("nothing-left");
    // A state that is not finite: refused by field and particle.
    let nan = d.join("nan.h5");
    edited(pack(), &nan, |f| {
        let ds = f.dataset("particles/velocity").unwrap();
        let mut v: Vec<f64> = ds.read_raw().unwrap();
        v[4] = f64::NAN;
        ds.write_raw(&v).unwrap();
    });
    // A state overlapping beyond output.max_overlap_fraction already.
    let overlapping = d.join("overlap.h5");
    let mut ck = read_checkpoint(pack()).unwrap();
    let p = &mut ck.state.particles;
    let (a, b) = (p.pos[0], p.pos[1]);
    p.pos[1] = a + (b - a).normalize() * 0.012 * 0.8;
    write_checkpoint(&overlapping, &ck).unwrap();
    let mut odd = d.join("odd-").into_os_string().into_encoded_bytes();
    odd.push(0xff);
    let non_utf8 =
        PathBuf::from(<std::ffi::OsString as std::os::unix::ffi::OsStringExt>::from_vec(odd));
    for (restart, says) in [
        (&nan, "particles/velocity of particle id"),
        (&overlapping, "the stored state is unstable already"),
    ] {
        // Into a folder that is not there yet: it is not made.
        let fresh = d.join("fresh");
        refused(run(restart, &fresh, "0.01", &[]), says);
        assert!(!fresh.exists(), "{says}: made {}", fresh.display());
        // Into an empty folder: it stays empty.
        let empty = d.join("empty");
        std::fs::create_dir_all(&empty).unwrap();
        refused(run(restart, &empty, "0.01", &[]), says);
        assert_eq!(listing(&empty), Some(Vec::new()), "{says}");
    }
    let mut a: Vec<&str> = vec!["--threads", "1", "run", "--restart"];
    a.push(pack().to_str().unwrap());
    let out = Command::new(SILO)
        .args(&a)
        .arg("-o")
        .arg(&non_utf8)
        .args(["--until", "0.01"])
        .output()
        .unwrap();
    refused(out, "is not valid UTF-8");
    assert!(!non_utf8.exists());
    // Folders where silo's files go: the run is refused before the work,
    // and the folder is as it was.
    for name in ["log.csv", "checkpoint.h5.tmp", "frames.h5"] {
        let dir = d.join(format!("blocked-{name}"));
        std::fs::create_dir_all(dir.join(name)).unwrap();
        let before = listing(&dir);
        let t0 = std::time::Instant::now();
        refused(run(pack(), &dir, "0.2", &[]), "is a folder");
        assert!(
            t0.elapsed().as_secs_f64() < 5.0,
            "{name}: found after the compute"
        );
        assert_eq!(listing(&dir), before, "{name}");
    }
    let _ = std::fs::remove_dir_all(&d);
}
