//! The force loops: particle pairs, then walls, then the per-particle sums.
//!
//! Each pass writes only its own slots, so it runs on rayon threads without
//! locks or atomics; the sums then read the slots of each particle in the
//! canonical list order, which makes the result independent of the thread
//! count (see `neighbor::verlet_list`).

mod simd;

use simd::CHUNK;
pub use simd::{Kernel, LANES};

use crate::contact::{contact_force, ContactParams};
use crate::integrate::HalfKick;
use crate::math::{Real, Vec3};
use crate::neighbor::{NeighborLists, PairSlot, SlotForce, WallSlot, REVERSE};
use crate::particles::Particles;
use crate::scene::Scene;
use rayon::prelude::*;

/// Contact parameters of a scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceParams {
    /// Particle-particle contacts (m_eff = m / 2).
    pub pair: ContactParams,
    /// Particle-wall contacts (m_eff = m).
    pub wall: ContactParams,
    /// Particle radius, m.
    pub radius: Real,
}

/// Pair forces into the pair slots, in parallel chunks. `spring_dt` is the
/// step the springs advance by (0 for the very first evaluation of a new
/// state).
pub fn pair_pass(
    pairs: &mut [PairSlot],
    out: &mut [SlotForce],
    p: &Particles,
    fp: &ForceParams,
    spring_dt: Real,
) {
    let kernel = Kernel::detect();
    pairs
        .par_chunks_mut(CHUNK)
        .zip(out.par_chunks_mut(CHUNK))
        .for_each(|(chunk, out)| pair_pass_with(kernel, chunk, out, p, fp, spring_dt));
}

/// The pair pass with a given kernel, serial (one chunk of the parallel
/// pass; the tests compare kernels with it: they give the same bits).
pub fn pair_pass_with(
    kernel: Kernel,
    pairs: &mut [PairSlot],
    out: &mut [SlotForce],
    p: &Particles,
    fp: &ForceParams,
    spring_dt: Real,
) {
    let (c, r) = (&fp.pair, fp.radius);
    if c.mu > 0.0 {
        simd::pair_chunk::<true>(kernel, pairs, out, p, c, r, spring_dt)
    } else {
        simd::pair_chunk::<false>(kernel, pairs, out, p, c, r, spring_dt)
    }
}

/// One pair slot: the contact law if the spheres touch, else an open slot.
#[inline(always)]
fn pair_slot<const FRICTION: bool>(
    s: &mut PairSlot,
    p: &Particles,
    c: &ContactParams,
    r: Real,
    spring_dt: Real,
) -> SlotForce {
    let (i, j) = (s.i as usize, s.j as usize);
    let d = p.pos[j] - p.pos[i];
    let dist2 = d.norm_squared();
    if dist2 >= 4.0 * r * r {
        s.spring = Vec3::zeros();
        return SlotForce::default();
    }
    let dist = dist2.sqrt();
    // One division, not three: n = d / |d|.
    let n = d * (1.0 / dist);
    let mut v_rel = p.vel[i] - p.vel[j];
    if FRICTION {
        v_rel += (r * (p.omega[i] + p.omega[j])).cross(&n);
    }
    contact_force::<FRICTION>(c, 2.0 * r - dist, &n, &v_rel, &mut s.spring, spring_dt).into()
}

/// Wall forces into the wall slots, in parallel chunks.
pub fn wall_pass(
    walls: &mut [WallSlot],
    out: &mut [SlotForce],
    p: &Particles,
    scene: &Scene,
    fp: &ForceParams,
    spring_dt: Real,
) {
    let kernel = Kernel::detect();
    walls
        .par_chunks_mut(CHUNK)
        .zip(out.par_chunks_mut(CHUNK))
        .for_each(|(chunk, out)| wall_pass_with(kernel, chunk, out, p, scene, fp, spring_dt));
}

/// The wall pass with a given kernel, serial (one chunk of the parallel
/// pass, and what the tests compare kernels with).
pub fn wall_pass_with(
    kernel: Kernel,
    walls: &mut [WallSlot],
    out: &mut [SlotForce],
    p: &Particles,
    scene: &Scene,
    fp: &ForceParams,
    spring_dt: Real,
) {
    if fp.wall.mu > 0.0 {
        simd::wall_chunk::<true>(kernel, walls, out, p, scene, fp, spring_dt)
    } else {
        simd::wall_chunk::<false>(kernel, walls, out, p, scene, fp, spring_dt)
    }
}

