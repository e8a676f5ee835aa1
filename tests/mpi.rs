//! `silo` on MPI ranks (feature `mpi`, Open MPI's `mpirun` on the PATH;
//! `tools/test.sh` installs it): 1 to 4 ranks give the bits of one process
//! in the log, the checkpoint and the frames; spheres move between ranks,
//! recirculated ones among them; a checkpoint of 2 ranks restarts on 3 and
//! on threads; a signal stops every rank at one step; a rank that dies ends
//! the job; launches that cannot work are refused with a clear error. The
//! rank counts oversubscribe this machine's cores.
//!
//! Without the feature, only the refusal of a launch under mpirun is
//! tested.

use std::process::Command;

const SILO: &str = env!("CARGO_BIN_EXE_silo");

/// Without the feature, K > 1 ranks would each run the whole job over the
/// same folder: the launch is refused before anything is read.
#[cfg(not(feature = "mpi"))]
#[test]
fn a_build_without_mpi_refuses_to_run_as_ranks() {
    let out = Command::new(SILO)
        .args(["run", "--restart", "no-such.h5"])
        .env("OMPI_COMM_WORLD_SIZE", "2")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("2 MPI ranks") && err.contains("--features mpi"),
        "{err}"
    );
    let out = Command::new(SILO)
        .args(["info", "no-such.h5"])
        .env("OMPI_COMM_WORLD_SIZE", "1")
        .output()
        .unwrap();
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("no-such.h5"),
        "one rank is one process: it runs"
    );
}

#[cfg(feature = "mpi")]
mod ranks {
    use super::*;
    use silo::io::frames::open_frames;
    use silo::io::{read_checkpoint, Checkpoint};
    use std::path::{Path, PathBuf};
    use std::process::Output;
    use std::sync::OnceLock;
    use std::time::{Duration, Instant};

    const INPUT: &str = "geometry:
  depth: 0.04
  silo: {width: 0.12, height: 0.3, hopper_angle_deg: 30, orifice_width: 0.036}
particles: {count: 300, diameter: 0.012, density: 2500}
material: {stiffness: 1.0e4, restitution: 0.9, friction: 0.3}
time: {dt: 1.0e-5, end_time: 5.0}
discharge: {rate_per_min: 6000}
sum_order: canonical
output: {log_interval: 1.0e-3, frame_interval: 0.01, checkpoint_interval: 0.05}
seed: 5
";

    fn dir(name: &str) -> PathBuf {
        let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
            .join("mpi")
            .join(name);
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// The output of a command that must fail, stdout and stderr.
    fn failed(out: Output, what: &str) -> String {
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(!out.status.success(), "{what} did not fail: {text}");
        text
    }

    fn ok(out: Output, what: &str) -> String {
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(out.status.success(), "{what} failed: {text}");
        text
    }

    /// The packed bed, once for all tests.
    fn pack() -> &'static Path {
        static PACK: OnceLock<PathBuf> = OnceLock::new();
        PACK.get_or_init(|| {
            let d = dir("pack");
            let input = d.join("small.yaml");
            std::fs::write(&input, INPUT).unwrap();
            let pack = d.join("pack.h5");
            let out = Command::new(SILO)
                .args(["--threads", "1", "pack"])
                .arg(&input)
                .arg("-o")
                .arg(&pack)
                .output()
                .unwrap();
            ok(out, "silo pack");
            pack
        })
    }

    fn mpirun(k: usize) -> Command {
        let mut c = Command::new("mpirun");
        c.args(["--oversubscribe", "--allow-run-as-root", "-n"])
            .arg(k.to_string())
            .arg(SILO)
            .args(["--threads", "1"]);
        c
    }

    fn threads(t: usize) -> Command {
        let mut c = Command::new(SILO);
        c.args(["--threads", &t.to_string()]);
        c
    }

