//! Fast particles: a rebuild whose cost follows what moved.
//!
//! The Verlet list stays valid for every pair whose two particles have moved
//! less than half the skin since the build. A particle that has moved more
//! (a reinserted sphere falling onto the bed at 2 m/s, a sphere just put back
//! at the top) is *fast*: rather than rebuilding the whole list for it, each
//! step searches the cell grid around it for contacts the list lacks and
//! keeps them as extra slots after the listed ones, springs and all. A full
//! rebuild comes only when the fast particles grow too many.
//!
//! Why the grid of the last build still finds every partner: a slow partner
//! b is within s/2 of where it was binned, so a contact (|a - b| < 2r) puts
//! b's binned position within 2r + s/2 of a, less than one cell (>= 2r + s).
//! Pairs of two fast particles are checked directly.
//!
//! The extra slots live at the end of `pairs` and `walls` (and of their
//! slot forces, `forces::ForceWorkspace`), sorted, so the force passes, the diagnostics and the
//! contact history see them like any slot; the per-particle sums add them
//! after the listed slots, in slot order (`forces::sums::add_extras`).

use super::verlet_list::{pair_key, NeighborLists, PairSlot, WallSlot};
use crate::math::{Real, Vec3};
use crate::scene::Scene;

impl NeighborLists {
    /// Number of listed (CSR) pair slots; extra slots follow them.
    pub fn listed_pairs(&self) -> usize {
        self.pair_start.last().map_or(0, |&n| n as usize)
    }

    /// Number of listed wall slots; extra wall slots follow them.
    pub fn listed_walls(&self) -> usize {
        self.wall_start.last().map_or(0, |&n| n as usize)
    }

    /// Are there extra slots?
    pub fn has_extras(&self) -> bool {
        self.pairs.len() > self.listed_pairs() || self.walls.len() > self.listed_walls()
    }

    /// The extra pair slots (contacts of fast particles the list lacks).
    pub fn extra_pairs(&self) -> &[PairSlot] {
        &self.pairs[self.listed_pairs()..]
    }

    /// The extra wall slots.
    pub fn extra_walls(&self) -> &[WallSlot] {
        &self.walls[self.listed_walls()..]
    }

    /// Is the pair (lo, hi), lo < hi, in the list?
    pub fn is_listed(&self, lo: u32, hi: u32) -> bool {
        let row = self.pair_start[lo as usize] as usize..self.pair_start[lo as usize + 1] as usize;
        self.pairs[row].binary_search_by_key(&hi, |s| s.j).is_ok()
    }

    fn wall_is_listed(&self, k: u32, feature: u32) -> bool {
        let row = self.wall_start[k as usize] as usize..self.wall_start[k as usize + 1] as usize;
        self.walls[row].iter().any(|s| s.feature == feature)
    }

