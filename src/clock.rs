//! The simulated time of a step, from the step count: one home for "what
//! time is step n", used by the step, the run's end and the recirculation;
//! and `TimeStep`, the simulation's one owner of its step and time.

use crate::math::Real;

/// The simulated time of a step, computed from the step count, not summed
/// step by step: `t += dt` drifts (200 s at 1e-5 s ends 1e-9 s off), so a
/// run would miss `--until` and write 0.09999999999999393 for 0.1.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Clock {
    /// Time at `origin_step`, s (0 for every run that started at step 0).
    pub origin_time: Real,
    pub origin_step: u64,
}

impl Clock {
    /// The clock of a state stored at (`time`, `step`) and run on at `dt`:
    /// the one from zero when that state lies on it (every run started from
    /// a pack), so a resumed run keeps the bits of the uninterrupted one;
    /// otherwise one that starts there.
    pub fn resumed(time: Real, step: u64, dt: Real) -> Self {
        let zero = Clock::default();
        if zero.at(step, dt) == time {
            zero
        } else {
            Clock {
                origin_time: time,
                origin_step: step,
            }
        }
    }

    /// Time at `step` of `dt`: origin + n / (1/dt) when 1/dt is a whole
    /// number of steps per second (one rounding, so 10000 steps of 1e-5 s
    /// give exactly the double nearest 0.1), origin + n dt otherwise.
    pub fn at(&self, step: u64, dt: Real) -> Real {
        let n = step.saturating_sub(self.origin_step) as Real;
        let per_second = (1.0 / dt).round();
        let elapsed = if per_second >= 1.0 && 1.0 / per_second == dt {
            n / per_second
        } else {
            n * dt
        };
        self.origin_time + elapsed
    }

    /// The step whose time is nearest `t`, or None when `t` is not finite,
    /// lies before the origin or beyond 2^53 steps.
    pub fn step_at(&self, t: Real, dt: Real) -> Option<u64> {
        let n = ((t - self.origin_time) / dt).round();
        (n.is_finite() && n >= 0.0 && n <= (1u64 << 53) as Real)
            .then(|| self.origin_step + n as u64)
    }
}

/// A simulation's step and where it stands: the step size, the steps
/// taken, and the clock that turns a step count into a time. The one owner
/// of time: the time is derived from the count, never stored beside it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeStep {
    dt: Real,
    step: u64,
    clock: Clock,
}

impl TimeStep {
    /// Steps of `dt` from step 0 at time 0.
    pub fn new(dt: Real) -> Self {
        TimeStep {
            dt,
            step: 0,
            clock: Clock::default(),
        }
    }

    /// Steps of `dt` on from a state stored at (`time`, `step`), on the
    /// clock from zero when that state lies on it (`Clock::resumed`).
    pub fn resumed(time: Real, step: u64, dt: Real) -> Self {
        TimeStep {
            dt,
            step,
            clock: Clock::resumed(time, step, dt),
        }
    }

    /// The step size, s.
    pub fn dt(&self) -> Real {
        self.dt
    }

    /// Steps taken.
    pub fn step(&self) -> u64 {
        self.step
    }

    /// Simulated time now, s.
    pub fn time(&self) -> Real {
        self.time_of(self.step)
    }

    /// Simulated time at step `step`, s.
    pub fn time_of(&self, step: u64) -> Real {
        self.clock.at(step, self.dt)
    }

    /// One more step taken.
    pub fn advance(&mut self) {
        self.step += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::Clock;

    #[test]
    fn the_clock_gives_the_decimal_times_of_whole_steps() {
        let c = Clock::default();
        // Summed, 3.1e6 steps of 1e-5 s end 1e-9 s short of 31 s.
        let mut summed = 0.0;
        for _ in 0..3_100_000 {
            summed += 1e-5;
        }
        assert_ne!(summed, 31.0);
        assert_eq!(c.at(3_100_000, 1e-5), 31.0);
        for (step, t) in [
            (10_000, 0.1),
            (7_240_000, 72.4),
            (20_000_000, 200.0),
            (1, 1e-5),
        ] {
            assert_eq!(c.at(step, 1e-5), t);
            assert_eq!(c.step_at(t, 1e-5), Some(step));
        }
        // A dt that is no whole fraction of a second: n dt.
        assert_eq!(c.at(3, 3e-5), 3.0 * 3e-5);
        assert_eq!(c.step_at(f64::NAN, 1e-5), None);
        assert_eq!(c.step_at(1e300, 1e-5), None);
        assert_eq!(c.step_at(-1.0, 1e-5), None);
    }

    #[test]
    fn a_resumed_clock_keeps_the_clock_from_zero_when_the_state_lies_on_it() {
        assert_eq!(Clock::resumed(0.25, 25_000, 1e-5), Clock::default());
        // Off it (an old checkpoint with a summed time): the clock starts there.
        let off = Clock::resumed(0.25000000000010925, 25_000, 1e-5);
        assert_eq!(off.origin_step, 25_000);
        assert_eq!(off.at(25_000, 1e-5), 0.25000000000010925);
        assert_eq!(off.at(25_001, 1e-5), 0.25000000000010925 + 1e-5);
    }
}
