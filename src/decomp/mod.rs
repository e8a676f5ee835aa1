//! Domain decomposition: the bed split into slabs along its longest extent,
//! each rank a simulation of its owned particles plus ghost copies of the
//! particles within a halo (docs/mpi-design.md).
//!
//! `SlabRun` is one rank's side of the protocol, written against a
//! `Transport`: `ThreadTransport` runs the ranks as threads of one process
//! (what the tests use without MPI), `mpi::MpiTransport` (feature `mpi`)
//! runs them as MPI ranks. With `sum_order: canonical` the ranks together
//! give the bits of one simulation (tests/decomposition.rs); with `sum_order:
//! list` they are faster and give the same bits for the same rank count
//! only (docs/mpi-design.md, "The list order on ranks").

pub mod launch;
#[cfg(feature = "mpi")]
pub mod mpi;
mod share;
mod transport;

pub use share::Share;
pub use transport::{ThreadTransport, Transport};

use crate::config::{Config, SumOrder};
use crate::diagnostics::{
    contact_force_sums, measure_share, worst_overlap, DiagnosticSums, Diagnostics,
};
use crate::discharge::{Discharge, DischargeGeometry};
use crate::io::log::Counters;
use crate::io::Checkpoint;
use crate::math::{Real, Vec3};
use crate::particles::Particles;
use crate::run::{Engine, FrameSink};
use crate::scene::Scene;
use crate::state::{History, RankLayout, RankSlab, State};
use crate::step::{Clock, Instability, Simulation, StageTimers};
use std::ops::Range;
use std::time::{Duration, Instant};

/// The ghost margin of production runs on ranks, in skins: ghosts within
/// 2r + 2 margin of a slab; a redistribution once a sphere has moved more
/// than the margin (docs/mpi-design.md).
pub const MARGIN_SKINS: Real = 2.0;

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
        Slabs::weighted(pos, |_| 1.0, axis, k)
    }

    /// K slabs along `axis` with (as nearly as the spheres allow) equal
    /// sums of `weight(i)` (a sphere's cost): each inner bound halfway
    /// between the two spheres where the running sum crosses s / K of the
    /// total.
    pub fn weighted(pos: &[Vec3], weight: impl Fn(usize) -> Real, axis: usize, k: usize) -> Slabs {
        assert!(k >= 1 && axis < 3, "at least one slab, along x, y or z");
        let mut order: Vec<usize> = (0..pos.len()).collect();
        order.sort_unstable_by(|&a, &b| pos[a][axis].total_cmp(&pos[b][axis]));
        let total: Real = order.iter().map(|&i| weight(i)).sum();
        let mut bounds = Vec::with_capacity(k.saturating_sub(1));
        let (mut sum, mut at) = (0.0, 0);
        for s in 1..k {
            let target = total * s as Real / k as Real;
            while at < order.len() && sum + 0.5 * weight(order[at]) < target {
                sum += weight(order[at]);
                at += 1;
            }
            let x = |j: usize| pos[order[j]][axis];
            bounds.push(match (at.checked_sub(1), at < order.len()) {
                (Some(a), true) => 0.5 * (x(a) + x(at)),
                (None, true) => x(at),
                (Some(a), false) => x(a),
                (None, false) => 0.0,
            });
        }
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

    /// The distance from `p` (in slab s) to the nearest other slab along
    /// the axis: infinite with one slab.
    pub fn room(&self, s: usize, p: &Vec3) -> Real {
        let (x, (lo, hi)) = (p[self.axis], self.range(s));
        (x - lo).min(hi - x).max(0.0)
    }

    /// Slab s along the axis: `[lo, hi)`, open to infinity at the ends.
    pub fn range(&self, s: usize) -> (Real, Real) {
        let lo = if s == 0 {
            Real::NEG_INFINITY
        } else {
            self.bounds[s - 1]
        };
        (lo, self.bounds.get(s).copied().unwrap_or(Real::INFINITY))
    }

    /// Is `p` within `halo` of slab s (and not inside it)?
    pub fn is_ghost_of(&self, s: usize, p: &Vec3, halo: Real) -> bool {
        let (x, (lo, hi)) = (p[self.axis], self.range(s));
        (x < lo && x >= lo - halo) || (x >= hi && x < hi + halo)
    }
}

/// One rank's slab of a decomposed run (see the module notes): its
/// simulation holds the ghosts below its slab, its owned particles, then
/// the ghosts above, each in the order of the cells they lie in.
pub struct SlabRun<T: Transport> {
    transport: T,
    cfg: Config,
    scene: Scene,
    /// The slab's simulation (ghosts below, owned particles, ghosts above).
    pub sim: Simulation,
    /// Owned particles: `sim.particles[owned]`.
    pub owned: Range<usize>,
    slabs: Slabs,
    /// Ghosts are the particles within this distance of a slab, m.
    halo: Real,
    /// The side of the cells the local particles are ordered by, m.
    cell: Real,
    /// A redistribution is due when any particle has moved this far since
    /// the last, m (halo = contact distance + 2 margin).
    margin: Real,
    /// Owned positions at the last redistribution.
    since: Vec<Vec3>,
    /// The squared distance each owned sphere may move from there.
    allowed2: Vec<Real>,
    /// Per rank: the owned indices whose motion it holds as ghosts.
    send: Vec<Vec<u32>>,
    /// Per rank: the ghost indices it sends the motion of.
    recv: Vec<Vec<u32>>,
    send_buf: Vec<Vec<f64>>,
    recv_words: Vec<usize>,
    /// What each rank sent this one in the last ghost exchange (kept, so
    /// that the exchange allocates nothing once the buffers have grown).
    recv_buf: Vec<Vec<f64>>,
    /// The recirculation, the same on every rank.
    recirculation: Option<(Discharge, DischargeGeometry)>,
    clock: Clock,
    step: u64,
    dt: Real,
    /// Redistributions so far.
    pub redistributions: u64,
    /// What this rank's decomposition has done.
    pub stats: SlabStats,
    /// This rank's step failed (the others learn it at the next exchange).
    failed: Option<Instability>,
    /// Each rank's relative cost per sphere (the slabs balance it).
    cost: Vec<Real>,
    /// `stats.steps` and `stats.compute_cpu` at the last split.
    steps_at_split: u64,
    compute_at_split: Duration,
    /// Each rank's own compute CPU time since the last split, s, as it sent
    /// it in the last ghost exchange (the same numbers on every rank).
    window: Vec<f64>,
    /// When the ranks' steps drift apart, rebalance early (`Rebalance`).
    rebalance: Rebalance,
    /// Slot forces every this many steps (`Simulation::record_every`).
    record_every: u64,
    /// List builds of this rank's earlier simulations (one per
    /// redistribution), and of the stored run (counted on rank 0).
    rebuilds_before: u64,
    /// Spheres in the whole bed.
    bed_len: usize,
    /// Frame buffer: this rank's contact force sums.
    force_sum: Vec<Real>,
}

