//! Velocity Verlet for translation and rotation: a half kick with the old
//! forces and a drift, forces at the new positions, a second half kick
//! (applied by `forces::accumulate` as it sums the new forces, through
//! [`finish_step`]).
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

    /// `v += (F/m + g) dt/2`: the one place a velocity is kicked.
    #[inline(always)]
    pub fn velocity(&self, v: &mut Vec3, f: &Vec3) {
        *v += self.per_mass * f + self.gravity;
    }

    /// `w += T/I dt/2`: the one place an angular velocity is kicked.
    #[inline(always)]
    pub fn angular(&self, w: &mut Vec3, t: &Vec3) {
        *w += self.per_inertia * t;
    }
}

/// One particle's share of a fused next half step (see [`Drift`]): its
/// position, the position its lists were built from, and the step.
#[derive(Debug)]
pub struct NextDrift<'a> {
    pub x: &'a mut Vec3,
    pub reference: &'a Vec3,
    pub dt: Real,
    /// Kick the angular velocity too.
    pub spin: bool,
}

/// The end of one particle's step, wherever its forces are summed: the
/// second half kick with the new force `f` and torque `t`, then with
/// `next` the next step's first half kick and drift (the same arithmetic
/// as [`kick_drift`]), whose squared displacement is returned.
#[inline(always)]
pub fn finish_step(
    h: &HalfKick,
    v: &mut Vec3,
    w: &mut Vec3,
    f: &Vec3,
    t: &Vec3,
    next: Option<NextDrift>,
) -> Option<Real> {
    h.velocity(v, f);
    h.angular(w, t);
    let n = next?;
    let d2 = kick_drift_one(n.x, v, f, n.reference, h, n.dt);
    if n.spin {
        h.angular(w, t);
    }
    Some(d2)
}

/// The first half of the next step, fused into the sums of this one
/// (`forces::accumulate`) when nothing reads the state between the two
/// (between the steps of `Simulation::advance`): the same arithmetic as [`kick_drift`],
/// particle by particle, while the new force is still in cache. The
/// displacement is measured from the lists' build positions (`ref_pos`).
#[derive(Debug)]
pub struct Drift<'a> {
    /// Time step, s.
    pub dt: Real,
    /// Integrate angular velocity.
    pub spin: bool,
    /// Squared displacement beyond which `beyond[k]` is set.
    pub limit2: Real,
    pub beyond: &'a mut [bool],
}

/// One particle's half kick `v += (F/m + g) dt/2` and drift `x += v dt`;
/// its squared displacement from `r`, infinite when not a number.
#[inline(always)]
fn kick_drift_one(x: &mut Vec3, v: &mut Vec3, f: &Vec3, r: &Vec3, h: &HalfKick, dt: Real) -> Real {
    h.velocity(v, f);
    *x += dt * *v;
    let d2 = (*x - r).norm_squared();
    if d2.is_nan() {
        Real::INFINITY
    } else {
        d2
    }
}

/// First half: v += (F/m + g) dt/2, w += T/I dt/2, x += v dt. Returns the
/// largest squared displacement from `reference` (the positions of the last
/// neighbour build), infinite when a position is not finite, and sets
/// `beyond[k]` when particle k's squared displacement exceeds `limit2`.
/// `h` is the half kick of `dt` (its `per_inertia` is applied when `spin`).
pub fn kick_drift(
    p: &mut Particles,
    reference: &[Vec3],
    h: &HalfKick,
    dt: Real,
    spin: bool,
    limit2: Real,
    beyond: &mut [bool],
) -> Real {
    let max2 = p
        .pos
        .par_iter_mut()
        .zip(p.vel.par_iter_mut())
        .zip(p.force.par_iter())
        .zip(reference.par_iter())
        .zip(beyond.par_iter_mut())
        .with_min_len(512)
        .map(|((((x, v), f), r), b)| {
            let d2 = kick_drift_one(x, v, f, r, h, dt);
            *b = d2 > limit2;
            d2
        })
        .reduce(|| 0.0, Real::max);
    if spin {
        p.omega
            .par_iter_mut()
            .zip(p.torque.par_iter())
            .with_min_len(512)
            .for_each(|(w, t)| h.angular(w, t));
    }
    max2
}
