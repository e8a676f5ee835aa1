//! The per-particle sums in canonical order (`sum_order: canonical`): each
//! particle adds its pair forces in ascending order of the partner's id,
//! then its wall forces in ascending feature order, from the slot forces
//! the pair and wall passes recorded.
//!
//! Why: the list order (`super::sums`) follows the particle layout, the
//! chunk boundaries and the build history, so its bits hold for one run on
//! any thread count but change when the particles are laid out otherwise:
//! another reorder cadence, another skin, another rank count. The order
//! here depends on the ids alone. With a pair law that is antisymmetric bit
//! for bit (`forces::kernel::pair_slot`: swapping i and j negates n, the
//! relative velocity and the spring exactly) and open slots adding +0, a
//! particle's force is then a function of the contacts it has, not of how
//! they were found: the property a domain decomposition needs to give the
//! bits of one process.
//!
//! The price: every step records its slot forces, and each particle reads
//! them through an index instead of a few chunk rows (docs/performance.md).

use super::sums::{finish_particle, ParticleShards};
use super::{ForceWorkspace, SlotForce};
use crate::integrate::{Drift, HalfKick};
use crate::math::{Real, Vec3};
use crate::neighbor::NeighborLists;
use crate::particles::Particles;
use crate::team::Team;

/// High bit of an entry's slot: the particle is the slot's j (it gets
/// minus the slot's force).
const AS_J: u32 = 1 << 31;

/// One contribution to a particle's sum: the slot, and the id it is sorted
/// by (the partner's id, or the wall feature).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct Entry {
    key: u32,
    slot: u32,
}

/// One extra slot's contribution, with the particle it goes to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct ExtraEntry {
    particle: u32,
    entry: Entry,
}

/// Each particle's listed pair slots in partner-id order (built with the
/// lists), and this step's extra slots by particle.
#[derive(Debug, Clone, Default)]
pub struct CanonicalOrder {
    /// Particle k's entries are `[start[k], start[k + 1])` of `slots`
    /// (what the sums read) and `keys` (what a merge with extra slots
    /// reads).
    start: Vec<u32>,
    slots: Vec<u32>,
    keys: Vec<u32>,
    /// Build scratch.
    entries: Vec<Entry>,
    /// Extra pair slots (both members), sorted by particle then partner id.
    extra_pairs: Vec<ExtraEntry>,
    /// Extra wall slots, sorted by particle then feature.
    extra_walls: Vec<ExtraEntry>,
}

impl CanonicalOrder {
    /// The order of the listed pair slots of `lists`, whose particles have
    /// ids `ids` (after every build).
    pub fn fit_build(&mut self, lists: &NeighborLists, ids: &[u32]) {
        let n = ids.len();
        assert_eq!(lists.pair_start.len(), n + 1, "lists of the particles");
        self.start.clear();
        self.slots.clear();
        self.keys.clear();
        self.start.push(0);
        for k in 0..n {
            self.entries.clear();
            let own = lists.pair_start[k] as usize..lists.pair_start[k + 1] as usize;
            for slot in own {
                let j = lists.pairs[slot].j as usize;
                self.entries.push(Entry {
                    key: ids[j],
                    slot: slot as u32,
                });
            }
            let rev = lists.rev_start[k] as usize..lists.rev_start[k + 1] as usize;
            for &slot in &lists.rev[rev] {
                let i = lists.pairs[slot as usize].i as usize;
                self.entries.push(Entry {
                    key: ids[i],
                    slot: slot | AS_J,
                });
            }
            self.entries.sort_unstable();
            self.slots.extend(self.entries.iter().map(|e| e.slot));
            self.keys.extend(self.entries.iter().map(|e| e.key));
            self.start.push(self.slots.len() as u32);
        }
        let spare = self.slots.len() / 4 + 16;
        self.slots.reserve(spare);
        self.keys.reserve(spare);
        // Room for the extra slots of as many fast particles as the lists
        // keep room for: no allocation in the step loop.
        let fast_room = 64 * (n / 64 + 16);
        self.extra_pairs.reserve(2 * fast_room);
        self.extra_walls.reserve(fast_room);
    }

    /// This step's extra slots of `lists` by particle (whenever they may
    /// have changed; cheap when there are none).
    fn fit_extras(&mut self, lists: &NeighborLists, ids: &[u32]) {
        self.extra_pairs.clear();
        self.extra_walls.clear();
        let listed = lists.listed_pairs();
        for (o, s) in lists.extra_pairs().iter().enumerate() {
            let slot = (listed + o) as u32;
            self.extra_pairs.push(ExtraEntry {
                particle: s.i,
                entry: Entry {
                    key: ids[s.j as usize],
                    slot,
                },
            });
            self.extra_pairs.push(ExtraEntry {
                particle: s.j,
                entry: Entry {
                    key: ids[s.i as usize],
                    slot: slot | AS_J,
                },
            });
        }
        let listed_w = lists.listed_walls();
        for (o, s) in lists.extra_walls().iter().enumerate() {
            self.extra_walls.push(ExtraEntry {
                particle: s.i,
                entry: Entry {
                    key: s.feature,
                    slot: (listed_w + o) as u32,
                },
            });
        }
        self.extra_pairs.sort_unstable();
        self.extra_walls.sort_unstable();
    }