    /// `silo run --restart from -o out --until until` through `cmd`.
    fn run(mut cmd: Command, from: &Path, out: &Path, until: f64) -> String {
        let o = cmd
            .arg("run")
            .arg("--restart")
            .arg(from)
            .arg("-o")
            .arg(out)
            .args(["--until", &until.to_string()])
            .output()
            .unwrap_or_else(|e| panic!("cannot start mpirun ({e}): install openmpi-bin"));
        ok(o, &format!("run to {until} s in {}", out.display()))
    }

    /// The log's rows, without the neighbour-build count (each rank builds
    /// its own lists when it needs to: bookkeeping, not physics).
    fn log_rows(dir: &Path, from: f64) -> Vec<String> {
        let text = std::fs::read_to_string(dir.join("log.csv")).unwrap();
        let header = text.lines().find(|l| l.starts_with("t,")).unwrap();
        let builds = header.split(',').position(|c| c == "rebuilds").unwrap();
        text.lines()
            .filter(|l| !l.starts_with('#') && !l.starts_with('t'))
            .filter(|l| l.split(',').next().unwrap().parse::<f64>().unwrap() >= from)
            .map(|l| {
                let fields: Vec<&str> = l
                    .split(',')
                    .enumerate()
                    .filter(|&(k, _)| k != builds)
                    .map(|(_, f)| f)
                    .collect();
                fields.join(",")
            })
            .collect()
    }

    /// Every sphere's bits by id: position, velocity, spin, force, torque,
    /// passes; the open contacts with their springs; time, step and the
    /// recirculation with its generator.
    fn assert_same_bed(a: &Checkpoint, b: &Checkpoint, what: &str) {
        let key = |c: &Checkpoint| {
            let p = &c.state.particles;
            let mut rows: Vec<(u32, Vec<u64>)> = (0..p.len())
                .map(|k| {
                    let mut bits: Vec<u64> =
                        [p.pos[k], p.vel[k], p.omega[k], p.force[k], p.torque[k]]
                            .iter()
                            .flat_map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
                            .collect();
                    bits.push(p.passes[k] as u64);
                    (p.id[k], bits)
                })
                .collect();
            rows.sort();
            let mut pairs: Vec<_> = c
                .state
                .history
                .pairs
                .iter()
                .map(|&(i, j, s)| (i, j, [s.x, s.y, s.z].map(f64::to_bits)))
                .collect();
            pairs.sort();
            let mut walls: Vec<_> = c
                .state
                .history
                .walls
                .iter()
                .map(|&(i, f, s)| (i, f, [s.x, s.y, s.z].map(f64::to_bits)))
                .collect();
            walls.sort();
            (rows, pairs, walls)
        };
        let (ka, kb) = (key(a), key(b));
        let differ = ka.0.iter().zip(&kb.0).filter(|(x, y)| x != y).count();
        assert_eq!(differ, 0, "{what}: {differ} spheres differ");
        assert!(ka.1 == kb.1, "{what}: the particle contacts differ");
        assert!(ka.2 == kb.2, "{what}: the wall contacts differ");
        assert_eq!(
            (a.state.time.to_bits(), a.state.step),
            (b.state.time.to_bits(), b.state.step),
            "{what}: time"
        );
        assert_eq!(a.discharge, b.discharge, "{what}: recirculation");
    }

    fn checkpoint(dir: &Path) -> Checkpoint {
        checkpoint_at(&dir.join("checkpoint.h5"))
    }

    fn checkpoint_at(path: &Path) -> Checkpoint {
        read_checkpoint(path).unwrap()
    }

    /// The last frame's ids, positions and velocities, by id.
    fn last_frame(dir: &Path) -> Vec<(u64, [u64; 6])> {
        let f = open_frames(dir.join("frames.h5")).unwrap();
        let fr = f.read(f.frames.last().unwrap()).unwrap();
        let mut rows: Vec<_> = (0..fr.id.len())
            .map(|k| {
                let (p, v) = (fr.position[k], fr.velocity[k]);
                (
                    fr.id[k],
                    [p[0], p[1], p[2], v[0], v[1], v[2]].map(f64::to_bits),
                )
            })
            .collect();
        rows.sort();
        rows
    }

