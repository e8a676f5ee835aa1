//! A run's stored state as plain data: what a checkpoint holds beyond the
//! input. The simulation makes it and resumes from it (`restart`), the
//! files store it (`io`); neither side needs the other's types.

use crate::math::{Real, Vec3};
use crate::particles::Particles;

/// Everything besides the input and the recirculation that a run needs to
/// go on bit for bit.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    pub particles: Particles,
    /// Positions the neighbour lists were last built from.
    pub ref_pos: Vec<Vec3>,
    /// Springs of the open contacts.
    pub history: History,
    /// Simulated time, s.
    pub time: Real,
    pub step: u64,
    /// Neighbour-list builds so far (sets the reorder cadence).
    pub rebuilds: u64,
}

/// The open contacts' springs by particle id: pairs as (lower id, higher
/// id, spring of the lower relative to the higher), walls as (id, feature
/// index, spring).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct History {
    pub pairs: Vec<(u32, u32, Vec3)>,
    pub walls: Vec<(u32, u32, Vec3)>,
}

impl History {
    /// Forget the contacts of the spheres whose id `gone` flags (moved by
    /// the recirculation: their springs end with the jump).
    pub fn drop_spheres(&mut self, gone: &[bool]) {
        self.pairs
            .retain(|e| !gone[e.0 as usize] && !gone[e.1 as usize]);
        self.walls.retain(|e| !gone[e.0 as usize]);
    }
}

/// The recirculation's whole state (`discharge::Discharge`): schedule,
/// counters, queue and random stream.
#[derive(Debug, Clone, PartialEq)]
pub struct DischargeState {
    /// Seconds between removals, s (infinite for a closed bed).
    pub period: Real,
    /// Simulated time the next removal is due, s.
    pub next_due: Real,
    pub removed: u64,
    pub inserted: u64,
    /// Ids removed and not yet put back, first out first.
    pub queue: Vec<u32>,
    /// The PCG-64 generator's 128-bit state and increment.
    pub rng: Pcg64Words,
}

/// The two 128-bit words of a PCG-64 (XSL-RR 128/64) generator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pcg64Words {
    pub state: u128,
    pub increment: u128,
}

/// Where a pack stands between two looks at its speeds (every 0.01 s
/// simulated): what a settling checkpoint keeps beside the bed so that
/// `silo pack --resume` goes on bit for bit, or after a signal, a crash
/// or `packing.max_time`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settling {
    /// Top of the walls the bed settles in, m: raised above the input's
    /// for a random cloud (`pack::start`), the input's for a tiled bed.
    pub top: Real,
    /// When the bed came under the rest test's speeds, if it has stayed
    /// under them since, s.
    pub rest_since: Option<Real>,
    /// Wall-clock time spent placing and settling so far, s.
    pub wall_time: Real,
}

/// What the settled bed looks like (`silo pack`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PackStats {
    /// Solid fraction in the bulk (centres counted in a central box away
    /// from the side walls, the hopper and the free surface).
    pub bulk_fraction: Real,
    /// Height of the free surface, m (mean top of the highest particle per
    /// y bin two diameters wide).
    pub bed_height: Real,
    /// Mean particle-particle contacts per particle.
    pub coordination: Real,
    /// Largest overlap over the diameter.
    pub max_overlap_d: Real,
    /// Simulated settling time, s.
    pub settle_time: Real,
    /// Wall-clock time of placement and settling, s.
    pub wall_time: Real,
    /// Steps taken while settling.
    pub steps: u64,
}

/// How a run on K ranks in the list order of the sums had the bed laid out
/// at a checkpoint: what a restart on K ranks needs to go on bit for bit
/// (in the list order each rank's sums follow its particles' order and its
/// lists' history; docs/mpi-design.md, "The list order on ranks"). Any
/// other restart splits the bed afresh.
#[derive(Debug, Clone, PartialEq)]
pub struct RankLayout {
    /// The slabs' axis: 0, 1 or 2 (x, y or z).
    pub axis: u32,
    /// The K - 1 inner slab bounds of the last split, m, ascending.
    pub bounds: Vec<Real>,
    /// The ghost halo and the margin the layout was chosen with, m.
    pub halo: Real,
    pub margin: Real,
    /// Per rank, in rank order.
    pub ranks: Vec<RankSlab>,
}

/// One rank's part of a [`RankLayout`].
#[derive(Debug, Clone, PartialEq)]
pub struct RankSlab {
    /// Particle ids in the rank's memory order: the ghosts below its slab,
    /// its owned ones, the ghosts above.
    pub ids: Vec<u32>,
    /// Where in `ids` its owned ones are.
    pub owned: std::ops::Range<usize>,
    /// The positions its lists were last built from, one per entry of
    /// `ids`, m.
    pub ref_pos: Vec<Vec3>,
    /// Its owned spheres' positions at the last split, m (how far each may
    /// move before the next).
    pub split_pos: Vec<Vec3>,
    /// Its neighbour-list builds so far (the log's count is their sum).
    pub rebuilds: u64,
}
