//! The clock the slabs balance by (`decomp::process_cpu_time`) counts the
//! work a rank does, not the time the OS gives its core to another
//! process. Alone in its test binary: the clock is the whole process's.

use silo::decomp::process_cpu_time;
use std::time::{Duration, Instant};

#[test]
fn the_cost_clock_counts_work_not_time_off_the_core() {
    // Asleep, as a rank whose core the OS gave away: next to no cost.
    let c0 = process_cpu_time();
    std::thread::sleep(Duration::from_millis(100));
    let asleep = process_cpu_time() - c0;
    assert!(asleep < Duration::from_millis(10), "asleep {asleep:?}");
    // Working for 100 ms of wall time: a good part of it, however busy
    // the machine (the OS still gives this process some of a core).
    let (c1, t1) = (process_cpu_time(), Instant::now());
    let mut x = 1.0f64;
    while t1.elapsed() < Duration::from_millis(100) {
        x = std::hint::black_box(x * 1.000001 + 1e-9);
    }
    let working = process_cpu_time() - c1;
    assert!(working > Duration::from_millis(20), "working {working:?}");
    assert!(
        working <= t1.elapsed() + Duration::from_millis(5),
        "one thread: at most the wall time, {working:?}"
    );
}