    /// Replace the extra slots by the contacts of the `fast` particles
    /// (ascending indices) at `pos` that the list lacks, keeping the springs
    /// of those that were extra slots already.
    pub fn update_extras(&mut self, pos: &[Vec3], fast: &[u32], scene: &Scene, radius: Real) {
        let touch2 = 4.0 * radius * radius;
        // Candidate pairs: slow partners from the grid, fast ones directly.
        self.extra_keys.clear();
        for (x, &a) in fast.iter().enumerate() {
            let pa = pos[a as usize];
            let st = self.grid.stencil(self.grid.coords(&pa));
            for cz in st[2].0..=st[2].1 {
                for cy in st[1].0..=st[1].1 {
                    for cx in st[0].0..=st[0].1 {
                        let cell = self.grid.index([cx, cy, cz]);
                        let (s, e) = (
                            self.grid.start[cell] as usize,
                            self.grid.start[cell + 1] as usize,
                        );
                        for &b in &self.grid.items[s..e] {
                            if b != a && (pos[b as usize] - pa).norm_squared() < touch2 {
                                self.extra_keys.push(pair_key(a.min(b), a.max(b)));
                            }
                        }
                    }
                }
            }
            for &b in &fast[x + 1..] {
                if (pos[b as usize] - pa).norm_squared() < touch2 {
                    self.extra_keys.push(pair_key(a, b));
                }
            }
        }
        self.extra_keys.sort_unstable();
        self.extra_keys.dedup();

        // New extra pair slots, springs carried from the old ones.
        let listed = self.listed_pairs();
        self.extra_scratch.clear();
        for &key in &self.extra_keys {
            let (lo, hi) = ((key >> 32) as u32, key as u32);
            if self.is_listed(lo, hi) {
                continue;
            }
            let old = &self.pairs[listed..];
            let spring = old
                .binary_search_by_key(&key, |s| pair_key(s.i, s.j))
                .map_or(Vec3::zeros(), |k| old[k].spring);
            self.extra_scratch.push(PairSlot {
                i: lo,
                j: hi,
                spring,
            });
        }
        self.pairs.truncate(listed);
        self.pairs.extend_from_slice(&self.extra_scratch);

        // New extra wall slots.
        let listed_w = self.listed_walls();
        self.extra_wall_scratch.clear();
        for &a in fast {
            for (f, &feature) in scene.features.iter().enumerate() {
                let f = f as u32;
                if scene.touch(feature, &pos[a as usize], radius).is_none()
                    || self.wall_is_listed(a, f)
                {
                    continue;
                }
                let old = &self.walls[listed_w..];
                let key = pair_key(a, f);
                let spring = old
                    .binary_search_by_key(&key, |s| pair_key(s.i, s.feature))
                    .map_or(Vec3::zeros(), |k| old[k].spring);
                self.extra_wall_scratch.push(WallSlot {
                    i: a,
                    feature: f,
                    spring,
                });
            }
        }
        self.walls.truncate(listed_w);
        self.walls.extend_from_slice(&self.extra_wall_scratch);
        self.mark_extras();
    }

    /// Flag the particles that have extra slots (their sums need them).
    pub(super) fn mark_extras(&mut self) {
        for &k in &self.extra_particles {
            self.extra_mark[k as usize] = false;
        }
        self.extra_particles.clear();
        let listed = self.listed_pairs();
        let listed_w = self.listed_walls();
        for s in &self.pairs[listed..] {
            self.extra_particles.push(s.i);
            self.extra_particles.push(s.j);
        }
        for s in &self.walls[listed_w..] {
            self.extra_particles.push(s.i);
        }
        self.extra_particles.sort_unstable();
        self.extra_particles.dedup();
        self.extra_mark.resize(self.ref_pos.len(), false);
        for &k in &self.extra_particles {
            self.extra_mark[k as usize] = true;
        }
    }

    /// After a build from a stored history: the stored springs the list has
    /// no slot for were extra slots when the state was stored; put them back.
    pub(super) fn restore_extras(&mut self, ids: &[u32]) {
        // Ids need not be 0..n (a subdomain holds some of the bed's).
        let top = ids.iter().max().map_or(0, |&m| m as usize + 1);
        let mut index = vec![u32::MAX; top];
        for (k, &id) in ids.iter().enumerate() {
            if let Some(slot) = index.get_mut(id as usize) {
                *slot = k as u32;
            }
        }
        let at = |id: u32| index.get(id as usize).copied().filter(|&k| k != u32::MAX);
        let mut extra = Vec::new();
        for &(key, spring) in &self.carried {
            let (Some(a), Some(b)) = (at((key >> 32) as u32), at(key as u32)) else {
                continue;
            };
            // The stored spring is the lower id's relative to the higher id's.
            let (lo, hi, spring) = if a < b {
                (a, b, spring)
            } else {
                (b, a, -spring)
            };
            if !self.is_listed(lo, hi) {
                extra.push(PairSlot {
                    i: lo,
                    j: hi,
                    spring,
                });
            }
        }
        extra.sort_unstable_by_key(|s| pair_key(s.i, s.j));
        self.pairs.extend_from_slice(&extra);
        let mut extra_w = Vec::new();
        for &(key, spring) in &self.carried_walls {
            let (Some(a), f) = (at((key >> 32) as u32), key as u32) else {
                continue;
            };
            if !self.wall_is_listed(a, f) {
                extra_w.push(WallSlot {
                    i: a,
                    feature: f,
                    spring,
                });
            }
        }
        extra_w.sort_unstable_by_key(|s| pair_key(s.i, s.feature));
        self.walls.extend_from_slice(&extra_w);
        self.mark_extras();
    }
}
