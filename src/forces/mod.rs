//! The force loops: particle pairs, then walls, then the per-particle sums.
//!
//! Each pass writes only its own slots, so its tasks run on the team's
//! threads (`crate::team`) without locks; the only atomics are the team's
//! task cursors (one per task of 2048 slots or 256 particles) and the
//! drift's largest displacement (one per task). Pairs are summed per chunk
//! of slots (`chunk_sums`), in an order fixed by the list and the chunk
//! size, which makes the result independent of the thread count.

mod chunk_sums;
mod simd;
mod workspace;

use chunk_sums::Drain;
pub use chunk_sums::{add_packed, ChunkSums, Packed, PairSum};
pub use simd::{Kernel, CHUNK, LANES};
pub use workspace::{ForceWorkspace, SlotForce};

use crate::contact::{contact_force, ContactParams};
use crate::integrate::{finish_step, Drift, HalfKick, NextDrift};
use crate::math::{Real, Vec3};
use crate::neighbor::{NeighborLists, PairSlot, WallSlot};
use crate::particles::Particles;
use crate::scene::Scene;
use crate::team::{Busy, Shards, Team};
use std::sync::atomic::{AtomicU64, Ordering};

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

/// The pair side of a contact phase, as tasks: the listed chunks (each
/// with its chunk array) and the extra slots after them (one task).
struct PairTasks<'a> {
    kernel: Kernel,
    pairs: Shards<'a, PairSlot>,
    out: Shards<'a, SlotForce>,
    sums: Shards<'a, PairSum>,
    lo: &'a [u32],
    extra_pairs: Shards<'a, PairSlot>,
    extra_out: Shards<'a, SlotForce>,
}

impl<'a> PairTasks<'a> {
    fn new(
        kernel: Kernel,
        pairs: &'a mut [PairSlot],
        out: &'a mut [SlotForce],
        sums: &'a mut ChunkSums,
    ) -> Self {
        let ((listed_pairs, listed_out), (extra_pairs, extra_out)) = split_listed(pairs, out, sums);
        let width = sums.width.max(1);
        let extras = extra_pairs.len().max(1);
        PairTasks {
            kernel,
            pairs: Shards::new(listed_pairs, CHUNK),
            out: Shards::new(listed_out, CHUNK),
            sums: Shards::new(&mut sums.sums, width),
            lo: &sums.lo,
            extra_pairs: Shards::new(extra_pairs, extras),
            extra_out: Shards::new(extra_out, extras),
        }
    }

    /// Listed chunk k into its chunk array (and its slot forces when
    /// `record`).
    ///
    /// # Safety
    /// One task per k in a phase.
    unsafe fn listed(
        &self,
        k: usize,
        record: bool,
        p: &Particles,
        fp: &ForceParams,
        spring_dt: Real,
    ) {
        let sums = Some((self.sums.get(k), self.lo[k]));
        let (pairs, out) = (self.pairs.get(k), self.out.get(k));
        pair_chunk_of(self.kernel, pairs, out, record, sums, p, fp, spring_dt)
    }

    /// The extra slots, always recorded (`accumulate` adds them last).
    ///
    /// # Safety
    /// One task in a phase.
    unsafe fn extras(&self, p: &Particles, fp: &ForceParams, spring_dt: Real) {
        let (pairs, out) = (self.extra_pairs.get(0), self.extra_out.get(0));
        pair_chunk_of(self.kernel, pairs, out, true, None, p, fp, spring_dt)
    }
}

/// The wall side of a contact phase: chunks of wall slots, as tasks.
struct WallTasks<'a> {
    kernel: Kernel,
    walls: Shards<'a, WallSlot>,
    out: Shards<'a, SlotForce>,
}

impl<'a> WallTasks<'a> {
    fn new(kernel: Kernel, walls: &'a mut [WallSlot], out: &'a mut [SlotForce]) -> Self {
        assert_eq!(walls.len(), out.len(), "a force per wall slot");
        WallTasks {
            kernel,
            walls: Shards::new(walls, CHUNK),
            out: Shards::new(out, CHUNK),
        }
    }

