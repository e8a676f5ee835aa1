//! silo: discrete-element simulation of dense granular flow in silos and
//! pebble beds, with the flow-regime analysis of the reference study built in.
//!
//! One time step (of [`step::Simulation::advance`]), in this order:
//! 1. half kick with the old forces and drift, measuring the largest
//!    displacement since the last neighbour build ([`integrate::kick_drift`]);
//! 2. on ranks only, the decomposition's stage ([`decomp`]): the ghosts'
//!    motion from their owners; when due a redistribution; the
//!    recirculation, alike on every rank, in place or in the
//!    redistribution;
//! 3. recirculation: scheduled removal at the orifice, reinsertion at the top
//!    (on one process);
//! 4. neighbours: particles that moved more than half the skin since the last
//!    build (or were moved by recirculation) are fast, and the cell grid is
//!    searched around each of them for contacts the list lacks (extra slots,
//!    [`neighbor`]'s `fast` module); when they are more than
//!    [`step::fast_limit`], the whole list is rebuilt instead, with a spatial
//!    reorder every few rebuilds;
//! 5. particle-pair forces, SIMD where the CPU has AVX-512, summed per
//!    chunk of list slots, and
//! 6. particle-wall forces into the wall slots, both in one parallel phase
//!    ([`forces::contact_pass`]);
//! 7. per-particle sums, a second phase: the chunks' sums in chunk order,
//!    then walls, then extra slots ([`forces::accumulate`]);
//! 8. second half kick, applied as the sums are made ([`integrate::HalfKick`]);
//!    between the steps of one `advance`, the next step's stage 1 too
//!    ([`integrate::Drift`]): one pass over the particles a step, the same
//!    bits as single steps;
//! 9. diagnostics and output, by the caller, on their own cadence (between
//!    `advance` calls, where the state is always a whole step's), through
//!    the whole-bed reads of [`whole_bed`], collective on ranks.
//!
//! The phases run on a [`team`] of the pool's threads, held awake through a
//! batch of steps, each member on the same share of the particles every
//! step.
//!
//! The contact law is written once, in [`contact`]; the analysis of the
//! logs and frames (silo-tools) is in [`analysis`]. The state (particles,
//! springs, time, RNG) is apart from the workspace (lists, grid, scratch).

pub mod accuracy;
pub mod analysis;
pub mod bench;
pub mod cli;
pub mod clock;
pub mod config;
pub mod contact;
pub mod decomp;
pub mod diagnostics;
pub mod discharge;
pub mod exact_sum;
pub mod forces;
pub mod integrate;
pub mod io;
pub mod math;
pub mod neighbor;
pub mod pack;
pub mod pack_keeper;
pub mod particles;
pub mod restart;
pub mod run;
pub mod scalars;
pub mod scene;
pub mod stage_timers;
pub mod state;
pub mod step;
pub mod team;
pub mod threads;
pub mod whole_bed;
