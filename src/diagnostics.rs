//! Whole-bed scalars for the log and the tests (spec section 3): mean
//! contact force (paper Eq. 4), mean speed (Eq. 5), energies, contacts.
//! Computed on demand from the state and the list slots, outside the step.

use crate::contact::{positive_part, ContactParams};
use crate::exact_sum::ExactSum;
use crate::math::{Real, Vec3};
use crate::step::Simulation;
use rayon::prelude::*;

pub use crate::scalars::Diagnostics;

/// The work a tangential spring `spring` (xi) holds in a contact of normal
/// force `normal_force`, J: 1/2 k_t |xi|^2 with k_t |xi| capped at mu F_n.
///
/// At gross slip the law sets the spring so that spring plus dashpot sit on
/// the limit, k_t xi = -(F_t + beta_t v_t). When the dashpot alone exceeds
/// the limit the spring then points against the slip, and 1/2 k_t |xi|^2 is
/// energy that no work put in (+1.25 % of the kinetic energy during a
/// 3 degree grazing impact with backspin, tests/energy.rs). The spring can
/// push at most mu F_n: the step the slip stops, the limit caps it and the
/// slip rule cuts it to that length without doing work. So it can give back
/// at most (mu F_n)^2 / (2 k_t); the rest of its length is the slip rule's
/// bookkeeping. A sticking spring within the limit counts in full.
/// Hertzian, k_t is the stiffness at the contact's overlap `delta`
/// (`ContactParams::at`).
fn tangential_stored(p: &ContactParams, delta: Real, spring: &Vec3, normal_force: Real) -> Real {
    let (_, _, kt, _) = p.at(delta);
    let spring_force = (kt * spring.norm()).min(p.mu * positive_part(normal_force));
    0.5 * spring_force * spring_force / kt
}

/// Slots or particles per task of the measurement.
const MEASURE_CHUNK: usize = 1024;

/// One task's share of the sums behind `Diagnostics`. The sums are exact
/// (`ExactSum`), so the scalars do not depend on the thread count, the
/// particle layout or how the bed is split over processes.
#[derive(Debug, Clone, Copy, Default)]
struct Partial {
    force_pp: ExactSum,
    force_wall: ExactSum,
    /// |v| of the spheres that carry a contact force.
    speed_bed: ExactSum,
    /// |v| of the others.
    speed_free: ExactSum,
    ke_trans: ExactSum,
    ke_rot: ExactSum,
    potential: ExactSum,
    elastic_normal: ExactSum,
    elastic_tangential: ExactSum,
    /// |F_n| of every contact, twice for a pair (once per sphere).
    force_normal: ExactSum,
    vz: ExactSum,
    /// |F| of the lower bed's spheres' contacts, per sphere.
    force_lower: ExactSum,
    speed_lower: ExactSum,
    max_speed: Real,
    contacts_pp: usize,
    contacts_wall: usize,
    free: usize,
    max_overlap_d: Real,
    moving_down: usize,
    lower: usize,
}

impl Partial {
    fn exact(&self) -> [&ExactSum; 13] {
        [
            &self.force_pp,
            &self.force_wall,
            &self.speed_bed,
            &self.speed_free,
            &self.ke_trans,
            &self.ke_rot,
            &self.potential,
            &self.elastic_normal,
            &self.elastic_tangential,
            &self.force_normal,
            &self.vz,
            &self.force_lower,
            &self.speed_lower,
        ]
    }

    fn exact_mut(&mut self) -> [&mut ExactSum; 13] {
        [
            &mut self.force_pp,
            &mut self.force_wall,
            &mut self.speed_bed,
            &mut self.speed_free,
            &mut self.ke_trans,
            &mut self.ke_rot,
            &mut self.potential,
            &mut self.elastic_normal,
            &mut self.elastic_tangential,
            &mut self.force_normal,
            &mut self.vz,
            &mut self.force_lower,
            &mut self.speed_lower,
        ]
    }