    /// Particle k's extra entries in `extras` (sorted by particle).
    fn extras_of(extras: &[ExtraEntry], k: u32) -> impl Iterator<Item = Entry> + '_ {
        let a = extras.partition_point(|e| e.particle < k);
        let b = extras.partition_point(|e| e.particle <= k);
        extras[a..b].iter().map(|e| e.entry)
    }
}

/// Two ascending sequences merged: what a particle with extra slots adds,
/// in the same order as if its extra slots were listed.
fn merged<I: Iterator<Item = Entry>, J: Iterator<Item = Entry>>(
    a: I,
    b: J,
) -> impl Iterator<Item = Entry> {
    let (mut a, mut b) = (a.peekable(), b.peekable());
    std::iter::from_fn(move || match (a.peek(), b.peek()) {
        (Some(x), Some(y)) => {
            if x.key <= y.key {
                a.next()
            } else {
                b.next()
            }
        }
        (Some(_), None) => a.next(),
        (None, _) => b.next(),
    })
}

/// Particle k's force and torque direction sum from its pair entries (in
/// order) and wall slots (in order).
#[inline(always)]
fn sum_of(
    pairs: impl Iterator<Item = u32>,
    walls: impl Iterator<Item = u32>,
    pair_force: &[SlotForce],
    wall_force: &[SlotForce],
) -> (Vec3, Vec3) {
    let mut f = Vec3::zeros();
    let mut t = Vec3::zeros();
    for slot in pairs {
        let sf = &pair_force[(slot & !AS_J) as usize];
        // The j side gets minus the force. Multiplying by -1 is exact and
        // a + (-b) is a - b bit for bit, so a select of the sign does what a
        // branch would, without the branch the CPU cannot predict.
        let sign = if slot & AS_J != 0 { -1.0 } else { 1.0 };
        f += sign * sf.force;
        t += sf.torque_dir;
    }
    for w in walls {
        let sf = &wall_force[w as usize];
        f += sf.force;
        t += sf.torque_dir;
    }
    (f, t)
}

/// The canonical counterpart of `super::accumulate` (same contract: forces
/// and torques summed, the second half kick with `kick`, the fused drift
/// with `drift`, the largest squared displacement of that drift returned),
/// from the slot forces of the last pass, which must have recorded every
/// slot. The chunk arrays are not read.
#[allow(clippy::too_many_arguments)]
pub fn accumulate_canonical(
    team: &Team,
    lists: &NeighborLists,
    work: &ForceWorkspace,
    order: &mut CanonicalOrder,
    p: &mut Particles,
    radius: Real,
    kick: Option<HalfKick>,
    drift: Option<Drift>,
) -> Real {
    let n = p.len();
    assert!(
        order.start.len() == n + 1 && lists.wall_start.len() == n + 1,
        "canonical order of the particles"
    );
    order.fit_extras(lists, &p.id);
    let order = &*order;
    let (pair_force, wall_force) = (&work.pair_force, &work.wall_force);
    let marks = &lists.extra_mark;
    let mut drift = drift.filter(|_| kick.is_some());
    let shards = ParticleShards::new(p, drift.as_mut(), &lists.ref_pos);
    shards.run(team, &|mut s, mut next| {
        let mut max2: Real = 0.0;
        for o in 0..s.f.len() {
            let k = s.a + o;
            let own = order.start[k] as usize..order.start[k + 1] as usize;
            let w = lists.wall_start[k]..lists.wall_start[k + 1];
            let (fk, tk) = if marks[k] {
                let ks = k as u32;
                let listed = order.keys[own.clone()]
                    .iter()
                    .zip(&order.slots[own])
                    .map(|(&key, &slot)| Entry { key, slot });
                let pairs = merged(listed, CanonicalOrder::extras_of(&order.extra_pairs, ks));
                let walls = merged(
                    w.map(|s| Entry {
                        key: lists.walls[s as usize].feature,
                        slot: s,
                    }),
                    CanonicalOrder::extras_of(&order.extra_walls, ks),
                );
                let pairs = pairs.map(|e| e.slot);
                sum_of(pairs, walls.map(|e| e.slot), pair_force, wall_force)
            } else {
                let listed = order.slots[own].iter().copied();
                sum_of(listed, w, pair_force, wall_force)
            };
            s.f[o] = fk;
            s.t[o] = tk * radius;
            let Some(h) = &kick else { continue };
            max2 = max2.max(finish_particle(h, &mut s, o, next.as_mut()));
        }
        max2
    })
}
