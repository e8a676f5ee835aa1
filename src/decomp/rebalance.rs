//! When the ranks move their slab bounds for an imbalance, and the CPU
//! clock that measures it.

use crate::math::Real;
use std::time::Duration;

/// CPU time of this process so far (all threads), zero where the clock
/// cannot be read (tests/cpu_clock.rs).
pub fn process_cpu_time() -> Duration {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid timespec for the call to fill in.
    let ok = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) } == 0;
    if ok {
        Duration::new(t.tv_sec as u64, t.tv_nsec as u32)
    } else {
        Duration::ZERO
    }
}

/// Steps between splits below which the measured cost is not trusted.
pub(super) const MIN_STEPS_FOR_COST: u64 = 100;

/// When ranks redistribute before a removal or the margin asks them to:
/// once `after_steps` steps since the last split have taken the slowest
/// rank `imbalance` more CPU time than the mean (its own steps, not its
/// waits, nor the time the OS gave its core to another process).
/// Fixed slabs cannot follow a core that slows down for seconds; this
/// moves the bounds to the measured cost within a few hundred steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rebalance {
    pub after_steps: u64,
    /// Relative excess of the slowest rank, e.g. 0.1 for 10 %; infinite:
    /// never; -1: every `after_steps` (tests).
    pub imbalance: Real,
}

impl Default for Rebalance {
    fn default() -> Self {
        Rebalance {
            after_steps: 300,
            imbalance: 0.1,
        }
    }
}

impl Rebalance {
    /// Never early: splits at removals and margins only.
    pub const NEVER: Rebalance = Rebalance {
        after_steps: u64::MAX,
        imbalance: Real::INFINITY,
    };

    /// Is a rebalance due, the ranks' compute times since the last split
    /// being `window`, `steps` steps ago?
    pub fn due(&self, window: &[f64], steps: u64) -> bool {
        if steps < self.after_steps || window.len() < 2 {
            return false;
        }
        let mean = window.iter().sum::<f64>() / window.len() as f64;
        let slowest = window.iter().copied().fold(0.0, f64::max);
        mean > 0.0 && slowest > (1.0 + self.imbalance) * mean
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rebalance_is_due_only_for_a_lasting_imbalance() {
        let r = Rebalance {
            after_steps: 300,
            imbalance: 0.1,
        };
        // Too early, however uneven.
        assert!(!r.due(&[1.0, 2.0], 299));
        // Slowest 1.2 against a mean of 1.1: 9 % over it, not yet.
        assert!(!r.due(&[1.0, 1.2], 300));
        // 1.3 against 1.15: 13 % over.
        assert!(r.due(&[1.0, 1.3], 300));
        assert!(r.due(&[1.0, 1.0, 1.5], 1000));
        // No time measured, one rank, or never.
        assert!(!r.due(&[0.0, 0.0], 1000));
        assert!(!r.due(&[1.0], 1000));
        assert!(!Rebalance::NEVER.due(&[1.0, 100.0], u64::MAX - 1));
    }
}