impl<T: Transport> SlabRun<T> {
    /// This rank's slab of the bed `state` (the same on every rank), run
    /// with input `cfg` (in either order of the sums, `balances_cost`), with its
    /// recirculation from `recirculation`, in `transport.size()` slabs
    /// along the scene's longest side, with a margin of `margin_skins`
    /// skins. Collective: every rank calls it with the same state.
    pub fn new(
        transport: T,
        cfg: &Config,
        state: State,
        recirculation: Option<(Discharge, DischargeGeometry)>,
        margin_skins: Real,
    ) -> Result<Self, String> {
        let scene = cfg.scene().map_err(|e| e.to_string())?;
        let dt = cfg.time.dt;
        SlabRun::with_scene(
            transport,
            cfg,
            scene,
            dt,
            state,
            recirculation,
            margin_skins,
        )
    }

    /// `new` inside `scene` at step `dt` instead of the input's (packing:
    /// the raised walls and the packing step). Collective.
    pub fn with_scene(
        transport: T,
        cfg: &Config,
        scene: Scene,
        dt: Real,
        state: State,
        recirculation: Option<(Discharge, DischargeGeometry)>,
        margin_skins: Real,
    ) -> Result<Self, String> {
        let mut run = SlabRun::unsplit(
            transport,
            cfg,
            scene,
            dt,
            &state,
            recirculation,
            margin_skins,
        )?;
        run.split(state);
        Ok(run)
    }

    /// `new`, continuing a run of as many ranks in the list order from
    /// `layout` (its checkpoint's), bit for bit. Without a layout that
    /// fits (another rank count, halo or axis; the canonical order, which
    /// needs none) the bed is split afresh, and the reason comes back for
    /// a note. Collective: every rank calls it with the same arguments.
    pub fn resumed(
        transport: T,
        cfg: &Config,
        state: State,
        recirculation: Option<(Discharge, DischargeGeometry)>,
        margin_skins: Real,
        layout: Option<RankLayout>,
    ) -> Result<(Self, Option<String>), String> {
        let scene = cfg.scene().map_err(|e| e.to_string())?;
        let dt = cfg.time.dt;
        let mut run = SlabRun::unsplit(
            transport,
            cfg,
            scene,
            dt,
            &state,
            recirculation,
            margin_skins,
        )?;
        let k = run.transport.size();
        let why = match &layout {
            None => None,
            Some(_) if run.cfg.sum_order != SumOrder::List => {
                Some("the run goes on in the canonical order, which needs no layout".to_owned())
            }
            Some(l) if l.ranks.len() != k => Some(format!(
                "the checkpoint's layout is of {} ranks, not {k}",
                l.ranks.len()
            )),
            Some(l)
                if l.axis as usize != run.slabs.axis
                    || l.halo != run.halo
                    || l.margin != run.margin =>
            {
                Some("the checkpoint's layout has another slab axis, halo or margin".to_owned())
            }
            Some(_) => None,
        };
        match layout {
            Some(l) if why.is_none() => run.take_layout(state, l),
            _ => run.split(state),
        }
        Ok((run, why))
    }

    /// The run before its first split: settings, buffers and an empty
    /// simulation at the time of `state`.
    fn unsplit(
        transport: T,
        cfg: &Config,
        scene: Scene,
        dt: Real,
        state: &State,
        recirculation: Option<(Discharge, DischargeGeometry)>,
        margin_skins: Real,
    ) -> Result<Self, String> {
        if !(margin_skins > 0.0 && margin_skins.is_finite()) {
            return Err(format!(
                "the ghost margin must be a positive number of skins, got {margin_skins}"
            ));
        }
        let mut cfg = cfg.clone();
        // Owned-then-ghosts stays as it is between redistributions: no
        // reordering (the ghost lists index the layout, and each split lays
        // it out in cell order).
        cfg.neighbor.reorder_every = 0;
        let skin = cfg.skin();
        let margin = margin_skins * skin;
        let radius = 0.5 * cfg.particles.diameter;
        let clock = Clock::resumed(state.time, state.step, dt);
        let axis = Slabs::longest_axis(&scene);
        let k = transport.size();
        let transport_rank = transport.rank();
        if state.particles.len() < k {
            return Err(format!(
                "{} ranks for a bed of {} spheres: use at most one rank per sphere (fewer ranks)",
                k,
                state.particles.len()
            ));
        }
        let empty = State {
            particles: Particles::default(),
            ref_pos: Vec::new(),
            history: History::default(),
            time: state.time,
            step: state.step,
            rebuilds: 0,
        };
        let sim = Simulation::resume(&cfg, scene.clone(), empty, dt);
        Ok(SlabRun {
            transport,
            scene,
            sim,
            owned: 0..0,
            slabs: Slabs {
                axis,
                bounds: Vec::new(),
            },
            halo: 2.0 * radius + 2.0 * margin,
            cell: 2.0 * radius + skin,
            margin,
            since: Vec::new(),
            allowed2: Vec::new(),
            send: vec![Vec::new(); k],
            recv: vec![Vec::new(); k],
            send_buf: vec![Vec::new(); k],
            recv_words: Vec::with_capacity(k),
            recv_buf: vec![Vec::new(); k],
            recirculation,
            clock,
            step: state.step,
            dt,
            redistributions: 0,
            stats: SlabStats::default(),
            failed: None,
            cost: Vec::new(),
            steps_at_split: 0,
            compute_at_split: Duration::ZERO,
            window: vec![0.0; k],
            rebalance: Rebalance::default(),
            record_every: 1,
            rebuilds_before: if transport_rank == 0 {
                state.rebuilds
            } else {
                0
            },
            bed_len: state.particles.len(),
            force_sum: Vec::new(),
            cfg,
        })
    }