    /// "N spheres changed rank, M of them recirculated" from the report.
    fn changed_rank(report: &str) -> (u64, u64) {
        let line = report
            .lines()
            .find(|l| l.starts_with("decomposition:"))
            .unwrap_or_else(|| panic!("no decomposition line in: {report}"));
        let num_before = |what: &str| -> u64 {
            let head = &line[..line.find(what).unwrap()];
            head.split_whitespace().last().unwrap().parse().unwrap()
        };
        (
            num_before(" spheres changed rank"),
            num_before(" of them recirculated"),
        )
    }

    #[test]
    fn one_to_four_ranks_give_the_bits_of_threads() {
        let d = dir("bits");
        let reference = d.join("threads");
        run(threads(2), pack(), &reference, 0.1);
        let (ref_ck, ref_log, ref_frame) = (
            checkpoint(&reference),
            log_rows(&reference, 0.0),
            last_frame(&reference),
        );
        assert_eq!(ref_log.len(), 101);
        for k in 1..=4 {
            let out = d.join(format!("ranks{k}"));
            let report = run(mpirun(k), pack(), &out, 0.1);
            let what = format!("{k} ranks");
            assert_same_bed(&ref_ck, &checkpoint(&out), &what);
            assert!(log_rows(&out, 0.0) == ref_log, "{what}: the log differs");
            assert!(
                last_frame(&out) == ref_frame,
                "{what}: the last frame differs"
            );
            if k > 1 {
                let (changed, recirculated) = changed_rank(&report);
                // 10 removals in 0.1 s at 6000/min, each put back at the
                // top: on the top slab's rank, not the orifice's.
                assert!(recirculated >= 5, "{what}: {report}");
                assert!(changed > recirculated, "{what}: {report}");
            } else {
                assert!(
                    !report.contains("decomposition:"),
                    "one rank is one process"
                );
            }
        }
    }

    #[test]
    fn a_checkpoint_of_two_ranks_restarts_on_three_and_on_threads() {
        let d = dir("restart");
        let reference = d.join("threads");
        run(threads(1), pack(), &reference, 0.1);
        let half = d.join("two");
        run(mpirun(2), pack(), &half, 0.05);
        let from = d.join("half.h5");
        std::fs::copy(half.join("checkpoint.h5"), &from).unwrap();
        let three = d.join("three");
        run(mpirun(3), &from, &three, 0.1);
        let alone = d.join("alone");
        run(threads(2), &from, &alone, 0.1);
        let ref_ck = checkpoint(&reference);
        assert_same_bed(&ref_ck, &checkpoint(&three), "2 ranks, then 3");
        assert_same_bed(&ref_ck, &checkpoint(&alone), "2 ranks, then threads");
        // And back: threads, then 4 ranks.
        let four = d.join("four");
        let mid = d.join("mid.h5");
        let first = d.join("first");
        run(threads(1), pack(), &first, 0.05);
        std::fs::copy(first.join("checkpoint.h5"), &mid).unwrap();
        run(mpirun(4), &mid, &four, 0.1);
        assert_same_bed(&ref_ck, &checkpoint(&four), "threads, then 4 ranks");
        assert!(log_rows(&three, 0.0505) == log_rows(&reference, 0.0505));
        assert_eq!(
            log_rows(&three, 0.0).len(),
            50,
            "rows after the checkpoint only"
        );
    }

