//! The per-particle sums: each particle's chunk sums, then its wall slots,
//! then its extra slots, in that fixed order (the same bits on any thread
//! count), with the second half kick, and inside `Simulation::advance` the next
//! step's first half kick and drift, applied as each sum is made: one pass
//! over the particles a step.

use super::chunk_sums::{Drain, PairSum};
use super::{ForceWorkspace, SlotForce};
use crate::integrate::{finish_step, Drift, HalfKick, NextDrift};
use crate::math::{Real, Vec3};
use crate::neighbor::{NeighborLists, WallSlot};
use crate::particles::Particles;
use crate::team::{Shards, Team};
use std::sync::atomic::{AtomicU64, Ordering};

/// Particles per task of the sums.
pub(super) const SUM_CHUNK: usize = 256;

/// Sum the chunk sums and the wall slots into each particle's force and
/// torque, and apply the second half kick with them when `kick` is given:
/// per particle, the chunks in order, then its wall slots in slot order.
/// Particles with extra slots (fast particles and their partners,
/// `neighbor::fast`) get those added after, in slot order, before their
/// kick. With `drift` (and a kick), each particle then takes the next
/// step's first half kick and drift; the largest squared displacement of
/// that drift is returned (0 without one). Each chunk entry is zeroed as it
/// is read, which leaves the chunk arrays ready for the next pair pass.
pub fn accumulate(
    team: &Team,
    lists: &NeighborLists,
    work: &mut ForceWorkspace,
    p: &mut Particles,
    radius: Real,
    kick: Option<HalfKick>,
    drift: Option<Drift>,
) -> Real {
    let n = p.len();
    let ForceWorkspace {
        pair_force,
        wall_force,
        chunk_sums,
    } = work;
    let ref_pos = &lists.ref_pos;
    let sl = SumLists {
        sums: chunk_sums.drain(),
        marks: &lists.extra_mark,
        wall_start: &lists.wall_start,
        walls: &lists.walls,
        wall_force,
    };
    assert!(
        sl.marks.len() == n && sl.wall_start.len() == n + 1,
        "lists of the particles"
    );
    // The fused drift needs the kick it follows.
    let mut drift = drift.filter(|_| kick.is_some());
    if let Some(d) = &drift {
        assert!(
            d.beyond.len() == n && ref_pos.len() == n,
            "drift arrays of the particles"
        );
    }
    let shards = ParticleShards::new(p, drift.as_mut(), ref_pos);
    let max2 = shards.run(team, &|s, next| sum_chunk(&sl, s, radius, kick, next));
    max2.max(add_extras(
        lists, pair_force, wall_force, p, radius, kick, drift,
    ))
}

/// What the per-particle sums read of the lists (and the chunk arrays
/// they zero as they read them).
struct SumLists<'a> {
    sums: Drain<'a>,
    marks: &'a [bool],
    wall_start: &'a [u32],
    walls: &'a [WallSlot],
    wall_force: &'a [SlotForce],
}

/// One task's particles `[a, a + f.len())`: their force, torque, velocity
/// and angular velocity.
pub(super) struct ParticleChunk<'a> {
    pub a: usize,
    pub f: &'a mut [Vec3],
    pub t: &'a mut [Vec3],
    pub v: &'a mut [Vec3],
    pub om: &'a mut [Vec3],
}

/// The fused next half step of one task's particles (see [`Drift`]).
pub(super) struct NextHalf<'a> {
    x: &'a mut [Vec3],
    flags: &'a mut [bool],
    reference: &'a [Vec3],
    dt: Real,
    spin: bool,
    limit2: Real,
}

/// The particle arrays of one sums phase, lent in tasks of `SUM_CHUNK`
/// particles: what both sum orders (`accumulate` and
/// `super::accumulate_canonical`) hand to each task.
pub(super) struct ParticleShards<'a> {
    f: Shards<'a, Vec3>,
    t: Shards<'a, Vec3>,
    v: Shards<'a, Vec3>,
    om: Shards<'a, Vec3>,
    x: Shards<'a, Vec3>,
    flags: Shards<'a, bool>,
    reference: &'a [Vec3],
    /// The fused drift's dt, spin and limit2, when there is one.
    next: Option<(Real, bool, Real)>,
}

impl<'a> ParticleShards<'a> {
    /// `p`'s arrays, and with `drift` its flags, for a phase whose drift
    /// measures displacements from `reference`.
    pub(super) fn new(
        p: &'a mut Particles,
        drift: Option<&'a mut Drift>,
        reference: &'a [Vec3],
    ) -> Self {
        let next = drift.as_ref().map(|d| (d.dt, d.spin, d.limit2));
        let flags = match drift {
            Some(d) => Shards::new(&mut *d.beyond, SUM_CHUNK),
            None => Shards::new(&mut [], SUM_CHUNK),
        };
        ParticleShards {
            f: Shards::new(&mut p.force, SUM_CHUNK),
            t: Shards::new(&mut p.torque, SUM_CHUNK),
            v: Shards::new(&mut p.vel, SUM_CHUNK),
            om: Shards::new(&mut p.omega, SUM_CHUNK),
            x: Shards::new(&mut p.pos, SUM_CHUNK),
            flags,
            reference,
            next,
        }
    }