    pub fn transport(&self) -> &T {
        &self.transport
    }

    /// Change when an imbalance makes the ranks redistribute early (the
    /// bits do not depend on it). Collective: the same on every rank.
    pub fn set_rebalance(&mut self, rebalance: Rebalance) {
        self.rebalance = rebalance;
    }

    /// Do the slabs follow the ranks' measured cost? In the canonical order
    /// only: there the bounds cannot change a bit. In the list order each
    /// rank's sums follow its layout, so the slabs split by count alone and
    /// never early (a split that followed the clock would make the bits
    /// depend on timing).
    pub fn balances_cost(&self) -> bool {
        self.cfg.sum_order == SumOrder::Canonical
    }

    pub fn slabs(&self) -> &Slabs {
        &self.slabs
    }

    /// Steps taken.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// Simulated time, s.
    pub fn time(&self) -> Real {
        self.clock.at(self.step, self.dt)
    }

    /// Owned and ghost counts of this rank.
    pub fn counts(&self) -> (usize, usize) {
        (
            self.owned.len(),
            self.sim.particles.len() - self.owned.len(),
        )
    }

    /// The recirculation (the same on every rank).
    pub fn recirculation(&self) -> Option<&Discharge> {
        self.recirculation.as_ref().map(|(d, _)| d)
    }

    /// The whole bed by id, on every rank. Collective.
    pub fn gather(&self) -> State {
        let all = self
            .transport
            .all_gather(&Share::of(&self.sim, self.owned.clone()).encode());
        let shares: Vec<Share> = all.iter().map(|b| Share::decode(b)).collect();
        Share::assemble(&shares, self.time(), self.step)
    }

    /// The log's scalars of the whole bed, on every rank: each rank's exact
    /// partial sums, merged. Collective.
    pub fn diagnostics(&self) -> Diagnostics {
        let mine = measure_share(&self.sim, self.owned.clone());
        let all = self.transport.all_gather(&mine.encode());
        let mut sums = DiagnosticSums::default();
        for b in &all {
            sums.merge(&DiagnosticSums::decode(b));
        }
        sums.finish(&self.sim)
    }

    /// Every rank's layout, on rank 0 (`None` elsewhere), in the list
    /// order: what a restart on as many ranks takes up (`resumed`). The
    /// canonical order needs none: `Some(None)`. Collective.
    fn layout(&self) -> Option<Option<RankLayout>> {
        if self.balances_cost() {
            return Some(None);
        }
        let p = &self.sim.particles;
        let (owned, n) = (self.owned.len(), p.len());
        let mut mine = Vec::with_capacity(4 + 4 * n + 3 * owned);
        let rebuilds = self.rebuilds_before + self.sim.rebuilds;
        let first = self.owned.start;
        mine.extend([first as f64, owned as f64, n as f64, rebuilds as f64]);
        mine.extend(p.id.iter().map(|&id| id as f64));
        for v in self.sim.lists.ref_pos.iter().chain(&self.since) {
            mine.extend_from_slice(v.as_slice());
        }
        let all = self.transport.gather_to_root(&mine)?;
        let v3 = |w: &[f64]| -> Vec<Vec3> {
            w.chunks_exact(3)
                .map(|c| Vec3::new(c[0], c[1], c[2]))
                .collect()
        };
        let ranks = all
            .iter()
            .map(|w| {
                let (first, owned, n) = (w[0] as usize, w[1] as usize, w[2] as usize);
                let (ids, rest) = w[4..].split_at(n);
                let (refs, since) = rest.split_at(3 * n);
                RankSlab {
                    ids: ids.iter().map(|&id| id as u32).collect(),
                    owned: first..first + owned,
                    ref_pos: v3(refs),
                    split_pos: v3(since),
                    rebuilds: w[3] as u64,
                }
            })
            .collect();
        Some(Some(RankLayout {
            axis: self.slabs.axis as u32,
            bounds: self.slabs.bounds.clone(),
            halo: self.halo,
            margin: self.margin,
            ranks,
        }))
    }

