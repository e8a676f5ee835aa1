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
    // Working: the clock goes on, by no more than the wall time. Worked
    // until it has counted 50 ms, not for a fixed wall time: on a machine
    // busy with niced jobs a niced test gets a tenth of a core or less.
    let (c1, t1) = (process_cpu_time(), Instant::now());
    let mut x = 1.0f64;
    while process_cpu_time() - c1 < Duration::from_millis(50) {
        for _ in 0..10_000 {
            x = std::hint::black_box(x * 1.000001 + 1e-9);
        }
        assert!(
            t1.elapsed() < Duration::from_secs(60),
            "60 s of work and the clock counted {:?}",
            process_cpu_time() - c1
        );
    }
    let working = process_cpu_time() - c1;
    assert!(
        working <= t1.elapsed() + Duration::from_millis(5),
        "one thread: at most the wall time, {working:?}"
    );
}
