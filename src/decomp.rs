//! Domain decomposition: the bed split into slabs along its longest extent,
//! each run as a simulation of its owned particles plus ghost copies of the
//! particles within a halo (docs/mpi-design.md).
//!
//! `Subdomains` runs the K slabs in one process, exchanging ghosts through
//! memory: the protocol that MPI ranks will follow, testable without MPI.
//! With `sum_order: canonical` it gives the bits of one simulation
//! (tests/decomposition.rs).

use crate::config::{Config, SumOrder};
use crate::discharge::{Discharge, DischargeGeometry};
use crate::math::{Real, Vec3};
use crate::particles::Particles;
use crate::scene::Scene;
use crate::state::{History, State};
use crate::step::{Clock, Instability, Simulation};

/// Slab bounds along one axis: slab s holds coordinates in
/// `[bounds[s - 1], bounds[s])`, the first from minus infinity, the last
/// to plus infinity.
#[derive(Debug, Clone, PartialEq)]
pub struct Slabs {
    /// 0, 1 or 2: x, y or z.
    pub axis: usize,
    /// The K - 1 inner bounds, ascending.
    pub bounds: Vec<Real>,
}

impl Slabs {
    /// K slabs along `axis` with (as nearly as ties allow) equal counts of
    /// `pos`: each inner bound halfway between the two particles it
    /// separates in the sorted order.
    pub fn balanced(pos: &[Vec3], axis: usize, k: usize) -> Slabs {
        assert!(k >= 1 && axis < 3, "at least one slab, along x, y or z");
        let mut c: Vec<Real> = pos.iter().map(|p| p[axis]).collect();
        c.sort_unstable_by(Real::total_cmp);
        let n = c.len();
        let bounds = (1..k)
            .map(|s| {
                let at = s * n / k;
                match (at.checked_sub(1).and_then(|a| c.get(a)), c.get(at)) {
                    (Some(a), Some(b)) => 0.5 * (a + b),
                    (None, Some(b)) => *b,
                    (Some(a), None) => *a,
                    (None, None) => 0.0,
                }
            })
            .collect();
        Slabs { axis, bounds }
    }

    /// The longest side of a scene's box (depth x, the profile's y and z).
    pub fn longest_axis(scene: &Scene) -> usize {
        let (y0, y1, z0) = scene.extent();
        let sides = [scene.depth, y1 - y0, scene.top() - z0];
        (0..3).fold(0, |a, b| if sides[b] > sides[a] { b } else { a })
    }

    pub fn count(&self) -> usize {
        self.bounds.len() + 1
    }

    /// The slab that owns a particle at `p`.
    pub fn owner(&self, p: &Vec3) -> usize {
        self.bounds.partition_point(|&b| b <= p[self.axis])
    }

    /// Is `p` within `halo` of slab s (and not inside it)?
    pub fn is_ghost_of(&self, s: usize, p: &Vec3, halo: Real) -> bool {
        let x = p[self.axis];
        let lo = if s == 0 {
            Real::NEG_INFINITY
        } else {
            self.bounds[s - 1]
        };
        let hi = self.bounds.get(s).copied().unwrap_or(Real::INFINITY);
        (x < lo && x >= lo - halo) || (x >= hi && x < hi + halo)
    }
}

/// One slab's simulation: its owned particles first, then its ghosts.
struct Sub {
    sim: Simulation,
    owned: usize,
}

/// K slabs of one bed in one process (see the module notes).
pub struct Subdomains {
    cfg: Config,
    scene: Scene,
    subs: Vec<Sub>,
    slabs: Slabs,
    /// Ghosts are the particles within this distance of a slab, m.
    halo: Real,
    /// A redistribution is due when any particle has moved this far since
    /// the last, m (halo = contact distance + 2 margin).
    margin: Real,
    /// Owned positions at the last redistribution, by id.
    since: Vec<Vec3>,
    recirculation: Option<(Discharge, DischargeGeometry)>,
    clock: Clock,
    step: u64,
    dt: Real,
    /// Redistributions so far.
    pub redistributions: u64,
}