    /// Take this rank's slab of the whole bed `state`.
    fn split(&mut self, state: State) {
        let k = self.transport.size();
        let me = self.transport.rank();
        let p = &state.particles;
        // Balance the cost: each sphere weighs what a sphere of the rank
        // that held it cost per step since the last split (the bits do not
        // depend on where the bounds fall).
        let by_cost = self.balances_cost();
        let cost = if by_cost {
            self.measured_costs()
        } else {
            Vec::new()
        };
        let old = self.slabs.clone();
        let first = old.count() != k || !by_cost;
        self.slabs = Slabs::weighted(
            &p.pos,
            |i| {
                if first {
                    1.0
                } else {
                    cost[old.owner(&p.pos[i])]
                }
            },
            self.slabs.axis,
            k,
        );
        // Every rank sees the whole bed: who owns what, and who holds what
        // as a ghost, in ascending id (the gathered state is by id).
        let owner: Vec<usize> = p.pos.iter().map(|x| self.slabs.owner(x)).collect();
        let (slabs, halo) = (self.slabs.clone(), self.halo);
        let ghost_of = |s: usize, i: usize| slabs.is_ghost_of(s, &p.pos[i], halo);
        let (a, lo) = (self.slabs.axis, self.slabs.range(me).0);
        let (mut below, mut mine, mut above) = (Vec::new(), Vec::new(), Vec::new());
        for (i, &o) in owner.iter().enumerate() {
            if o == me {
                mine.push(i);
            } else if ghost_of(me, i) {
                if p.pos[i][a] < lo {
                    below.push(i);
                } else {
                    above.push(i);
                }
            }
        }
        // Each part in cell order, layers across the slab axis first:
        // neighbours near in memory (ids carry no locality once the bed
        // has flowed; the canonical sums do not depend on the order), and
        // a list chunk's partners in its own layer and the next, the two
        // windows its force array covers (`forces::Reach`), the ghosts
        // being the next layer at either end of the slab. (With owned
        // first and z first whatever the axis, a chunk along a boundary
        // across y also reached the ghosts at the end: the 2.4e5 bed ran
        // on 2 ranks in the list order at 5.0e6 particle-steps/s, its sums
        // 62 % of the time, against 1.07e7 and 18 % in this order.)
        let h = self.cell;
        let (b, c) = ([2, 2, 1][a], [1, 0, 0][a]);
        let cell = |i: &usize| {
            let x = &p.pos[*i];
            let at = |v: Real| (v / h).floor() as i64;
            (at(x[a]), at(x[b]), at(x[c]))
        };
        for part in [&mut below, &mut mine, &mut above] {
            part.sort_by_cached_key(cell);
        }
        let owned = below.len()..below.len() + mine.len();
        let mut local = below;
        local.append(&mut mine);
        local.append(&mut above);
        self.link(&owner, &local, owned.clone(), ghost_of);
        if self.redistributions > 0 {
            // Arrivals: owned now, not before (ids are 0..n).
            let mut before = vec![false; p.len()];
            for &id in &self.sim.particles.id[self.owned.clone()] {
                before[id as usize] = true;
            }
            self.stats.arrived += local[owned.clone()]
                .iter()
                .filter(|&&i| !before[p.id[i] as usize])
                .count() as u64;
        }
        self.install(&state, &local, owned, None);
    }

    /// Take up this rank's part of `layout` (a list-order run's, at the
    /// checkpoint `state` was read from) as the uninterrupted run had it:
    /// the same particles in the same order, lists from the same reference
    /// positions, the same allowances to the next split.
    fn take_layout(&mut self, state: State, layout: RankLayout) {
        let (k, me) = (self.transport.size(), self.transport.rank());
        let p = &state.particles;
        let n = p.len();
        let mut at = vec![0usize; n];
        for (i, &id) in p.id.iter().enumerate() {
            at[id as usize] = i;
        }
        // Who owns each sphere, and each rank's ghosts (sorted indices: a
        // few per cent of N a rank, where a flag per sphere and rank would
        // take K x N).
        let mut owner = vec![0usize; n];
        let mut ghost: Vec<Vec<usize>> = vec![Vec::new(); k];
        for (r, slab) in layout.ranks.iter().enumerate() {
            for (e, &id) in slab.ids.iter().enumerate() {
                if slab.owned.contains(&e) {
                    owner[at[id as usize]] = r;
                } else {
                    ghost[r].push(at[id as usize]);
                }
            }
            ghost[r].sort_unstable();
        }
        self.slabs = Slabs {
            axis: layout.axis as usize,
            bounds: layout.bounds,
        };
        let mut slabs = layout.ranks;
        let mine: RankSlab = slabs.swap_remove(me);
        let local: Vec<usize> = mine.ids.iter().map(|&id| at[id as usize]).collect();
        self.link(&owner, &local, mine.owned.clone(), |q, i| {
            ghost[q].binary_search(&i).is_ok()
        });
        self.install(
            &state,
            &local,
            mine.owned,
            Some((mine.ref_pos, mine.split_pos)),
        );
        self.rebuilds_before = mine.rebuilds;
    }

    /// The ghost lists of the local order `local` (indices into the whole
    /// bed, those at `owned` owned): to each rank q, the owned spheres it
    /// `holds(q, i)` as ghosts; from it, the ghosts `owner` says it owns.
    /// Both sides list them in their local order, which is the same order.
    fn link(
        &mut self,
        owner: &[usize],
        local: &[usize],
        owned: Range<usize>,
        holds: impl Fn(usize, usize) -> bool,
    ) {
        let me = self.transport.rank();
        for q in 0..self.transport.size() {
            self.send[q].clear();
            self.recv[q].clear();
            if q == me {
                continue;
            }
            for (o, &i) in local.iter().enumerate() {
                if owned.contains(&o) {
                    if holds(q, i) {
                        self.send[q].push(o as u32);
                    }
                } else if owner[i] == q {
                    self.recv[q].push(o as u32);
                }
            }
        }
    }

    /// Make this rank's simulation of the particles `local` of the whole
    /// bed `state` (indices, those at `owned` owned), lists built at the
    /// current positions, or from `stored` (the reference positions and
    /// the owned positions at the last split, of a layout).
    fn install(
        &mut self,
        state: &State,
        local: &[usize],
        owned: Range<usize>,
        stored: Option<(Vec<Vec3>, Vec<Vec3>)>,
    ) {
        let me = self.transport.rank();
        let p = &state.particles;
        let mut q = Particles::default();
        for &i in local {
            q.id.push(p.id[i]);
            q.pos.push(p.pos[i]);
            q.vel.push(p.vel[i]);
            q.omega.push(p.omega[i]);
            q.force.push(p.force[i]);
            q.torque.push(p.torque[i]);
            q.passes.push(p.passes[i]);
        }
        let n = state.particles.len();
        let mut here = vec![false; n];
        for &id in &q.id {
            here[id as usize] = true;
        }
        let history = History {
            pairs: state
                .history
                .pairs
                .iter()
                .filter(|e| here[e.0 as usize] && here[e.1 as usize])
                .copied()
                .collect(),
            walls: state
                .history
                .walls
                .iter()
                .filter(|e| here[e.0 as usize])
                .copied()
                .collect(),
        };
        let (ref_pos, since) =
            stored.unwrap_or_else(|| (q.pos.clone(), q.pos[owned.clone()].to_vec()));
        self.since = since;
        // How far each owned sphere may move before a redistribution is
        // due: the margin, or more with room to the next slab (a sphere
        // falling inside its slab needs none; docs/mpi-design.md).
        let (r, m) = (0.5 * self.cfg.particles.diameter, self.margin);
        self.allowed2 = self
            .since
            .iter()
            .map(|x| {
                let a = m + (0.5 * self.slabs.room(me, x) - 2.0 * r - 2.0 * m).max(0.0);
                a * a
            })
            .collect();
        let sub = State {
            ref_pos,
            particles: q,
            history,
            time: state.time,
            step: state.step,
            rebuilds: 0,
        };
        let timers = self.sim.timers;
        self.rebuilds_before += self.sim.rebuilds;
        self.sim = Simulation::resume(&self.cfg, self.scene.clone(), sub, self.dt);
        self.sim.timers = timers;
        self.sim.record_every = self.record_every;
        self.sim.clock = self.clock;
        self.sim.time = self.clock.at(self.step, self.dt);
        self.owned = owned;
        self.redistributions += 1;
    }

