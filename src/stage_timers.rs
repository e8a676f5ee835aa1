//! Where a step's wall time goes, stage by stage (`silo bench`, the run's
//! time split line).

use std::time::Duration;

/// Wall-clock time spent in each stage since the simulation was created.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimers {
    pub integrate: Duration,
    pub discharge: Duration,
    pub neighbor: Duration,
    /// The pair and wall phase (one team phase, wall time).
    pub forces: Duration,
    /// The pair tasks of that phase: their time summed over the team's
    /// members, divided by the team size. Pairs and walls add up to at
    /// most `forces`; the rest is members waiting for each other.
    pub pairs: Duration,
    /// The wall tasks of the force phase, per member as `pairs`.
    pub walls: Duration,
    /// Per-particle sums, kicks and (fused) the next step's drift.
    pub sums: Duration,
}

/// Each stage's share of a stretch's wall time, percent (see `StageTimers`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StageShares {
    pub forces: f64,
    pub pairs: f64,
    pub walls: f64,
    pub sums: f64,
    pub integrate: f64,
    pub neighbor: f64,
    pub discharge: f64,
    /// Output (production only).
    pub output: f64,
    /// What no stage timed.
    pub other: f64,
}

impl StageTimers {
    /// Each stage's share of `wall`, with `output` (spent outside the steps)
    /// as one more stage.
    pub fn shares(&self, wall: Duration, output: Duration) -> StageShares {
        let w = wall.as_secs_f64().max(1e-12);
        let pc = |d: Duration| 100.0 * d.as_secs_f64() / w;
        let staged = self.forces + self.sums + self.integrate + self.neighbor + self.discharge;
        StageShares {
            forces: pc(self.forces),
            pairs: pc(self.pairs),
            walls: pc(self.walls),
            sums: pc(self.sums),
            integrate: pc(self.integrate),
            neighbor: pc(self.neighbor),
            discharge: pc(self.discharge),
            output: pc(output),
            other: pc(wall.saturating_sub(staged + output)),
        }
    }

    /// The time spent in each stage since `earlier` was read.
    pub fn since(&self, earlier: &StageTimers) -> StageTimers {
        StageTimers {
            integrate: self.integrate - earlier.integrate,
            discharge: self.discharge - earlier.discharge,
            neighbor: self.neighbor - earlier.neighbor,
            forces: self.forces - earlier.forces,
            pairs: self.pairs - earlier.pairs,
            walls: self.walls - earlier.walls,
            sums: self.sums - earlier.sums,
        }
    }
}
