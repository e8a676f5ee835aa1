//! The team that runs a batch's parallel phases (`silo::team`): every task
//! of a phase runs exactly once on any team size, members take each other's
//! shares, a rayon iterator started inside a batch still finishes, the
//! leader does not wait for a helper that is away, and a panicking task
//! reaches the caller instead of hanging the team.

use rayon::prelude::*;
use silo::team::{with_team, Busy, Shards, Team};
use silo::threads::with_threads;
use std::panic::{self, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Phases of three lists with uneven counts (one empty, one shorter than
/// the team) on `team`: each task's counter must read 1 after each phase.
fn every_task_once(team: &Team) {
    let counts = [37usize, 0, 3];
    let hits: Vec<Vec<AtomicUsize>> = counts
        .iter()
        .map(|&n| (0..n).map(|_| AtomicUsize::new(0)).collect())
        .collect();
    let busy = Busy::default();
    for phase in 1..=200 {
        team.run(&counts, Some(&busy), &|l, k| {
            hits[l][k].fetch_add(1, Ordering::Relaxed);
        });
        for (l, list) in hits.iter().enumerate() {
            for (k, h) in list.iter().enumerate() {
                assert_eq!(
                    h.load(Ordering::Relaxed),
                    phase,
                    "task {k} of list {l}, phase {phase}"
                );
            }
        }
    }
    assert!(busy.take(0) > 0.0, "busy time of the first list");
    assert_eq!(busy.take(1), 0.0, "no time in an empty list");
}

#[test]
fn every_task_runs_once_on_teams_of_one_to_four() {
    every_task_once(&Team::solo());
    for threads in 1..=4 {
        with_threads(threads, || {
            with_team(|team| {
                assert_eq!(team.size(), threads, "the team is the pool");
                every_task_once(team)
            })
        });
    }
    // Outside any pool: a team of one.
    with_team(|team| assert_eq!(team.size(), 1));
}

#[test]
fn members_take_each_others_share() {
    // The leader's share is slow: the helper must take some of it.
    with_threads(2, || {
        with_team(|team| {
            let ran_by = (0..64)
                .map(|_| AtomicUsize::new(usize::MAX))
                .collect::<Vec<_>>();
            team.run(&[64], None, &|_, k| {
                if k < 32 {
                    std::thread::sleep(std::time::Duration::from_millis(2));
                }
                let me = rayon::current_thread_index().expect("a pool thread");
                ran_by[k].store(me, Ordering::Relaxed);
            });
            let leader = rayon::current_thread_index().unwrap();
            let stolen = ran_by[..32]
                .iter()
                .filter(|t| t.load(Ordering::Relaxed) != leader)
                .count();
            assert!(stolen > 0, "the helper took none of the leader's share");
        })
    });
}

#[test]
fn shards_hand_out_the_chunks_of_a_slice() {
    let mut v: Vec<usize> = vec![0; 10];
    let shards = Shards::new(&mut v, 4);
    assert_eq!(shards.count(), 3);
    with_threads(2, || {
        with_team(|team| {
            // SAFETY: each task takes its own chunk.
            team.run(&[shards.count()], None, &|_, k| unsafe {
                for x in shards.get(k) {
                    *x += k + 1;
                }
            })
        })
    });
    assert_eq!(v, [1, 1, 1, 1, 2, 2, 2, 2, 3, 3]);
    let mut empty: Vec<u8> = Vec::new();
    assert_eq!(Shards::new(&mut empty, 8).count(), 0);
}

#[test]
fn a_rayon_iterator_inside_a_batch_finishes_on_all_threads() {
    with_threads(2, || {
        with_team(|team| {
            for _ in 0..50 {
                team.run(&[8], None, &|_, _| {});
                // What a neighbour rebuild does between phases.
                let threads = (0..10_000)
                    .into_par_iter()
                    .with_max_len(64)
                    .map(|i| {
                        std::hint::black_box(i);
                        rayon::current_thread_index().unwrap()
                    })
                    .collect::<Vec<_>>();
                assert_eq!(threads.len(), 10_000);
            }
        })
    });
}

/// A rayon job that holds the first member other than `leader` to take it
/// for 3 s (the leader, waiting in a phase, runs pending jobs too: it puts
/// the job back).
fn hold_a_helper(leader: usize, away: std::sync::Arc<std::sync::atomic::AtomicBool>) {
    rayon::spawn(move || {
        if rayon::current_thread_index() == Some(leader) {
            return hold_a_helper(leader, away);
        }
        away.store(true, Ordering::SeqCst);
        std::thread::sleep(std::time::Duration::from_secs(3));
    });
}

#[test]
fn the_leader_runs_every_task_once_without_waiting_for_a_helper_that_is_away() {
    use std::sync::atomic::AtomicBool;
    use std::time::{Duration, Instant};
    with_threads(2, || {
        with_team(|team| {
            // A job in the leader's queue, which the waiting helper takes
            // (it runs pending rayon jobs while it spins; the empty phases
            // wake it should it have parked): it holds the helper for 3 s,
            // as a process that takes its core would.
            let away = std::sync::Arc::new(AtomicBool::new(false));
            let leader = rayon::current_thread_index().expect("a pool thread");
            hold_a_helper(leader, away.clone());
            // Phases wake the helper, should it have parked, until it
            // takes the job.
            let t0 = Instant::now();
            while !away.load(Ordering::SeqCst) {
                assert!(
                    t0.elapsed() < Duration::from_secs(20),
                    "the helper took the job"
                );
                team.run(&[8], None, &|_, _| {});
            }
            let t0 = Instant::now();
            // 200 phases while the helper sleeps: a leader that waited for
            // it to count itself done would take about 3 s.
            every_task_once(team);
            assert!(
                t0.elapsed() < Duration::from_secs(1),
                "the leader waited for the helper ({:?})",
                t0.elapsed()
            );
        })
    });
}

#[test]
fn a_panicking_task_reaches_the_caller_and_the_team_stops() {
    // Task 0 is the leader's first; tasks 32.. are the helper's share, and
    // the slow leader leaves them to it. A team that hangs instead fails
    // the test after a minute.
    for bad in [0usize..1, 32..64] {
        let (tx, rx) = std::sync::mpsc::channel();
        let failing = bad.clone();
        std::thread::spawn(move || {
            let result = panic::catch_unwind(AssertUnwindSafe(|| {
                with_threads(2, || {
                    with_team(|team| {
                        team.run(&[64], None, &|_, k| {
                            if failing.contains(&k) {
                                panic!("task {k} failed");
                            }
                            if k < 32 {
                                std::thread::sleep(std::time::Duration::from_millis(1));
                            }
                        })
                    })
                })
            }));
            let message = result.err().map(|payload| {
                payload
                    .downcast_ref::<String>()
                    .cloned()
                    .unwrap_or_default()
            });
            tx.send(message).ok();
        });
        let message = rx
            .recv_timeout(std::time::Duration::from_secs(60))
            .expect("the team hung on a panicking task");
        let message = message.expect("the panic reaches the caller");
        assert!(
            bad.clone().any(|k| message == format!("task {k} failed")),
            "the caller sees a failed task's panic, not {message:?}"
        );
    }
}