    /// Each rank's cost per owned sphere and step relative to the mean,
    /// from the steps since the last split, smoothed and kept within a
    /// factor 2 (collective).
    fn measured_costs(&mut self) -> Vec<Real> {
        let k = self.transport.size();
        let steps = self.stats.steps - self.steps_at_split;
        let secs = self.cpu_since_split();
        let mine = [secs / ((self.owned.len() as Real).max(1.0) * steps.max(1) as Real)];
        let all = self.transport.all_gather(&mine);
        self.steps_at_split = self.stats.steps;
        self.compute_at_split = self.stats.compute_cpu;
        if self.cost.len() != k {
            self.cost = vec![1.0; k];
        }
        // Too few steps to say (the first split, or two in a row): as
        // before. A window long enough to trigger a rebalance is what the
        // cores cost now (the host's cores drift apart for seconds:
        // docs/performance.md); a shorter one is smoothed.
        if steps >= MIN_STEPS_FOR_COST {
            let mean = all.iter().map(|w| w[0]).sum::<Real>() / k as Real;
            let trusted = steps >= self.rebalance.after_steps;
            if mean > 0.0 && mean.is_finite() {
                for (c, w) in self.cost.iter_mut().zip(&all) {
                    let now = (w[0] / mean).clamp(0.5, 2.0);
                    *c = if trusted { now } else { 0.5 * (*c + now) };
                }
            }
        }
        self.cost.clone()
    }

    /// This rank's CPU time in its own steps since the last split, s.
    fn cpu_since_split(&self) -> f64 {
        (self.stats.compute_cpu - self.compute_at_split).as_secs_f64()
    }

    /// Copy each ghost's motion from its owner; each message carries the
    /// sender's `flags` and its compute time since the last split too (one
    /// collective a step for all three). Returns the flags of all ranks,
    /// or-ed; `window` holds the compute times.
    fn update_ghosts(&mut self, flags: u32) -> u32 {
        let me = self.transport.rank();
        let mine = self.cpu_since_split();
        self.window[me] = mine;
        let p = &self.sim.particles;
        for (q, (buf, list)) in self.send_buf.iter_mut().zip(&self.send).enumerate() {
            buf.clear();
            if q == me {
                continue;
            }
            for &k in list {
                let k = k as usize;
                for v in [p.pos[k], p.vel[k], p.omega[k]] {
                    buf.extend_from_slice(v.as_slice());
                }
            }
            buf.push(flags as f64);
            buf.push(mine);
        }
        self.recv_words.clear();
        self.recv_words
            .extend(
                self.recv
                    .iter()
                    .enumerate()
                    .map(|(q, r)| if q == me { 0 } else { 9 * r.len() + 2 }),
            );
        self.transport
            .exchange_into(&self.send_buf, &self.recv_words, &mut self.recv_buf);
        let p = &mut self.sim.particles;
        let mut all = flags;
        for (q, (buf, list)) in self.recv_buf.iter().zip(&self.recv).enumerate() {
            if q == me {
                continue;
            }
            let (motion, tail) = buf.split_at(9 * list.len());
            all |= tail[0] as u32;
            self.window[q] = tail[1];
            for (row, &k) in motion.chunks_exact(9).zip(list) {
                let k = k as usize;
                p.pos[k] = Vec3::new(row[0], row[1], row[2]);
                p.vel[k] = Vec3::new(row[3], row[4], row[5]);
                p.omega[k] = Vec3::new(row[6], row[7], row[8]);
            }
        }
        self.sim.resync_drift();
        all
    }

    /// Has an owned particle moved farther than it may (`allowed2`) since
    /// the last redistribution?
    fn beyond_margin(&self) -> bool {
        let p = &self.sim.particles;
        p.pos[self.owned.clone()]
            .iter()
            .zip(&self.since)
            .zip(&self.allowed2)
            .any(|((x, s), &a2)| {
                let d2 = (x - s).norm_squared();
                // NaN counts as beyond.
                d2 >= a2 || d2.is_nan()
            })
    }

    /// One step of `dt`, as `Simulation::step` takes it on one process.
    /// Collective. A rank whose step fails says so in the next step's
    /// ghost messages: that step, or `settle`, returns the error on every
    /// rank, before any rank has used the bad state.
    pub fn step(&mut self) -> Result<(), Instability> {
        self.step_fused(false)
    }

