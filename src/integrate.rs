//! Velocity Verlet for translation and rotation: a half kick with the old
//! forces and a drift, forces at the new positions, a second half kick
//! (applied by `forces::accumulate` as it sums the new forces).
//! Second order, time-reversible for conservative forces; velocity-dependent
//! damping sees the half-step velocity (as LAMMPS `fix nve/sphere`).

use crate::math::{Real, Vec3};
use crate::particles::{ParticleKind, Particles};
use rayon::prelude::*;

/// The second half kick, applied where the new force is summed
/// (`forces::accumulate`), so that the particles are visited once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfKick {
    /// dt / (2 m).
    pub per_mass: Real,
    /// g dt / 2.
    pub gravity: Vec3,
    /// dt / (2 I), or 0 when rotation is not integrated.
    pub per_inertia: Real,
}

impl HalfKick {
    pub fn new(kind: &ParticleKind, g: Vec3, dt: Real, spin: bool) -> Self {
        HalfKick {
            per_mass: 0.5 * dt / kind.mass,
            gravity: 0.5 * dt * g,
            per_inertia: if spin { 0.5 * dt / kind.inertia } else { 0.0 },
        }
    }
}

/// First half: v += (F/m + g) dt/2, w += T/I dt/2, x += v dt. Returns the
/// largest squared displacement from `reference` (the positions of the last
/// neighbour build), infinite when a position is not finite, and sets
/// `beyond[k]` when particle k's squared displacement exceeds `limit2`.
#[allow(clippy::too_many_arguments)]
pub fn kick_drift(
    p: &mut Particles,
    reference: &[Vec3],
    kind: &ParticleKind,
    g: Vec3,
    dt: Real,
    spin: bool,
    limit2: Real,
    beyond: &mut [bool],
) -> Real {
    let (hm, hi) = (0.5 * dt / kind.mass, 0.5 * dt / kind.inertia);
    let hg = 0.5 * dt * g;
    let max2 = p
        .pos
        .par_iter_mut()
        .zip(p.vel.par_iter_mut())
        .zip(p.force.par_iter())
        .zip(reference.par_iter())
        .zip(beyond.par_iter_mut())
        .with_min_len(512)
        .map(|((((x, v), f), r), b)| {
            *v += hm * f + hg;
            *x += dt * *v;
            let d2 = (*x - r).norm_squared();
            *b = d2 > limit2;
            if d2.is_nan() {
                Real::INFINITY
            } else {
                d2
            }
        })
        .reduce(|| 0.0, Real::max);
    if spin {
        p.omega
            .par_iter_mut()
            .zip(p.torque.par_iter())
            .with_min_len(512)
            .for_each(|(w, t)| *w += hi * t);
    }
    max2
}
