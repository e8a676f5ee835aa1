//! The whole bed's scalars at one instant, as plain data: what the log's
//! rows hold and what packing and the bench read. Below `io` (which writes
//! them) and `diagnostics` (which measures them).

use crate::math::Real;

/// Scalars of one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Diagnostics {
    /// Paper Eq. 4: sum over particles of the |F| of each of their contacts,
    /// over N_p and m g. Each particle pair counts twice (once per particle).
    pub mean_force: Real,
    /// The particle-particle part of `mean_force`.
    pub mean_force_pp: Real,
    /// The particle-wall part of `mean_force`.
    pub mean_force_wall: Real,
    /// Paper Eq. 5: mean |v|, m/s.
    pub mean_speed: Real,
    /// The part of `mean_speed` from spheres that carry a contact force
    /// (sum of their |v| over N_p): the bed without what flies over it.
    pub mean_speed_bed: Real,
    /// The part from spheres that touch nothing (sum of their |v| over
    /// N_p): in a recirculating silo mostly the reinserted spheres falling
    /// onto the bed and those bouncing off it, whose speed would otherwise
    /// add to <V> something the bed's own motion does not do.
    pub mean_speed_free: Real,
    /// Spheres that touch nothing (no contact force this step).
    pub free: usize,
    /// Largest |v|, m/s.
    pub max_speed: Real,
    /// Translational kinetic energy, J.
    pub ke_trans: Real,
    /// Rotational kinetic energy, J.
    pub ke_rot: Real,
    /// Gravitational potential energy relative to the origin, J.
    pub potential: Real,
    /// Energy stored in the normal springs, sum of 1/2 k_n delta^2, J: the
    /// potential of the linear spring (Hertzian: 2/5 k_n sqrt(delta / d)
    /// delta^2). What a contact that the no-attraction
    /// rule ends at delta > 0 still holds is lost as it opens (the total
    /// falls), never returned.
    pub elastic_normal: Real,
    /// Work the tangential springs hold, J: per contact 1/2 k_t |xi|^2 with
    /// the spring force k_t |xi| capped at the Coulomb limit mu F_n of the
    /// last force evaluation (see `tangential_stored`): what the springs can
    /// give back, not the length the slip rule left them.
    pub elastic_tangential: Real,
    /// Overlapping particle pairs.
    pub contacts_pp: usize,
    /// Overlapping particle-wall contacts.
    pub contacts_wall: usize,
    /// Largest overlap over the diameter.
    pub max_overlap_d: Real,
    /// Eq. 4 with the normal force alone: the sum over particles of |F_n|
    /// of each of their contacts, over N_p and m g. Apart from `mean_force`
    /// by the friction: what the bed's weight and its impacts press
    /// together, not how much the contacts shear.
    pub mean_normal_force: Real,
    /// Mean vertical velocity v_z, m/s (negative: the bed going down). In a
    /// silo's steady discharge N_p <v_z> is the flux the orifice takes
    /// (minus what falls from the top), where <V> also counts the shuffling.
    pub mean_vz: Real,
    /// Spheres with v_z < 0 (at rest spheres jitter either way, so this is
    /// about half the bed when it is still, and all of it when it flows).
    pub moving_down: usize,
    /// Eq. 4 over the spheres whose centre lies below
    /// `output.lower_bed_height` (their contacts' |F| over their number and
    /// m g): the bed without the top layer that the reinserted spheres hit.
    /// 0 without that height.
    pub mean_force_lower: Real,
    /// Eq. 5 over the same spheres, m/s (0 without the height).
    pub mean_speed_lower: Real,
    /// How many spheres lie below `output.lower_bed_height` (0 without it).
    pub lower_count: usize,
}

impl Diagnostics {
    /// Kinetic plus potential plus normal and tangential elastic energy, J.
    /// Damping, slip and contacts that open with energy left take from it;
    /// the tangential part counts only what the springs can give back, so
    /// the slip rule's resets add nothing to it either (tests/energy.rs).
    /// Beyond that it moves only by velocity Verlet's O(dt^2) error.
    /// Hertzian with friction, the tangential stiffness k_t sqrt(delta / d)
    /// changes with the overlap, so a sticking spring's 1/2 k_t |xi|^2 is no
    /// potential: it grows as the contact is pressed, without work, and the
    /// sum may rise by that (the frictionless sum is conserved,
    /// tests/energy.rs).
    pub fn total_energy(&self) -> Real {
        self.ke_trans + self.ke_rot + self.potential + self.elastic_normal + self.elastic_tangential
    }
}