    /// `step`; with `fuse_next`, its sums take the next step's first half
    /// too (`Simulation::step_and_drift`), and the state is a whole step's
    /// only after an unfused step.
    fn step_fused(&mut self, fuse_next: bool) -> Result<(), Instability> {
        let t0 = Instant::now();
        if !self.sim.drift_taken() {
            self.sim.drift_first_half();
        }
        // Recirculation acts in this step when a removal is due or a
        // sphere waits: the same `now` as `Simulation::recirculate`.
        let now = self.clock.at(self.step + 1, self.dt) + 0.5 * self.dt;
        let recirculates = self
            .recirculation
            .as_ref()
            .is_some_and(|(d, _)| now >= d.next_due || !d.queue.is_empty());
        let due_here = if recirculates || self.beyond_margin() {
            DUE
        } else {
            0
        };
        let mine = due_here | if self.failed.is_some() { FAILED } else { 0 };
        // Every rank takes the same branch: the flags are agreed on.
        let flags = self.update_ghosts(mine);
        if flags & FAILED != 0 {
            return Err(self.failure());
        }
        // Every rank holds the same window, so all decide alike.
        let steps = self.stats.steps - self.steps_at_split;
        let rebalances =
            flags & DUE == 0 && self.balances_cost() && self.rebalance.due(&self.window, steps);
        if rebalances {
            self.stats.rebalances += 1;
        }
        let due = flags & DUE != 0 || rebalances;
        let t1 = Instant::now();
        self.stats.exchange += t1 - t0;
        if due {
            let mine = Share::of(&self.sim, self.owned.clone()).encode();
            self.stats.redistribution_words += mine.len() as u64;
            let all = self.transport.all_gather(&mine);
            let shares: Vec<Share> = all.iter().map(|b| Share::decode(b)).collect();
            let mut state = Share::assemble(&shares, self.time(), self.step);
            let mut moves = Vec::new();
            if let Some((d, geo)) = self.recirculation.as_mut() {
                let (mut candidates, mut moved) = (Vec::new(), Vec::new());
                let before = state.particles.pos.clone();
                d.apply(
                    now,
                    &mut state.particles,
                    geo,
                    true,
                    &mut candidates,
                    &mut moved,
                );
                let mut moved_id = vec![false; state.particles.len()];
                for &k in &moved {
                    let k = k as usize;
                    let id = state.particles.id[k] as usize;
                    if !moved_id[id] {
                        moved_id[id] = true;
                        moves.push((self.slabs.owner(&before[k]), k));
                    }
                }
                state
                    .history
                    .pairs
                    .retain(|e| !moved_id[e.0 as usize] && !moved_id[e.1 as usize]);
                state.history.walls.retain(|e| !moved_id[e.0 as usize]);
            }
            let moved_pos = state.particles.pos.clone();
            self.split(state);
            self.sim.resync_drift();
            // Replicated: every rank counts the same moves.
            self.stats.recirculated_across += moves
                .iter()
                .filter(|&&(from, k)| self.slabs.owner(&moved_pos[k]) != from)
                .count() as u64;
            self.stats.redistribute += t1.elapsed();
        }
        self.stats.steps += 1;
        self.stats.owned_sum += self.owned.len() as u64;
        self.stats.ghost_sum += (self.sim.particles.len() - self.owned.len()) as u64;
        self.stats.ghost_words += self.send_buf.iter().map(|b| b.len() as u64).sum::<u64>();
        let t2 = Instant::now();
        let c2 = process_cpu_time();
        let stepped = if fuse_next {
            self.sim.step_and_drift()
        } else {
            self.sim.step()
        };
        if let Err(e) = stepped {
            if self.transport.rank() != 0 {
                // Rank 0 says the job failed; the reason is here.
                eprintln!("silo: rank {}: {e}", self.transport.rank());
            }
            self.failed = Some(e);
        }
        self.stats.compute += t2.elapsed();
        self.stats.compute_cpu += process_cpu_time().saturating_sub(c2);
        self.step += 1;
        Ok(())
    }

    /// After the last step of a batch: the failure of any rank's last step,
    /// on every rank. Collective.
    pub fn settle(&mut self) -> Result<(), Instability> {
        if self.transport.any(self.failed.is_some()) {
            return Err(self.failure());
        }
        Ok(())
    }

    /// This rank's failure, or word that another rank failed.
    fn failure(&self) -> Instability {
        self.failed.clone().unwrap_or_else(|| Instability {
            message: format!(
                "another rank's state went bad before step {}; stopped with it",
                self.step + 1
            ),
        })
    }
}

/// CPU time of this process so far (all threads), zero where the clock
/// cannot be read (tests/cpu_clock.rs).
pub fn process_cpu_time() -> Duration {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid timespec for the call to fill in.
    let ok = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) } == 0;
    if ok {
        Duration::new(t.tv_sec as u64, t.tv_nsec as u32)
    } else {
        Duration::ZERO
    }
}

/// Steps between splits below which the measured cost is not trusted.
const MIN_STEPS_FOR_COST: u64 = 100;

/// When ranks redistribute before a removal or the margin asks them to:
/// once `after_steps` steps since the last split have taken the slowest
/// rank `imbalance` more CPU time than the mean (its own steps, not its
/// waits, nor the time the OS gave its core to another process).
/// Fixed slabs cannot follow a core that slows down for seconds; this
/// moves the bounds to the measured cost within a few hundred steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rebalance {
    pub after_steps: u64,
    /// Relative excess of the slowest rank, e.g. 0.1 for 10 %; infinite:
    /// never; -1: every `after_steps` (tests).
    pub imbalance: Real,
}

impl Default for Rebalance {
    fn default() -> Self {
        Rebalance {
            after_steps: 300,
            imbalance: 0.1,
        }
    }
}

impl Rebalance {
    /// Never early: splits at removals and margins only.
    pub const NEVER: Rebalance = Rebalance {
        after_steps: u64::MAX,
        imbalance: Real::INFINITY,
    };

    /// Is a rebalance due, the ranks' compute times since the last split
    /// being `window`, `steps` steps ago?
    pub fn due(&self, window: &[f64], steps: u64) -> bool {
        if steps < self.after_steps || window.len() < 2 {
            return false;
        }
        let mean = window.iter().sum::<f64>() / window.len() as f64;
        let slowest = window.iter().copied().fold(0.0, f64::max);
        mean > 0.0 && slowest > (1.0 + self.imbalance) * mean
    }
}

/// The flags each rank sends with its ghosts: a redistribution is due; the
/// last step failed.
const DUE: u32 = 1;
const FAILED: u32 = 2;

impl<T: Transport> Engine for SlabRun<T> {
    fn step_index(&self) -> u64 {
        self.step
    }