    /// Wall chunk k.
    ///
    /// # Safety
    /// One task per k in a phase.
    unsafe fn chunk(
        &self,
        k: usize,
        p: &Particles,
        scene: &Scene,
        fp: &ForceParams,
        spring_dt: Real,
    ) {
        let (walls, out) = (self.walls.get(k), self.out.get(k));
        wall_pass_with(self.kernel, walls, out, p, scene, fp, spring_dt)
    }
}

/// The lists of a contact phase's tasks: listed pair chunks, wall chunks,
/// the extra pair slots. The busy time of each lands in `Busy` under it.
pub const PAIR_TASKS: usize = 0;
pub const WALL_TASKS: usize = 1;
pub const EXTRA_TASKS: usize = 2;

/// Pair and wall forces at the current positions, as one team phase (so
/// that a member done with its pairs takes walls): the listed pair slots
/// into their chunk sums (and their slot forces when `record`), the extra
/// pair slots and the wall slots into their slot forces. `spring_dt` is
/// the step the springs advance by (0 for the very first evaluation of a
/// new state). With `busy`, each task list's time is added to it.
#[allow(clippy::too_many_arguments)]
pub fn contact_pass(
    team: &Team,
    lists: &mut NeighborLists,
    work: &mut ForceWorkspace,
    p: &Particles,
    scene: &Scene,
    fp: &ForceParams,
    spring_dt: Real,
    record: bool,
    busy: Option<&Busy>,
) {
    let kernel = Kernel::detect();
    let ForceWorkspace {
        pair_force,
        wall_force,
        chunk_sums,
    } = work;
    let pt = PairTasks::new(kernel, &mut lists.pairs, pair_force, chunk_sums);
    let wt = WallTasks::new(kernel, &mut lists.walls, wall_force);
    let counts = [pt.pairs.count(), wt.walls.count(), pt.extra_pairs.count()];
    // SAFETY: the team runs each task of a phase once.
    team.run(&counts, busy, &|list, k| unsafe {
        match list {
            PAIR_TASKS => pt.listed(k, record, p, fp, spring_dt),
            WALL_TASKS => wt.chunk(k, p, scene, fp, spring_dt),
            _ => pt.extras(p, fp, spring_dt),
        }
    });
}

/// The pair side of [`contact_pass`] alone: pair forces into the chunk
/// sums (and `out` when `record`). Slots `[0, listed)` are the list, laid
/// out in `sums`; the extra slots after them always get their slot forces.
#[allow(clippy::too_many_arguments)]
pub fn pair_pass(
    team: &Team,
    pairs: &mut [PairSlot],
    out: &mut [SlotForce],
    sums: &mut ChunkSums,
    p: &Particles,
    fp: &ForceParams,
    spring_dt: Real,
    record: bool,
) {
    let pt = PairTasks::new(Kernel::detect(), pairs, out, sums);
    let counts = [pt.pairs.count(), 0, pt.extra_pairs.count()];
    // SAFETY: the team runs each task of a phase once.
    team.run(&counts, None, &|list, k| unsafe {
        match list {
            PAIR_TASKS => pt.listed(k, record, p, fp, spring_dt),
            _ => pt.extras(p, fp, spring_dt),
        }
    });
}

/// The pair pass with a given kernel, serial, chunk by chunk as the
/// parallel pass splits it (the tests compare kernels with it: they give
/// the same bits).
#[allow(clippy::too_many_arguments)]
pub fn pair_pass_with(
    kernel: Kernel,
    pairs: &mut [PairSlot],
    out: &mut [SlotForce],
    sums: &mut ChunkSums,
    p: &Particles,
    fp: &ForceParams,
    spring_dt: Real,
    record: bool,
) {
    let ((listed_pairs, listed_out), (extra_pairs, extra_out)) = split_listed(pairs, out, sums);
    let width = sums.width.max(1);
    for ((chunk, out), (acc, &lo)) in listed_pairs
        .chunks_mut(CHUNK)
        .zip(listed_out.chunks_mut(CHUNK))
        .zip(sums.sums.chunks_mut(width).zip(&sums.lo))
    {
        let sums = Some((acc, lo));
        pair_chunk_of(kernel, chunk, out, record, sums, p, fp, spring_dt);
    }
    pair_chunk_of(kernel, extra_pairs, extra_out, true, None, p, fp, spring_dt);
}