    /// `task` on every task's particles over the team; the largest squared
    /// displacement any task returned (0 without a drift).
    pub(super) fn run(
        &self,
        team: &Team,
        task: &(dyn Fn(ParticleChunk, Option<NextHalf>) -> Real + Sync),
    ) -> Real {
        // Squared displacements are never negative (NaN is made infinite),
        // so the order of their bits is the order of their values.
        let max2_bits = AtomicU64::new(0.0f64.to_bits());
        // SAFETY: the team runs each task of a phase once: chunk c of every
        // particle array is task c's alone.
        team.run(&[self.f.count()], None, &|_, c| unsafe {
            let s = ParticleChunk {
                a: c * SUM_CHUNK,
                f: self.f.get(c),
                t: self.t.get(c),
                v: self.v.get(c),
                om: self.om.get(c),
            };
            let next = self.next.map(|(dt, spin, limit2)| NextHalf {
                x: self.x.get(c),
                flags: self.flags.get(c),
                reference: self.reference,
                dt,
                spin,
                limit2,
            });
            let max2 = task(s, next);
            max2_bits.fetch_max(max2.to_bits(), Ordering::Relaxed);
        });
        f64::from_bits(max2_bits.into_inner())
    }
}

/// Task particle `o` (force and torque summed): the second half kick and,
/// with `next`, the next step's first half kick and drift, flagging it past
/// the limit; its squared displacement (0 without a drift).
#[inline(always)]
pub(super) fn finish_particle(
    h: &HalfKick,
    s: &mut ParticleChunk,
    o: usize,
    next: Option<&mut NextHalf>,
) -> Real {
    // One call per arm, so that each inlines without the other's test.
    match next {
        None => {
            finish_step(h, &mut s.v[o], &mut s.om[o], &s.f[o], &s.t[o], None);
            0.0
        }
        Some(n) => {
            let then = NextDrift {
                x: &mut n.x[o],
                reference: &n.reference[s.a + o],
                dt: n.dt,
                spin: n.spin,
            };
            match finish_step(h, &mut s.v[o], &mut s.om[o], &s.f[o], &s.t[o], Some(then)) {
                Some(d2) => {
                    n.flags[o] = d2 > n.limit2;
                    d2
                }
                None => 0.0,
            }
        }
    }
}

/// The sums (and kicks, and fused drift) of one task's particles; the
/// largest squared displacement of the drift.
fn sum_chunk(
    lists: &SumLists,
    mut s: ParticleChunk,
    radius: Real,
    kick: Option<HalfKick>,
    mut next: Option<NextHalf>,
) -> Real {
    let a = s.a;
    let sums = &lists.sums;
    let b = a + s.f.len();
    s.f.fill(Vec3::zeros());
    s.t.fill(Vec3::zeros());
    for chunk in sums.reaching(a, b) {
        // SAFETY: this task's particles [a, b) are its own; no other task
        // takes their entries.
        for (acc, from) in unsafe { sums.take(chunk, a, b) } {
            let to = from + acc.len();
            for ((f, t), e) in s.f[from - a..to - a]
                .iter_mut()
                .zip(&mut s.t[from - a..to - a])
                .zip(acc)
            {
                *f += e.force;
                *t += e.torque_dir;
                *e = PairSum::default();
            }
        }
    }
    let w = lists.wall_start[a] as usize..lists.wall_start[b] as usize;
    for (w, wf) in lists.walls[w.clone()].iter().zip(&lists.wall_force[w]) {
        let o = w.i as usize - a;
        s.f[o] += wf.force;
        s.t[o] += wf.torque_dir;
    }
    let marks = &lists.marks[a..b];
    let mut max2: Real = 0.0;
    for (o, &marked) in marks.iter().enumerate() {
        if marked {
            // Partial sums; `add_extras` finishes this particle.
            continue;
        }
        s.t[o] *= radius;
        let Some(h) = &kick else { continue };
        max2 = max2.max(finish_particle(h, &mut s, o, next.as_mut()));
    }
    max2
}

/// The extra slots' share of the sums, serial (they are few), then the
/// torque, the kick and the fused drift of the particles that have them.
fn add_extras(
    lists: &NeighborLists,
    pair_force: &[SlotForce],
    wall_force: &[SlotForce],
    p: &mut Particles,
    radius: Real,
    kick: Option<HalfKick>,
    mut drift: Option<Drift>,
) -> Real {
    if lists.extra_particles.is_empty() {
        return 0.0;
    }
    let (listed, listed_w) = (lists.listed_pairs(), lists.listed_walls());
    for (s, f) in lists.pairs[listed..].iter().zip(&pair_force[listed..]) {
        let (i, j) = (s.i as usize, s.j as usize);
        p.force[i] += f.force;
        p.torque[i] += f.torque_dir;
        p.force[j] -= f.force;
        p.torque[j] += f.torque_dir;
    }
    for (s, f) in lists.walls[listed_w..].iter().zip(&wall_force[listed_w..]) {
        let i = s.i as usize;
        p.force[i] += f.force;
        p.torque[i] += f.torque_dir;
    }
    let mut max2: Real = 0.0;
    for &k in &lists.extra_particles {
        let k = k as usize;
        p.torque[k] *= radius;
        let Some(h) = &kick else { continue };
        let then = drift.as_ref().map(|d| NextDrift {
            x: &mut p.pos[k],
            reference: &lists.ref_pos[k],
            dt: d.dt,
            spin: d.spin,
        });
        let (f, t) = (&p.force[k], &p.torque[k]);
        if let Some(d2) = finish_step(h, &mut p.vel[k], &mut p.omega[k], f, t, then) {
            let d = drift.as_mut().expect("a drift was asked for");
            d.beyond[k] = d2 > d.limit2;
            max2 = max2.max(d2);
        }
    }
    max2
}
