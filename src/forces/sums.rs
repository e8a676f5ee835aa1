//! The per-particle sums: each particle's chunk sums, then its wall slots,
//! then its extra slots, in that fixed order (the same bits on any thread
//! count), with the second half kick, and inside `run_steps` the next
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
const SUM_CHUNK: usize = 256;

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
    let next_of = drift.as_ref().map(|d| (d.dt, d.spin, d.limit2));
    let f = Shards::new(&mut p.force, SUM_CHUNK);
    let t = Shards::new(&mut p.torque, SUM_CHUNK);
    let v = Shards::new(&mut p.vel, SUM_CHUNK);
    let om = Shards::new(&mut p.omega, SUM_CHUNK);
    let x = Shards::new(&mut p.pos, SUM_CHUNK);
    let mut no_flags = [];
    let flags = match &mut drift {
        Some(d) => Shards::new(&mut *d.beyond, SUM_CHUNK),
        None => Shards::new(&mut no_flags, SUM_CHUNK),
    };
    // Squared displacements are never negative (NaN is made infinite), so
    // the order of their bits is the order of their values.
    let max2_bits = AtomicU64::new(0.0f64.to_bits());
    // SAFETY: the team runs each task of a phase once: chunk c of every
    // particle array is task c's alone.
    team.run(&[f.count()], None, &|_, c| unsafe {
        let s = ParticleChunk {
            a: c * SUM_CHUNK,
            f: f.get(c),
            t: t.get(c),
            v: v.get(c),
            om: om.get(c),
        };
        let next = next_of.map(|(dt, spin, limit2)| NextHalf {
            x: x.get(c),
            flags: flags.get(c),
            reference: ref_pos,
            dt,
            spin,
            limit2,
        });
        let max2 = sum_chunk(&sl, s, radius, kick, next);
        max2_bits.fetch_max(max2.to_bits(), Ordering::Relaxed);
    });
    let max2 = f64::from_bits(max2_bits.into_inner());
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
struct ParticleChunk<'a> {
    a: usize,
    f: &'a mut [Vec3],
    t: &'a mut [Vec3],
    v: &'a mut [Vec3],
    om: &'a mut [Vec3],
}

/// The fused next half step of one task's particles (see [`Drift`]).
struct NextHalf<'a> {
    x: &'a mut [Vec3],
    flags: &'a mut [bool],
    reference: &'a [Vec3],
    dt: Real,
    spin: bool,
    limit2: Real,
}

/// The sums (and kicks, and fused drift) of one task's particles; the
/// largest squared displacement of the drift.
fn sum_chunk(
    lists: &SumLists,
    s: ParticleChunk,
    radius: Real,
    kick: Option<HalfKick>,
    mut next: Option<NextHalf>,
) -> Real {
    let ParticleChunk { a, f, t, v, om } = s;
    let sums = &lists.sums;
    let b = a + f.len();
    f.fill(Vec3::zeros());
    t.fill(Vec3::zeros());
    for chunk in sums.reaching(a, b) {
        // SAFETY: this task's particles [a, b) are its own; no other task
        // takes their entries.
        let (acc, from) = unsafe { sums.take(chunk, a, b) };
        let to = from + acc.len();
        for ((f, t), e) in f[from - a..to - a]
            .iter_mut()
            .zip(&mut t[from - a..to - a])
            .zip(acc)
        {
            *f += e.force;
            *t += e.torque_dir;
            *e = PairSum::default();
        }
    }
    let w = lists.wall_start[a] as usize..lists.wall_start[b] as usize;
    for (s, wf) in lists.walls[w.clone()].iter().zip(&lists.wall_force[w]) {
        let o = s.i as usize - a;
        f[o] += wf.force;
        t[o] += wf.torque_dir;
    }
    let marks = &lists.marks[a..b];
    let mut max2: Real = 0.0;
    for o in 0..f.len() {
        if marks[o] {
            // Partial sums; `add_extras` finishes this particle.
            continue;
        }
        t[o] *= radius;
        let Some(h) = &kick else { continue };
        // One call per arm, so that each inlines without the other's test.
        match next.as_mut() {
            None => {
                finish_step(h, &mut v[o], &mut om[o], &f[o], &t[o], None);
            }
            Some(n) => {
                let then = NextDrift {
                    x: &mut n.x[o],
                    reference: &n.reference[a + o],
                    dt: n.dt,
                    spin: n.spin,
                };
                if let Some(d2) = finish_step(h, &mut v[o], &mut om[o], &f[o], &t[o], Some(then)) {
                    n.flags[o] = d2 > n.limit2;
                    max2 = max2.max(d2);
                }
            }
        }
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