    /// `--sum-order list` on ranks: the checkpoint holds each rank's layout,
    /// and a restart on as many ranks (in the list order without being
    /// told) continues with the bits of the uninterrupted run, its whole
    /// log included (the neighbour-build count too); on 3 ranks or on
    /// threads the run goes on with a note that the bits are others.
    #[test]
    fn a_list_order_run_of_two_ranks_restarts_on_two_ranks_bit_for_bit() {
        let d = dir("list-order");
        let run_list = |k: usize, from: &Path, out: &Path, until: f64| {
            let mut c = mpirun(k);
            c.arg("run")
                .arg("--restart")
                .arg(from)
                .arg("-o")
                .arg(out)
                .args(["--until", &until.to_string(), "--sum-order", "list"]);
            ok(c.output().unwrap(), &format!("list-order run to {until} s"))
        };
        let whole = d.join("whole");
        let said = run_list(2, pack(), &whole, 0.1);
        assert!(said.contains("list order on 2 ranks"), "{said}");
        let half = d.join("half");
        run_list(2, pack(), &half, 0.05);
        let from = d.join("half.h5");
        std::fs::copy(half.join("checkpoint.h5"), &from).unwrap();
        let stored = checkpoint_at(&from);
        let layout = stored.layout.as_ref().expect("a rank layout");
        assert_eq!(layout.ranks.len(), 2);
        let order = silo::config::Config::from_yaml(&stored.config_yaml)
            .unwrap()
            .sum_order;
        assert_eq!(order, silo::config::SumOrder::List, "the input records it");
        let said = run(mpirun(2), &from, &half, 0.1);
        assert!(!said.contains("note"), "a plain continuation: {said}");
        assert_same_bed(&checkpoint(&whole), &checkpoint(&half), "2 ranks, then 2");
        let rows = |dir: &Path| -> Vec<String> {
            std::fs::read_to_string(dir.join("log.csv"))
                .unwrap()
                .lines()
                .filter(|l| !l.starts_with('#'))
                .map(String::from)
                .collect()
        };
        assert!(
            rows(&half) == rows(&whole),
            "the whole log, build count too"
        );
        // Elsewhere it runs, and says the bits are others.
        let three = d.join("three");
        let said = run(mpirun(3), &from, &three, 0.06);
        assert!(said.contains("split afresh"), "{said}");
        let alone = d.join("alone");
        let said = run(threads(1), &from, &alone, 0.06);
        assert!(said.contains("only a restart on 2 ranks"), "{said}");
    }

