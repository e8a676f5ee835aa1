//! What the force passes write beside the lists: each slot's last force and
//! the chunk arrays of the pair sums. Workspace, like the lists themselves:
//! fitted to them after every build and every update of the extra slots,
//! never stored (a resumed run recomputes it).

use super::chunk_sums::ChunkSums;
use crate::contact::ContactForce;
use crate::math::Vec3;
use crate::neighbor::NeighborLists;

/// What a contact did in the last force evaluation that recorded it (every
/// evaluation, for extra slots and walls; see `Simulation::record_every`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C)]
pub struct SlotForce {
    /// Force on the slot's particle i, N (a pair's j gets minus this).
    pub force: Vec3,
    /// n x F_t, N (see `contact::ContactForce::torque_dir`).
    pub torque_dir: Vec3,
}

impl From<ContactForce> for SlotForce {
    fn from(c: ContactForce) -> Self {
        SlotForce {
            force: c.force,
            torque_dir: c.torque_dir,
        }
    }
}

/// The slot forces and chunk sums of one set of lists.
#[derive(Debug, Clone, Default)]
pub struct ForceWorkspace {
    /// Last forces of the pair slots (`NeighborLists::pairs`), slot by slot.
    pub pair_force: Vec<SlotForce>,
    /// Last forces of the wall slots (`NeighborLists::walls`), slot by slot.
    pub wall_force: Vec<SlotForce>,
    /// The per-chunk pair sums, laid out for the listed pairs.
    pub chunk_sums: ChunkSums,
}

impl ForceWorkspace {
    /// After a build of `lists`: the chunk arrays laid out for the listed
    /// pairs, every slot force zero, with headroom so that the next builds
    /// and the extra slots of fast particles reuse the buffers.
    pub fn fit_build(&mut self, lists: &NeighborLists) {
        self.chunk_sums
            .lay_out(&lists.pairs[..lists.listed_pairs()]);
        let spare = |len: usize| len / 4 + 16;
        for (forces, len) in [
            (&mut self.pair_force, lists.pairs.len()),
            (&mut self.wall_force, lists.walls.len()),
        ] {
            forces.clear();
            forces.resize(len, SlotForce::default());
            forces.reserve(spare(len));
        }
    }

    /// After the extra slots of `lists` changed: the listed slots keep
    /// their forces, the extra ones start at zero.
    pub fn fit_extras(&mut self, lists: &NeighborLists) {
        for (forces, listed, len) in [
            (
                &mut self.pair_force,
                lists.listed_pairs(),
                lists.pairs.len(),
            ),
            (
                &mut self.wall_force,
                lists.listed_walls(),
                lists.walls.len(),
            ),
        ] {
            forces.truncate(listed);
            forces.resize(len, SlotForce::default());
        }
    }
}