/// One wall slot: the contact law if the sphere touches the feature, else
/// an open slot.
#[inline(always)]
fn wall_slot<const FRICTION: bool>(
    s: &mut WallSlot,
    p: &Particles,
    scene: &Scene,
    fp: &ForceParams,
    spring_dt: Real,
) -> SlotForce {
    let r = fp.radius;
    let i = s.i as usize;
    match scene.touch(scene.features[s.feature as usize], &p.pos[i], r) {
        None => {
            s.spring = Vec3::zeros();
            SlotForce::default()
        }
        Some(t) => {
            // Normal from the particle towards the wall.
            let n = -t.normal;
            let mut v_rel = p.vel[i];
            if FRICTION {
                v_rel += (r * p.omega[i]).cross(&n);
            }
            contact_force::<FRICTION>(&fp.wall, t.delta, &n, &v_rel, &mut s.spring, spring_dt)
                .into()
        }
    }
}

/// Particles per rayon task of the sums.
const SUM_CHUNK: usize = 256;

/// Sum the slots into each particle's force and torque, in list order, and
/// apply the second half kick with them when `kick` is given. Particles with
/// extra slots (fast particles and their partners, `neighbor::fast`) get
/// those added after the listed slots, in slot order, before their kick.
pub fn accumulate(lists: &NeighborLists, p: &mut Particles, radius: Real, kick: Option<HalfKick>) {
    let marks = &lists.extra_mark;
    // Chunks with a plain inner loop: a closure per particle was a call
    // per particle.
    p.force
        .par_chunks_mut(SUM_CHUNK)
        .zip(p.torque.par_chunks_mut(SUM_CHUNK))
        .zip(p.vel.par_chunks_mut(SUM_CHUNK))
        .zip(p.omega.par_chunks_mut(SUM_CHUNK))
        .enumerate()
        .for_each(|(c, (((f, t), v), om))| {
            let first = c * SUM_CHUNK;
            for o in 0..f.len() {
                let k = first + o;
                let mut fs = Vec3::zeros();
                let mut ts = Vec3::zeros();
                // Own slots, then those where k is j, in one loop (fs + (-f)
                // is fs - f exactly); then walls.
                let slots = lists.sum_start[k] as usize..lists.sum_start[k + 1] as usize;
                for &e in &lists.sum_slots[slots] {
                    let s = &lists.pair_force[(e & !REVERSE) as usize];
                    let sign = if e & REVERSE != 0 { -1.0 } else { 1.0 };
                    fs += sign * s.force;
                    ts += s.torque_dir;
                }
                let w = lists.wall_start[k] as usize..lists.wall_start[k + 1] as usize;
                for s in &lists.wall_force[w] {
                    fs += s.force;
                    ts += s.torque_dir;
                }
                f[o] = fs;
                if marks[k] {
                    // Partial sums; `add_extras` finishes this particle.
                    t[o] = ts;
                    continue;
                }
                let tq = radius * ts;
                t[o] = tq;
                if let Some(h) = kick {
                    v[o] += h.per_mass * fs + h.gravity;
                    om[o] += h.per_inertia * tq;
                }
            }
        });
    add_extras(lists, p, radius, kick);
}

/// The extra slots' share of the sums, serial (they are few), then the
/// torque and the kick of the particles that have them.
fn add_extras(lists: &NeighborLists, p: &mut Particles, radius: Real, kick: Option<HalfKick>) {
    if lists.extra_particles.is_empty() {
        return;
    }
    let (listed, listed_w) = (lists.listed_pairs(), lists.listed_walls());
    for (s, f) in lists.pairs[listed..]
        .iter()
        .zip(&lists.pair_force[listed..])
    {
        let (i, j) = (s.i as usize, s.j as usize);
        p.force[i] += f.force;
        p.torque[i] += f.torque_dir;
        p.force[j] -= f.force;
        p.torque[j] += f.torque_dir;
    }
    for (s, f) in lists.walls[listed_w..]
        .iter()
        .zip(&lists.wall_force[listed_w..])
    {
        let i = s.i as usize;
        p.force[i] += f.force;
        p.torque[i] += f.torque_dir;
    }
    for &k in &lists.extra_particles {
        let k = k as usize;
        let fs = p.force[k];
        p.torque[k] *= radius;
        if let Some(h) = kick {
            p.vel[k] += h.per_mass * fs + h.gravity;
            p.omega[k] += h.per_inertia * p.torque[k];
        }
    }
}
