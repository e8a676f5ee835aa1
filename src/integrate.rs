//! Velocity Verlet for translation and rotation: a half kick with the old
//! forces and a drift, forces at the new positions, a second half kick.
//! Second order, time-reversible for conservative forces; velocity-dependent
//! damping sees the half-step velocity (as LAMMPS `fix nve/sphere`).

use crate::math::{Real, Vec3};
use crate::particles::{ParticleKind, Particles};
use rayon::prelude::*;

/// First half: v += (F/m + g) dt/2, w += T/I dt/2, x += v dt.
pub fn kick_drift(p: &mut Particles, kind: &ParticleKind, g: Vec3, dt: Real, spin: bool) {
    let (hm, hi) = (0.5 * dt / kind.mass, 0.5 * dt / kind.inertia);
    let hg = 0.5 * dt * g;
    p.pos
        .par_iter_mut()
        .zip(p.vel.par_iter_mut())
        .zip(p.force.par_iter())
        .with_min_len(512)
        .for_each(|((x, v), f)| {
            *v += hm * f + hg;
            *x += dt * *v;
        });
    if spin {
        p.omega
            .par_iter_mut()
            .zip(p.torque.par_iter())
            .with_min_len(512)
            .for_each(|(w, t)| *w += hi * t);
    }
}

/// Second half: v += (F/m + g) dt/2, w += T/I dt/2 with the new forces.
pub fn kick(p: &mut Particles, kind: &ParticleKind, g: Vec3, dt: Real, spin: bool) {
    let (hm, hi) = (0.5 * dt / kind.mass, 0.5 * dt / kind.inertia);
    let hg = 0.5 * dt * g;
    p.vel
        .par_iter_mut()
        .zip(p.force.par_iter())
        .with_min_len(512)
        .for_each(|(v, f)| *v += hm * f + hg);
    if spin {
        p.omega
            .par_iter_mut()
            .zip(p.torque.par_iter())
            .with_min_len(512)
            .for_each(|(w, t)| *w += hi * t);
    }
}