    /// Both tasks' sums (max for the maxima).
    fn then(mut self, o: &Partial) -> Partial {
        for (a, b) in self.exact_mut().into_iter().zip(o.exact()) {
            a.merge(b);
        }
        self.max_speed = self.max_speed.max(o.max_speed);
        self.contacts_pp += o.contacts_pp;
        self.contacts_wall += o.contacts_wall;
        self.free += o.free;
        self.max_overlap_d = self.max_overlap_d.max(o.max_overlap_d);
        self.moving_down += o.moving_down;
        self.lower += o.lower;
        self
    }
}

/// Partial sums of `items` in parallel tasks of MEASURE_CHUNK, merged.
fn in_chunks<T: Sync>(items: &[T], part: impl Fn(usize, &[T]) -> Partial + Sync) -> Partial {
    let parts: Vec<Partial> = items
        .par_chunks(MEASURE_CHUNK)
        .enumerate()
        .map(|(c, chunk)| part(c * MEASURE_CHUNK, chunk))
        .collect();
    parts.iter().fold(Partial::default(), |acc, p| acc.then(p))
}

/// The sums behind `Diagnostics` of some of a bed's particles, exact, so
/// that shares of a bed (the ranks of a decomposition) merge into the
/// whole bed's without rounding.
#[derive(Debug, Clone, Copy, Default)]
pub struct DiagnosticSums {
    sums: Partial,
    particles: usize,
}

impl DiagnosticSums {
    /// Both shares.
    pub fn merge(&mut self, o: &DiagnosticSums) {
        self.sums = self.sums.then(&o.sums);
        self.particles += o.particles;
    }

    /// As f64 words, for a transport between processes.
    pub fn encode(&self) -> Vec<f64> {
        let s = &self.sums;
        let mut out = vec![
            self.particles as f64,
            s.max_speed,
            s.contacts_pp as f64,
            s.contacts_wall as f64,
            s.max_overlap_d,
            s.free as f64,
            s.moving_down as f64,
            s.lower as f64,
        ];
        for e in s.exact() {
            e.encode(&mut out);
        }
        out
    }

    /// What `encode` wrote.
    pub fn decode(words: &[f64]) -> DiagnosticSums {
        let mut d = DiagnosticSums {
            particles: words[0] as usize,
            ..Default::default()
        };
        let s = &mut d.sums;
        s.max_speed = words[1];
        s.contacts_pp = words[2] as usize;
        s.contacts_wall = words[3] as usize;
        s.max_overlap_d = words[4];
        s.free = words[5] as usize;
        s.moving_down = words[6] as usize;
        s.lower = words[7] as usize;
        let mut rest = &words[8..];
        for e in s.exact_mut() {
            rest = e.decode(rest);
        }
        d
    }

    /// The scalars, for the particle kind and gravity of `sim`.
    pub fn finish(&self, sim: &Simulation) -> Diagnostics {
        let k = &sim.kind;
        let n = self.particles.max(1) as Real;
        let g = Vec3::from(sim.gravity);
        let gnorm = g.norm();
        let unit = k.mass * if gnorm > 0.0 { gnorm } else { 1.0 };
        let all = &self.sums;
        let mean_force_pp = all.force_pp.value() / n / unit;
        let mean_force_wall = all.force_wall.value() / n / unit;
        // Both parts' terms in one exact sum: Eq. 5 to the bit, as when it
        // was one sum.
        let mut speed = all.speed_bed;
        speed.merge(&all.speed_free);
        let lower = all.lower.max(1) as Real;
        Diagnostics {
            mean_force: mean_force_pp + mean_force_wall,
            mean_force_pp,
            mean_force_wall,
            mean_speed: speed.value() / n,
            mean_speed_bed: all.speed_bed.value() / n,
            mean_speed_free: all.speed_free.value() / n,
            free: all.free,
            max_speed: all.max_speed,
            ke_trans: all.ke_trans.value(),
            ke_rot: all.ke_rot.value(),
            potential: all.potential.value(),
            elastic_normal: all.elastic_normal.value(),
            elastic_tangential: all.elastic_tangential.value(),
            contacts_pp: all.contacts_pp,
            contacts_wall: all.contacts_wall,
            max_overlap_d: all.max_overlap_d,
            mean_normal_force: all.force_normal.value() / n / unit,
            mean_vz: all.vz.value() / n,
            moving_down: all.moving_down,
            mean_force_lower: all.force_lower.value() / lower / unit,
            mean_speed_lower: all.speed_lower.value() / lower,
            lower_count: all.lower,
        }
    }
}