    fn time(&self) -> f64 {
        SlabRun::time(self)
    }

    fn bed_len(&self) -> usize {
        self.bed_len
    }

    fn set_record_every(&mut self, every: u64) {
        self.record_every = every;
        self.sim.record_every = every;
    }

    fn advance(&mut self, n: u64) -> Result<(), Instability> {
        for k in 0..n {
            self.step_fused(k + 1 < n)?;
        }
        self.settle()
    }

    fn diagnostics(&mut self) -> Diagnostics {
        SlabRun::diagnostics(self)
    }

    fn worst_overlap(&self) -> (u32, Option<u32>, Real) {
        let (a, b, o) = worst_overlap(&self.sim);
        let mine = [a as f64, b.map_or(-1.0, |b| b as f64), o];
        let all = self.transport.all_gather(&mine);
        // The largest; ties to the lowest rank.
        let w = all
            .iter()
            .fold(&all[0], |w, x| if x[2] > w[2] { x } else { w });
        (w[0] as u32, (w[1] >= 0.0).then_some(w[1] as u32), w[2])
    }

    fn counters(&self) -> Counters {
        let mine = (self.rebuilds_before + self.sim.rebuilds) as f64;
        let rebuilds = self
            .transport
            .all_gather(&[mine])
            .iter()
            .map(|w| w[0] as u64)
            .sum();
        let (removed, inserted, queued) = self
            .recirculation()
            .map(|d| (d.removed, d.inserted, d.queue.len() as u64))
            .unwrap_or_default();
        Counters {
            removed,
            inserted,
            queued,
            rebuilds,
        }
    }

    fn any(&self, flag: bool) -> bool {
        self.transport.any(flag)
    }

    fn writes(&self) -> bool {
        self.transport.rank() == 0
    }

    fn frame(&mut self, write: &mut FrameSink) -> Result<(), String> {
        // Each owned sphere's sum is complete on its rank (all its
        // contacts are local) and in partner-id order, as on one process.
        contact_force_sums(&self.sim, &mut self.force_sum);
        let p = &self.sim.particles;
        let mut mine = Vec::with_capacity(FRAME_WORDS * self.owned.len());
        for k in self.owned.clone() {
            mine.push(p.id[k] as f64);
            for v in [p.pos[k], p.vel[k], p.omega[k]] {
                mine.extend_from_slice(v.as_slice());
            }
            mine.push(self.force_sum[k]);
        }
        let Some(all) = self.transport.gather_to_root(&mine) else {
            return Ok(());
        };
        let n = self.bed_len;
        let mut bed = Particles::at_rest(vec![Vec3::zeros(); n]);
        let mut sums = vec![0.0; n];
        for row in all.iter().flat_map(|w| w.chunks_exact(FRAME_WORDS)) {
            let id = row[0] as usize;
            bed.pos[id] = Vec3::new(row[1], row[2], row[3]);
            bed.vel[id] = Vec3::new(row[4], row[5], row[6]);
            bed.omega[id] = Vec3::new(row[7], row[8], row[9]);
            sums[id] = row[10];
        }
        write(self.time(), self.step, &bed, &sums)
    }

    fn checkpoint(&self, cfg: &Config) -> Option<Checkpoint> {
        let rebuilds = self.counters().rebuilds;
        // Both gathers on every rank before any returns.
        let layout = self.layout();
        let mine = Share::of(&self.sim, self.owned.clone()).encode();
        let all = self.transport.gather_to_root(&mine)?;
        let shares: Vec<Share> = all.iter().map(|b| Share::decode(b)).collect();
        let mut state = Share::assemble(&shares, self.time(), self.step);
        state.rebuilds = rebuilds;
        // The stored input says how these bits were summed.
        let mut stored = cfg.clone();
        stored.sum_order = self.cfg.sum_order;
        let mut ck = Checkpoint::new(stored.to_yaml(), state, self.dt);
        ck.discharge = self.recirculation().map(Discharge::state);
        ck.layout = layout?;
        Some(ck)
    }

    fn timers(&self) -> StageTimers {
        self.sim.timers
    }

    fn report(&self) -> Option<String> {
        Some(SlabRun::report(self))
    }
}

/// `silo pack` on the ranks of `transport`: every rank places the same
/// random cloud from the seed, the ranks settle it slab by slab (`cfg`
/// must say `sum_order: canonical`: then the bed has the bits of
/// `pack::pack` on one process with that input), and every rank gets the
/// whole bed and its statistics (rank 0 writes it; a bench on ranks times
/// it). `progress` as `pack::pack`'s, on every rank. Collective.
pub fn pack_decomposed<T: Transport>(
    transport: T,
    cfg: &Config,
    progress: impl FnMut(Real, Real, Real),
) -> Result<(Simulation, crate::pack::PackStats), String> {
    let wall0 = Instant::now();
    let cloud = crate::pack::start(cfg).map_err(|e| e.to_string())?;
    let raised = cloud.scene.clone();
    let mut run = SlabRun::with_scene(
        transport,
        cfg,
        raised,
        cfg.packing.dt,
        cloud.snapshot(),
        None,
        MARGIN_SKINS,
    )?;
    drop(cloud);
    crate::pack::settle(cfg, &mut run, progress).map_err(|e| e.to_string())?;
    let (time, steps) = (run.time(), run.step_count());
    let bed = run.gather();
    crate::pack::finish(cfg, bed, time, steps, wall0).map_err(|e| e.to_string())
}

/// A decomposed pack settles slab by slab; the speeds are the whole bed's.
impl<T: Transport> crate::pack::Settling for SlabRun<T> {
    fn settle_steps(&mut self, n: u64) -> Result<(), Instability> {
        Engine::advance(self, n)
    }

    fn speeds(&mut self) -> (Real, Real) {
        let d = SlabRun::diagnostics(self);
        (d.mean_speed, d.max_speed)
    }

    fn settle_time(&self) -> Real {
        self.time()
    }
}