type Slots<'a> = (&'a mut [PairSlot], &'a mut [SlotForce]);

/// The listed slots (laid out in `sums`) and the extra slots after them.
fn split_listed<'a>(
    pairs: &'a mut [PairSlot],
    out: &'a mut [SlotForce],
    sums: &ChunkSums,
) -> (Slots<'a>, Slots<'a>) {
    let listed = sums.slots();
    assert_eq!(
        sums.chunks(),
        listed.div_ceil(CHUNK),
        "chunk sums laid out for the list"
    );
    let (listed_pairs, extra_pairs) = pairs.split_at_mut(listed);
    let (listed_out, extra_out) = out.split_at_mut(listed);
    ((listed_pairs, listed_out), (extra_pairs, extra_out))
}

/// One chunk of listed slots (with its sums), or the extra slots (without).
#[allow(clippy::too_many_arguments)]
fn pair_chunk_of(
    kernel: Kernel,
    pairs: &mut [PairSlot],
    out: &mut [SlotForce],
    record: bool,
    sums: Option<(&mut [PairSum], u32)>,
    p: &Particles,
    fp: &ForceParams,
    spring_dt: Real,
) {
    let (c, r) = (&fp.pair, fp.radius);
    if c.mu > 0.0 {
        simd::pair_chunk::<true>(kernel, pairs, out, record, sums, p, c, r, spring_dt)
    } else {
        simd::pair_chunk::<false>(kernel, pairs, out, record, sums, p, c, r, spring_dt)
    }
}

/// One pair slot: the contact law if the spheres touch; `None` (and the
/// spring zeroed) for an open slot.
#[inline(always)]
fn pair_slot<const FRICTION: bool>(
    s: &mut PairSlot,
    p: &Particles,
    c: &ContactParams,
    r: Real,
    spring_dt: Real,
) -> Option<SlotForce> {
    let (i, j) = (s.i as usize, s.j as usize);
    let d = p.pos[j] - p.pos[i];
    let dist2 = d.norm_squared();
    if dist2 >= 4.0 * r * r {
        s.spring = Vec3::zeros();
        return None;
    }
    let dist = dist2.sqrt();
    // One division, not three: n = d / |d|.
    let n = d * (1.0 / dist);
    let mut v_rel = p.vel[i] - p.vel[j];
    if FRICTION {
        v_rel += (r * (p.omega[i] + p.omega[j])).cross(&n);
    }
    Some(contact_force::<FRICTION>(c, 2.0 * r - dist, &n, &v_rel, &mut s.spring, spring_dt).into())
}

/// The wall side of [`contact_pass`] alone: wall forces into the wall
/// slots.
pub fn wall_pass(
    team: &Team,
    walls: &mut [WallSlot],
    out: &mut [SlotForce],
    p: &Particles,
    scene: &Scene,
    fp: &ForceParams,
    spring_dt: Real,
) {
    let wt = WallTasks::new(Kernel::detect(), walls, out);
    // SAFETY: the team runs each task of a phase once.
    team.run(&[0, wt.walls.count()], None, &|_, k| unsafe {
        wt.chunk(k, p, scene, fp, spring_dt)
    });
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
        let then = next.as_mut().map(|n| NextDrift {
            x: &mut n.x[o],
            reference: &n.reference[a + o],
            dt: n.dt,
            spin: n.spin,
        });
        if let Some(d2) = finish_step(h, &mut v[o], &mut om[o], &f[o], &t[o], then) {
            let n = next.as_mut().expect("a drift was asked for");
            n.flags[o] = d2 > n.limit2;
            max2 = max2.max(d2);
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