/// Measure the bed now. Uses the slot forces of the last force evaluation,
/// which must have recorded them (`Simulation::record_every`). Parallel,
/// with the same bits on any number of threads and for any layout.
pub fn measure(sim: &Simulation) -> Diagnostics {
    measure_share(sim, 0..sim.particles.len()).finish(sim)
}

/// The sums of the particles at `owned` of `sim` (a rank's owned
/// particles; the rest are ghosts): their motion, their wall contacts, and
/// the pairs whose lower id is one of them (each pair once over the ranks).
pub fn measure_share(sim: &Simulation, owned: std::ops::Range<usize>) -> DiagnosticSums {
    assert!(
        sim.slot_forces_current(),
        "the diagnostics need the slot forces of step {} (record_every = {})",
        sim.steps_taken(),
        sim.record_every
    );
    let p = &sim.particles;
    let k = &sim.kind;
    let r = k.radius;
    let g = Vec3::from(sim.gravity);
    let lists = &sim.lists;
    // The lower bed's spheres (`output.lower_bed_height`); none without it.
    let below = |k: usize| sim.lower_bed.is_some_and(|h| p.pos[k].z < h);
    let counted = |i: usize, j: usize| {
        let lower = if p.id[i] < p.id[j] { i } else { j };
        owned.contains(&lower)
    };
    let pairs = in_chunks(&lists.pairs, |first, slots| {
        let mut t = Partial::default();
        let forces = &sim.contact_forces.pair_force[first..first + slots.len()];
        for (s, f) in slots.iter().zip(forces) {
            if !counted(s.i as usize, s.j as usize) {
                continue;
            }
            let gap = p.pos[s.j as usize] - p.pos[s.i as usize];
            let dist = gap.norm();
            if dist < 2.0 * r {
                let delta = 2.0 * r - dist;
                t.contacts_pp += 1;
                t.max_overlap_d = t.max_overlap_d.max(delta / (2.0 * r));
                let c = &sim.params.pair;
                // The force on i is -F_n n + F_t with n = gap / dist.
                let normal_force = -f.force.dot(&gap) / dist;
                t.elastic_normal.add(c.normal_energy(delta));
                t.elastic_tangential
                    .add(tangential_stored(c, delta, &s.spring, normal_force));
                t.force_normal.add(2.0 * normal_force.abs());
            }
            let magnitude = f.force.norm();
            t.force_pp.add(2.0 * magnitude);
            let lower = below(s.i as usize) as u32 + below(s.j as usize) as u32;
            if lower > 0 && magnitude != 0.0 {
                t.force_lower.add(Real::from(lower) * magnitude);
            }
        }
        t
    });
    let walls = in_chunks(&lists.walls, |first, slots| {
        let mut t = Partial::default();
        let forces = &sim.contact_forces.wall_force[first..first + slots.len()];
        for (s, f) in slots.iter().zip(forces) {
            if !owned.contains(&(s.i as usize)) {
                continue;
            }
            let feature = sim.scene.features[s.feature as usize];
            if let Some(c) = sim.scene.touch(feature, &p.pos[s.i as usize], r) {
                t.contacts_wall += 1;
                t.max_overlap_d = t.max_overlap_d.max(c.delta / (2.0 * r));
                let w = &sim.params.wall;
                // The force on the particle is F_n along the wall's normal, plus F_t.
                let normal_force = f.force.dot(&c.normal);
                t.elastic_normal.add(w.normal_energy(c.delta));
                t.elastic_tangential
                    .add(tangential_stored(w, c.delta, &s.spring, normal_force));
                t.force_normal.add(normal_force.abs());
            }
            let magnitude = f.force.norm();
            t.force_wall.add(magnitude);
            if magnitude != 0.0 && below(s.i as usize) {
                t.force_lower.add(magnitude);
            }
        }
        t
    });
    let touching = touching(sim);
    let motion = in_chunks(&p.pos[owned.clone()], |first, pos| {
        let mut t = Partial::default();
        let range = owned.start + first..owned.start + first + pos.len();
        let held = &touching[range.clone()];
        for ((((x, v), w), &held), at) in pos
            .iter()
            .zip(&p.vel[range.clone()])
            .zip(&p.omega[range.clone()])
            .zip(held)
            .zip(range)
        {
            let s = v.norm();
            t.vz.add(v.z);
            t.moving_down += usize::from(v.z < 0.0);
            if below(at) {
                t.lower += 1;
                t.speed_lower.add(s);
            }
            if held {
                t.speed_bed.add(s);
            } else {
                t.free += 1;
                t.speed_free.add(s);
            }
            t.max_speed = t.max_speed.max(s);
            t.ke_trans.add(0.5 * k.mass * v.norm_squared());
            t.potential.add(-(k.mass * g.dot(x)));
            t.ke_rot.add(0.5 * k.inertia * w.norm_squared());
        }
        t
    });
    DiagnosticSums {
        sums: pairs.then(&walls).then(&motion),
        particles: owned.len(),
    }
}