/// What one rank's decomposition did over a run: the cost of the
/// exchanges, and evidence that spheres move between ranks.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SlabStats {
    pub steps: u64,
    /// Spheres that came to this rank at a redistribution.
    pub arrived: u64,
    /// Recirculated spheres put back on another rank than the one they
    /// were taken from (the same count on every rank).
    pub recirculated_across: u64,
    /// Words (f64) of ghost motion this rank sent, over all steps.
    pub ghost_words: u64,
    /// Words of this rank's owned spheres in the redistributions' gathers.
    pub redistribution_words: u64,
    /// Owned and ghost counts summed over the steps (for the means).
    pub owned_sum: u64,
    pub ghost_sum: u64,
    /// Wall time of the ghost update and the agreement, and of the
    /// redistributions.
    pub exchange: Duration,
    pub redistribute: Duration,
    /// Wall time of the rank's own steps (forces, sums, lists).
    pub compute: Duration,
    /// CPU time of the same (all the rank's threads): what the slabs
    /// balance. Wall time would count the time the OS gave the core to
    /// another process, and a split by it would load the rank that does
    /// run.
    pub compute_cpu: Duration,
    /// Redistributions for an imbalance alone (`Rebalance`).
    pub rebalances: u64,
}

impl SlabStats {
    const WORDS: usize = 12;

    fn encode(&self) -> [f64; Self::WORDS] {
        [
            self.steps as f64,
            self.arrived as f64,
            self.recirculated_across as f64,
            self.ghost_words as f64,
            self.redistribution_words as f64,
            self.owned_sum as f64,
            self.ghost_sum as f64,
            self.exchange.as_secs_f64(),
            self.redistribute.as_secs_f64(),
            self.compute.as_secs_f64(),
            self.rebalances as f64,
            self.compute_cpu.as_secs_f64(),
        ]
    }

    fn decode(w: &[f64]) -> SlabStats {
        SlabStats {
            steps: w[0] as u64,
            arrived: w[1] as u64,
            recirculated_across: w[2] as u64,
            ghost_words: w[3] as u64,
            redistribution_words: w[4] as u64,
            owned_sum: w[5] as u64,
            ghost_sum: w[6] as u64,
            exchange: Duration::from_secs_f64(w[7]),
            redistribute: Duration::from_secs_f64(w[8]),
            compute: Duration::from_secs_f64(w[9]),
            rebalances: w[10] as u64,
            compute_cpu: Duration::from_secs_f64(w[11]),
        }
    }
}

impl<T: Transport> SlabRun<T> {
    /// Every rank's stats, in rank order (collective).
    pub fn all_stats(&self) -> Vec<SlabStats> {
        self.transport
            .all_gather(&self.stats.encode())
            .iter()
            .map(|w| SlabStats::decode(w))
            .collect()
    }

    /// The decomposition's report, one line (collective).
    pub fn report(&self) -> String {
        let all = self.all_stats();
        let steps = all[0].steps.max(1) as f64;
        let k = all.len();
        let owned: Vec<String> = all
            .iter()
            .map(|s| format!("{:.0}", s.owned_sum as f64 / steps))
            .collect();
        let ghosts: Vec<String> = all
            .iter()
            .map(|s| format!("{:.0}", s.ghost_sum as f64 / steps))
            .collect();
        let ghost_share = all.iter().map(|s| s.ghost_sum).sum::<u64>() as f64
            / all.iter().map(|s| s.owned_sum).sum::<u64>().max(1) as f64;
        let bytes_per_step =
            8.0 * all.iter().map(|s| s.ghost_words).sum::<u64>() as f64 / steps / k as f64;
        let wall = |f: fn(&SlabStats) -> Duration| {
            all.iter().map(|s| f(s).as_secs_f64()).sum::<f64>() / k as f64
        };
        format!(
            "{k} ranks, slabs along {}: owned {} and ghosts {} per rank (mean; ghosts {:.1} % of owned); {} redistributions{}, {} spheres changed rank, {} of them recirculated; ghost motion {:.0} bytes sent per step per rank, redistributions {:.0} bytes gathered per step per rank; per rank {:.2} s in ghost updates and agreement, {:.2} s in redistributions; the steps themselves {} s ({} s CPU)",
            ["x", "y", "z"][self.slabs.axis],
            owned.join("/"),
            ghosts.join("/"),
            100.0 * ghost_share,
            self.redistributions - 1,
            match self.redistributions - 1 {
                0 => String::new(),
                r => format!(
                    " (one per {:.0} steps; {} for an imbalance)",
                    steps / r as f64,
                    all[0].rebalances
                ),
            },
            all.iter().map(|s| s.arrived).sum::<u64>(),
            all[0].recirculated_across,
            bytes_per_step,
            8.0 * all.iter().map(|s| s.redistribution_words).sum::<u64>() as f64 / steps,
            wall(|s| s.exchange),
            wall(|s| s.redistribute),
            all.iter()
                .map(|s| format!("{:.2}", s.compute.as_secs_f64()))
                .collect::<Vec<_>>()
                .join("/"),
            all.iter()
                .map(|s| format!("{:.2}", s.compute_cpu.as_secs_f64()))
                .collect::<Vec<_>>()
                .join("/"),
        )
    }
}

/// A frame's words per sphere: id, position, velocity, spin, force sum.
const FRAME_WORDS: usize = 11;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rebalance_is_due_only_for_a_lasting_imbalance() {
        let r = Rebalance {
            after_steps: 300,
            imbalance: 0.1,
        };
        // Too early, however uneven.
        assert!(!r.due(&[1.0, 2.0], 299));
        // Slowest 1.2 against a mean of 1.1: 9 % over it, not yet.
        assert!(!r.due(&[1.0, 1.2], 300));
        // 1.3 against 1.15: 13 % over.
        assert!(r.due(&[1.0, 1.3], 300));
        assert!(r.due(&[1.0, 1.0, 1.5], 1000));
        // No time measured, one rank, or never.
        assert!(!r.due(&[0.0, 0.0], 1000));
        assert!(!r.due(&[1.0], 1000));
        assert!(!Rebalance::NEVER.due(&[1.0, 100.0], u64::MAX - 1));
    }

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
