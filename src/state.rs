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