/// Per particle (owned and ghosts alike), whether a contact force acts on it
/// at the last force evaluation: a pair or wall slot with a force other than
/// zero, the same test as a nonzero `force_sum` in the frames. A rank's lists
/// hold every pair of its owned spheres, so their flags are whole.
fn touching(sim: &Simulation) -> Vec<bool> {
    let mut held = vec![false; sim.particles.len()];
    for (s, f) in sim.lists.pairs.iter().zip(&sim.contact_forces.pair_force) {
        if f.force != Vec3::zeros() {
            held[s.i as usize] = true;
            held[s.j as usize] = true;
        }
    }
    for (s, f) in sim.lists.walls.iter().zip(&sim.contact_forces.wall_force) {
        if f.force != Vec3::zeros() {
            held[s.i as usize] = true;
        }
    }
    held
}

/// Per particle, the sum of |F| over its contacts (the frames' `force_sum`),
/// added in the canonical order (partners by id, then wall features), so
/// that the frames too do not depend on the particle layout.
pub fn contact_force_sums(sim: &Simulation, out: &mut Vec<Real>) {
    assert!(
        sim.slot_forces_current(),
        "the force sums need the slot forces of step {}",
        sim.steps_taken()
    );
    let id = &sim.particles.id;
    const WALL: u64 = 1 << 32;
    let mut terms: Vec<(u32, u64, Real)> = Vec::new();
    for (s, f) in sim.lists.pairs.iter().zip(&sim.contact_forces.pair_force) {
        if f.force != Vec3::zeros() {
            let f = f.force.norm();
            terms.push((s.i, id[s.j as usize] as u64, f));
            terms.push((s.j, id[s.i as usize] as u64, f));
        }
    }
    for (s, f) in sim.lists.walls.iter().zip(&sim.contact_forces.wall_force) {
        if f.force != Vec3::zeros() {
            terms.push((s.i, WALL | s.feature as u64, f.force.norm()));
        }
    }
    terms.sort_unstable_by_key(|e| (e.0, e.1));
    out.clear();
    out.resize(sim.particles.len(), 0.0);
    for (k, _, f) in terms {
        out[k as usize] += f;
    }
}

/// The deepest overlap: (id, partner id or None for a wall, overlap / d).
pub fn worst_overlap(sim: &Simulation) -> (u32, Option<u32>, Real) {
    let p = &sim.particles;
    let r = sim.kind.radius;
    let mut worst = (0u32, None, 0.0);
    for s in &sim.lists.pairs {
        let o = (2.0 * r - (p.pos[s.j as usize] - p.pos[s.i as usize]).norm()) / (2.0 * r);
        if o > worst.2 {
            worst = (p.id[s.i as usize], Some(p.id[s.j as usize]), o);
        }
    }
    for s in &sim.lists.walls {
        let f = sim.scene.features[s.feature as usize];
        if let Some(t) = sim.scene.touch(f, &p.pos[s.i as usize], r) {
            if t.delta / (2.0 * r) > worst.2 {
                worst = (p.id[s.i as usize], None, t.delta / (2.0 * r));
            }
        }
    }
    worst
}