impl Subdomains {
    /// The bed of `sim` (which must use `sum_order: canonical` for the
    /// bits of one process) in `k` slabs along the scene's longest side,
    /// with a margin of `margin_skins` skins. Its recirculation, if any,
    /// goes on from where `sim`'s is.
    pub fn new(
        cfg: &Config,
        sim: Simulation,
        k: usize,
        margin_skins: Real,
    ) -> Result<Self, String> {
        if cfg.sum_order != SumOrder::Canonical {
            return Err(
                "sum_order: a decomposition matches one process only with sum_order: canonical"
                    .into(),
            );
        }
        if k == 0 {
            return Err("at least one subdomain".into());
        }
        let margin = margin_skins * sim.skin;
        let halo = 2.0 * sim.kind.radius + 2.0 * margin;
        let axis = Slabs::longest_axis(&sim.scene);
        let mut cfg = cfg.clone();
        // The subdomains keep owned-then-ghosts: no reordering (the
        // canonical order does not care about the layout).
        cfg.neighbor.reorder_every = 0;
        let mut d = Subdomains {
            scene: sim.scene.clone(),
            subs: Vec::new(),
            slabs: Slabs {
                axis,
                bounds: Vec::new(),
            },
            halo,
            margin,
            since: Vec::new(),
            recirculation: sim.recirculation.clone(),
            clock: sim.clock,
            step: sim.step,
            dt: sim.dt,
            redistributions: 0,
            cfg,
        };
        let state = sim.snapshot();
        d.split(state, k);
        Ok(d)
    }

    pub fn slabs(&self) -> &Slabs {
        &self.slabs
    }

    /// Owned and ghost counts of each slab.
    pub fn counts(&self) -> Vec<(usize, usize)> {
        self.subs
            .iter()
            .map(|s| (s.owned, s.sim.particles.len() - s.owned))
            .collect()
    }

    /// The whole bed, by id: every owned particle, the open contacts once
    /// (pairs by the owner of the lower id, walls by the owner).
    pub fn gather(&self) -> State {
        let n: usize = self.subs.iter().map(|s| s.owned).sum();
        let mut p = Particles::at_rest(vec![Vec3::zeros(); n]);
        let mut ref_pos = vec![Vec3::zeros(); n];
        let mut history = History::default();
        for sub in &self.subs {
            let q = &sub.sim.particles;
            for k in 0..sub.owned {
                let id = q.id[k] as usize;
                p.pos[id] = q.pos[k];
                p.vel[id] = q.vel[k];
                p.omega[id] = q.omega[k];
                p.force[id] = q.force[k];
                p.torque[id] = q.torque[k];
                p.passes[id] = q.passes[k];
                ref_pos[id] = q.pos[k];
            }
            let owned_ids: std::collections::HashSet<u32> =
                q.id[..sub.owned].iter().copied().collect();
            let h = sub.sim.lists.history(&q.id);
            history
                .pairs
                .extend(h.pairs.into_iter().filter(|e| owned_ids.contains(&e.0)));
            history
                .walls
                .extend(h.walls.into_iter().filter(|e| owned_ids.contains(&e.0)));
        }
        history.pairs.sort_unstable_by_key(|e| (e.0, e.1));
        history.walls.sort_unstable_by_key(|e| (e.0, e.1));
        State {
            particles: p,
            ref_pos,
            history,
            time: self.clock.at(self.step, self.dt),
            step: self.step,
            rebuilds: 0,
        }
    }

    /// New slabs (balanced) and subdomains from the whole bed.
    fn split(&mut self, state: State, k: usize) {
        let p = &state.particles;
        self.slabs = Slabs::balanced(&p.pos, self.slabs.axis, k);
        let mut members: Vec<Vec<usize>> = vec![Vec::new(); k];
        let mut ghosts: Vec<Vec<usize>> = vec![Vec::new(); k];
        for (i, x) in p.pos.iter().enumerate() {
            members[self.slabs.owner(x)].push(i);
            for (s, g) in ghosts.iter_mut().enumerate() {
                if self.slabs.is_ghost_of(s, x, self.halo) {
                    g.push(i);
                }
            }
        }
        self.since = vec![Vec3::zeros(); p.len()];
        for (i, &id) in p.id.iter().enumerate() {
            self.since[id as usize] = p.pos[i];
        }
        self.subs.clear();
        for s in 0..k {
            let local: Vec<usize> = members[s].iter().chain(&ghosts[s]).copied().collect();
            let mut q = Particles::default();
            for &i in &local {
                q.id.push(p.id[i]);
                q.pos.push(p.pos[i]);
                q.vel.push(p.vel[i]);
                q.omega.push(p.omega[i]);
                q.force.push(p.force[i]);
                q.torque.push(p.torque[i]);
                q.passes.push(p.passes[i]);
            }
            let ids: std::collections::HashSet<u32> = q.id.iter().copied().collect();
            let history = History {
                pairs: state
                    .history
                    .pairs
                    .iter()
                    .filter(|e| ids.contains(&e.0) && ids.contains(&e.1))
                    .copied()
                    .collect(),
                walls: state
                    .history
                    .walls
                    .iter()
                    .filter(|e| ids.contains(&e.0))
                    .copied()
                    .collect(),
            };
            let sub_state = State {
                ref_pos: q.pos.clone(),
                particles: q,
                history,
                time: state.time,
                step: state.step,
                rebuilds: 0,
            };
            let mut sim = Simulation::resume(&self.cfg, self.scene.clone(), sub_state, self.dt);
            sim.clock = self.clock;
            sim.time = self.clock.at(self.step, self.dt);
            self.subs.push(Sub {
                sim,
                owned: members[s].len(),
            });
        }
        self.redistributions += 1;
    }