    /// Wait for `child` at most `limit`; kill it and fail past that.
    fn wait_at_most(child: &mut std::process::Child, limit: Duration, what: &str) -> i32 {
        let start = Instant::now();
        loop {
            if let Some(s) = child.try_wait().unwrap() {
                return s.code().unwrap_or(-1);
            }
            if start.elapsed() > limit {
                let _ = child.kill();
                panic!("{what}: still running after {limit:?} (hung)");
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// The ranks of the job `mpirun` runs: its children, in start order.
    fn rank_pids(mpirun: &std::process::Child) -> Vec<String> {
        let ranks = Command::new("pgrep")
            .args(["-P", &mpirun.id().to_string()])
            .output()
            .unwrap();
        let mut pids: Vec<String> = String::from_utf8_lossy(&ranks.stdout)
            .split_whitespace()
            .map(String::from)
            .collect();
        pids.sort_by_key(|p| p.parse::<u32>().unwrap_or(0));
        pids
    }

    /// Wait until `dir` holds a checkpoint at t > 0.
    fn wait_for_checkpoint(dir: &Path, limit: Duration) {
        let start = Instant::now();
        while start.elapsed() < limit {
            if read_checkpoint(dir.join("checkpoint.h5")).is_ok_and(|c| c.state.time > 0.0) {
                return;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        panic!("no checkpoint in {} after {limit:?}", dir.display());
    }

    /// A run on `k` ranks from the pack to 5 s (far longer than a test
    /// waits), its output to `out`, stdout and stderr to `io`.
    fn spawn_long_run(
        k: usize,
        out: &Path,
        io: impl Fn() -> std::process::Stdio,
    ) -> std::process::Child {
        mpirun(k)
            .arg("run")
            .arg("--restart")
            .arg(pack())
            .arg("-o")
            .arg(out)
            .args(["--until", "5"])
            .stdout(io())
            .stderr(io())
            .spawn()
            .unwrap()
    }

    #[test]
    fn a_signal_stops_every_rank_at_one_step_and_the_run_resumes() {
        let d = dir("signal");
        let out = d.join("ranks");
        let mut child = spawn_long_run(3, &out, std::process::Stdio::piped);
        wait_for_checkpoint(&out, Duration::from_secs(60));
        // SIGTERM to one rank only: the others learn it at
        // the next look at the signals and all stop at that step. (Not
        // through mpirun: Open MPI's mpirun, signalled while its ranks are
        // slow to finish, sometimes crashes and drops their output.)
        let ranks = rank_pids(&child);
        assert_eq!(ranks.len(), 3, "three ranks under mpirun: {ranks:?}");
        Command::new("kill")
            .args(["-TERM", &ranks[1]])
            .status()
            .unwrap();
        let code = wait_at_most(&mut child, Duration::from_secs(60), "mpirun after SIGTERM");
        assert_eq!(code, 0, "a job stopped by a signal ends well");
        let stdout = String::from_utf8_lossy(&child.wait_with_output().unwrap().stdout).to_string();
        assert!(stdout.contains("stopped early"), "{stdout}");
        let stopped = checkpoint(&out);
        let t = stopped.state.time;
        assert!(t > 0.0 && t < 5.0);
        // The log ends at the checkpoint's step: every rank stopped there.
        let last: f64 = log_rows(&out, 0.0)
            .last()
            .unwrap()
            .split(',')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert_eq!(last, t, "the log's last row is the checkpoint's time");
        // Resumed on 2 ranks, the run is the uninterrupted one.
        let until = ((t + 0.02) * 1000.0).round() / 1000.0;
        run(mpirun(2), &out.join("checkpoint.h5"), &out, until);
        let whole = d.join("whole");
        run(threads(2), pack(), &whole, until);
        assert_same_bed(
            &checkpoint(&whole),
            &checkpoint(&out),
            "stopped by SIGTERM and resumed",
        );
        assert!(
            log_rows(&out, 0.0) == log_rows(&whole, 0.0),
            "the resumed log"
        );
    }

    #[test]
    fn a_rank_that_dies_ends_the_job_and_leaves_the_last_checkpoint() {
        let d = dir("dies");
        let out = d.join("ranks");
        let mut child = spawn_long_run(2, &out, std::process::Stdio::null);
        wait_for_checkpoint(&out, Duration::from_secs(60));
        // Kill the last rank outright.
        let pids = rank_pids(&child);
        assert_eq!(pids.len(), 2, "two ranks under mpirun: {pids:?}");
        Command::new("kill")
            .args(["-KILL", pids.last().unwrap()])
            .status()
            .unwrap();
        let code = wait_at_most(
            &mut child,
            Duration::from_secs(60),
            "mpirun after a rank died",
        );
        assert_ne!(code, 0, "a job that lost a rank must fail");
        let ck = checkpoint(&out);
        assert!(ck.state.time > 0.0, "the last good checkpoint is readable");
    }

    #[test]
    fn bench_times_the_ranks_and_reports_the_decomposition() {
        let input = pack().with_file_name("small.yaml");
        let out = mpirun(2)
            .arg("bench")
            .arg(&input)
            .arg("--bed")
            .arg(pack())
            .args(["--steps", "200", "--repeats", "2", "--thread-counts", "1"])
            .output()
            .unwrap();
        let text = ok(out, "bench on 2 ranks");
        assert!(text.contains("2 MPI ranks"), "{text}");
        assert_eq!(
            text.matches("p-steps/s").count(),
            1,
            "one table, from rank 0: {text}"
        );
        assert!(text.contains("decomposition: 2 ranks"), "{text}");
        // Without --bed the ranks pack the bed first, together.
        let out = mpirun(2)
            .arg("bench")
            .arg(&input)
            .args(["--steps", "100", "--repeats", "1", "--thread-counts", "1"])
            .output()
            .unwrap();
        let text = ok(out, "bench on 2 ranks without --bed");
        assert_eq!(text.matches("packing the bed").count(), 1, "{text}");
        assert_eq!(text.matches("bulk solid fraction").count(), 1, "{text}");
        assert!(text.contains("decomposition: 2 ranks"), "{text}");
    }

    /// `mpirun -n K silo pack`: rank 0 writes the bed one process packs
    /// with the same input (canonical sums), bit for bit, with the same
    /// statistics; the other ranks write nothing.
    #[test]
    fn a_pack_on_ranks_is_the_pack_of_one_process() {
        let d = dir("pack-on-ranks");
        let input = pack().with_file_name("small.yaml");
        let one = checkpoint_at(pack());
        for k in [2, 3] {
            let out = d.join(format!("pack{k}.h5"));
            let text = ok(
                mpirun(k)
                    .arg("pack")
                    .arg(&input)
                    .arg("-o")
                    .arg(&out)
                    .output()
                    .unwrap(),
                &format!("pack on {k} ranks"),
            );
            assert_eq!(text.matches("wrote ").count(), 1, "rank 0 writes: {text}");
            let got = checkpoint_at(&out);
            assert_same_bed(&one, &got, &format!("pack on {k} ranks"));
            let (a, b) = (one.pack_stats.unwrap(), got.pack_stats.unwrap());
            assert_eq!(
                [
                    a.bulk_fraction,
                    a.bed_height,
                    a.coordination,
                    a.max_overlap_d,
                    a.settle_time
                ]
                .map(f64::to_bits),
                [
                    b.bulk_fraction,
                    b.bed_height,
                    b.coordination,
                    b.max_overlap_d,
                    b.settle_time
                ]
                .map(f64::to_bits),
                "pack on {k} ranks: the statistics"
            );
            assert_eq!(a.steps, b.steps);
        }
    }

    /// A pack on 2 ranks that runs out of packing.max_time keeps its bed
    /// (rank 0 writes OUT.settling.h5); resumed on 3 ranks with more time,
    /// it is the pack of one process, bit for bit.
    #[test]
    fn a_pack_kept_on_ranks_goes_on_on_other_ranks_to_the_pack_of_one_process() {
        let d = dir("pack-kept-on-ranks");
        let input = pack().with_file_name("small.yaml");
        let one = checkpoint_at(pack());
        let out = d.join("pack.h5");
        let kept = d.join("pack.settling.h5");
        let o = mpirun(2)
            .arg("pack")
            .arg(&input)
            .arg("-o")
            .arg(&out)
            .args(["--set", "packing.max_time=0.05"])
            .output()
            .unwrap();
        let text = failed(o, "a pack on 2 ranks out of time");
        assert!(text.contains("is kept in"), "{text}");
        let ck = checkpoint_at(&kept);
        assert!(ck.settling.is_some(), "a settling checkpoint");
        let text = ok(
            mpirun(3)
                .arg("pack")
                .arg("--resume")
                .arg(&kept)
                .arg("-o")
                .arg(&out)
                .args(["--set", "packing.max_time=10"])
                .output()
                .unwrap(),
            "the kept pack resumed on 3 ranks",
        );
        assert_eq!(text.matches("wrote ").count(), 1, "rank 0 writes: {text}");
        assert!(!kept.exists(), "the kept state is removed: {text}");
        let got = checkpoint_at(&out);
        assert_same_bed(&one, &got, "a pack kept on 2 ranks, resumed on 3");
        let (a, b) = (one.pack_stats.unwrap(), got.pack_stats.unwrap());
        assert_eq!((a.settle_time, a.steps), (b.settle_time, b.steps));
    }

    /// A pack kept on threads in the list order cannot go on on ranks
    /// (they sum in the canonical order): refused, saying why and where it
    /// can.
    #[test]
    fn a_list_order_pack_kept_on_threads_is_not_resumed_on_ranks() {
        let d = dir("pack-kept-list");
        let input = pack().with_file_name("small.yaml");
        let out = d.join("pack.h5");
        let o = threads(1)
            .arg("pack")
            .arg(&input)
            .arg("-o")
            .arg(&out)
            .args(["--set", "sum_order=list", "--set", "packing.max_time=0.05"])
            .output()
            .unwrap();
        assert!(!o.status.success());
        let kept = d.join("pack.settling.h5");
        assert!(kept.exists(), "{}", String::from_utf8_lossy(&o.stderr));
        let o = mpirun(2)
            .arg("pack")
            .arg("--resume")
            .arg(&kept)
            .output()
            .unwrap();
        let text = failed(o, "a list-order kept pack resumed on ranks");
        assert!(
            text.contains("summed in the list order, which MPI ranks do not sum in")
                && text.contains("on one process"),
            "{text}"
        );
        assert!(kept.exists(), "the kept pack stays");
    }

    #[test]
    fn launches_that_cannot_work_get_a_clear_error() {
        let d = dir("refused");
        let input = pack().with_file_name("small.yaml");
        for (args, says) in [
            (
                vec!["info".to_string(), pack().display().to_string()],
                "`silo info` runs on one process",
            ),
            (
                vec![
                    "run".into(),
                    "--restart".into(),
                    "no-such.h5".into(),
                    "-o".into(),
                    d.join("x").display().to_string(),
                ],
                "no-such.h5",
            ),
            (
                vec!["accuracy".into(), input.display().to_string()],
                "`silo accuracy` runs on one process",
            ),
        ] {
            let out = mpirun(2).args(&args).output().unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(!out.status.success(), "{args:?} must fail");
            assert!(err.contains(says), "{args:?}: {err}");
            // One message, from rank 0, not one per rank.
            assert_eq!(err.matches("silo: ").count(), 1, "{args:?}: {err}");
        }
    }

    /// `silo run --set` on ranks: the branch has the bits of the branch on
    /// threads, and a branch into a folder that holds a log stops every
    /// rank with one message (rank 0 looks, all agree), none left waiting.
    #[test]
    fn a_branch_on_two_ranks_is_the_branch_on_threads_and_a_taken_folder_stops_all() {
        let d = dir("branch");
        let base = d.join("base");
        run(threads(1), pack(), &base, 0.05);
        let from = d.join("from.h5");
        std::fs::copy(base.join("checkpoint.h5"), &from).unwrap();
        let branch = |mut cmd: Command, out: &Path| {
            cmd.arg("run")
                .arg("--restart")
                .arg(&from)
                .arg("-o")
                .arg(out)
                .args(["--until", "0.08", "--set", "material.wall_friction=0.6"]);
            cmd
        };
        let (on_threads, on_ranks) = (d.join("threads"), d.join("ranks"));
        ok(
            branch(threads(1), &on_threads).output().unwrap(),
            "branch on threads",
        );
        ok(
            branch(mpirun(2), &on_ranks).output().unwrap(),
            "branch on 2 ranks",
        );
        assert_same_bed(
            &checkpoint(&on_threads),
            &checkpoint(&on_ranks),
            "branch on 2 ranks against threads",
        );
        assert!(log_rows(&on_ranks, 0.0) == log_rows(&on_threads, 0.0));
        let mut taken = branch(mpirun(2), &on_ranks)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let code = wait_at_most(
            &mut taken,
            Duration::from_secs(120),
            "branch into a taken folder",
        );
        let mut err = String::new();
        std::io::Read::read_to_string(&mut taken.stderr.take().unwrap(), &mut err).unwrap();
        assert_ne!(code, 0, "{err}");
        assert!(
            err.contains("a branch starts its own output folder"),
            "{err}"
        );
        assert_eq!(err.matches("silo: ").count(), 1, "{err}");
    }
}