    /// Copy each ghost's motion from its owner.
    fn update_ghosts(&mut self) {
        let n = self.since.len();
        // Where each id is owned: (slab, index).
        let mut at = vec![(u32::MAX, u32::MAX); n];
        for (s, sub) in self.subs.iter().enumerate() {
            for k in 0..sub.owned {
                at[sub.sim.particles.id[k] as usize] = (s as u32, k as u32);
            }
        }
        for s in 0..self.subs.len() {
            let from = self.subs[s].owned;
            for k in from..self.subs[s].sim.particles.len() {
                let id = self.subs[s].sim.particles.id[k] as usize;
                let (o, j) = (at[id].0 as usize, at[id].1 as usize);
                let src = &self.subs[o].sim.particles;
                let (x, v, w) = (src.pos[j], src.vel[j], src.omega[j]);
                let dst = &mut self.subs[s].sim.particles;
                dst.pos[k] = x;
                dst.vel[k] = v;
                dst.omega[k] = w;
            }
            self.subs[s].sim.resync_drift();
        }
    }

    /// Has any owned particle moved more than the margin since the last
    /// redistribution?
    fn beyond_margin(&self) -> bool {
        let m2 = self.margin * self.margin;
        self.subs.iter().any(|sub| {
            let p = &sub.sim.particles;
            (0..sub.owned).any(|k| {
                let d2 = (p.pos[k] - self.since[p.id[k] as usize]).norm_squared();
                // NaN counts as beyond.
                d2 > m2 || d2.is_nan()
            })
        })
    }

    /// One step of `dt`, as `Simulation::step` takes it on one process.
    pub fn step(&mut self) -> Result<(), Instability> {
        for sub in &mut self.subs {
            sub.sim.drift_first_half();
        }
        self.update_ghosts();
        // Recirculation acts in this step when a removal is due or a
        // sphere waits: the same `now` as `Simulation::recirculate`.
        let now = self.clock.at(self.step + 1, self.dt) + 0.5 * self.dt;
        let recirculates = self
            .recirculation
            .as_ref()
            .is_some_and(|(d, _)| now >= d.next_due || !d.queue.is_empty());
        if recirculates || self.beyond_margin() {
            let mut state = self.gather();
            if let Some((d, geo)) = self.recirculation.as_mut() {
                let (mut candidates, mut moved) = (Vec::new(), Vec::new());
                d.apply(
                    now,
                    &mut state.particles,
                    geo,
                    true,
                    &mut candidates,
                    &mut moved,
                );
                let moved_ids: Vec<u32> = moved
                    .iter()
                    .map(|&k| state.particles.id[k as usize])
                    .collect();
                state
                    .history
                    .pairs
                    .retain(|e| !moved_ids.contains(&e.0) && !moved_ids.contains(&e.1));
                state.history.walls.retain(|e| !moved_ids.contains(&e.0));
            }
            self.split(state, self.subs.len());
            for sub in &mut self.subs {
                sub.sim.resync_drift();
            }
        }
        for sub in &mut self.subs {
            sub.sim.step()?;
        }
        self.step += 1;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn balanced_slabs_own_equal_counts_and_ghosts_lie_within_the_halo() {
        let pos: Vec<Vec3> = (0..100)
            .map(|k| Vec3::new(0.0, 0.0, (k * 37 % 100) as Real))
            .collect();
        let s = Slabs::balanced(&pos, 2, 4);
        assert_eq!(s.bounds, vec![24.5, 49.5, 74.5]);
        let mut owned = [0; 4];
        for p in &pos {
            owned[s.owner(p)] += 1;
        }
        assert_eq!(owned, [25; 4]);
        let at = |z: Real| Vec3::new(0.0, 0.0, z);
        assert_eq!(
            (s.owner(&at(-1e9)), s.owner(&at(24.5)), s.owner(&at(1e9))),
            (0, 1, 3)
        );
        // Slab 1 is [24.5, 49.5): ghosts within 2 of it on either side.
        assert!(s.is_ghost_of(1, &at(23.0), 2.0) && s.is_ghost_of(1, &at(50.0), 2.0));
        assert!(!s.is_ghost_of(1, &at(22.0), 2.0) && !s.is_ghost_of(1, &at(52.0), 2.0));
        assert!(
            !s.is_ghost_of(1, &at(30.0), 2.0),
            "an owned particle is no ghost"
        );
        assert_eq!(Slabs::balanced(&pos, 2, 1).count(), 1);
    }
}
