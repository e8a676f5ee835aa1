//! Per-chunk pair sums: each chunk of listed pair slots adds its touching
//! pairs' forces into a small array of its own, indexed by particle; the
//! per-particle sums then add those arrays in chunk order.
//!
//! Why: summing slot by slot (each particle reading its own slots and the
//! slots where it is the partner, through an index list) cost 30 % of a
//! step, in the loop exits the CPU mispredicts (the counts vary from
//! particle to particle) and in the scattered reads of the partners' slots.
//! A chunk's slots are sorted by their first particle, and the list order
//! follows the cell grid, so a chunk's pairs reach only a few hundred
//! particles: the chunk's array stays in cache while it is written, and the
//! final sums are a few contiguous passes.
//!
//! A chunk's partners lie in two runs of indices: its own particles with
//! their neighbours in the same layer of cells, and the neighbours one
//! layer of cells up, a layer's worth of particles further on (the cells
//! are z-major). Each chunk's array covers those two windows and not the
//! gap between them, which grows with the bed's cross-section: one window
//! from the lowest to the highest particle took 414 MB at 1.2e5 spheres and
//! would have taken gigabytes at 1e6. The arrays lie end to end, each as
//! long as its windows.
//!
//! The order of every addition is fixed by the list and the chunk size
//! (slots per chunk are a constant, not a share of the threads), so the sums
//! are bit-identical on any thread count and with any kernel. The windows
//! only leave out entries no pair reaches (zeros, whose addition changes no
//! sum), so they give the same bits as one window would.
//!
//! Between steps every entry is zero: `lay_out` zeroes the arrays, and the
//! per-particle sums zero each entry as they read it (`Drain`), while its
//! line is in cache. The pair kernels add onto zeros without a zeroing pass
//! of their own (which cost 4.6 % of a step as a memset of 1.56 MB).

use super::sums::SUM_CHUNK;
use super::SlotForce;
use super::CHUNK;
use crate::math::Vec3;
use crate::neighbor::PairSlot;
use std::mem::MaybeUninit;

/// One particle's share of a chunk's pairs: the sum of its forces and of
/// its n x F_t terms. 64 bytes, one cache line.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C, align(64))]
pub struct PairSum {
    pub force: Vec3,
    pub torque_dir: Vec3,
    /// Zero: the 8-lane kernel adds whole rows.
    pub pad: [f64; 2],
}

/// The particles a chunk's array stands for: the near window [lo, split)
/// at entries from 0, then the far window [far, far_end).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Reach {
    pub lo: u32,
    pub split: u32,
    pub far: u32,
    pub far_end: u32,
}

impl Reach {
    /// One window, [lo, end).
    pub fn one(lo: u32, end: u32) -> Reach {
        Reach {
            lo,
            split: end,
            far: end,
            far_end: end,
        }
    }

    /// Entries of the near window.
    pub fn near_len(&self) -> usize {
        (self.split - self.lo) as usize
    }

    /// Entries of the array.
    pub fn entries(&self) -> usize {
        self.near_len() + (self.far_end - self.far) as usize
    }

    /// The entry of particle `p`, one of the chunk's (a particle outside
    /// both windows maps outside the array or into the near window's).
    #[inline(always)]
    pub fn entry(&self, p: u32) -> usize {
        // No branch to mispredict: near and far partners interleave.
        let shift = if p < self.split {
            self.lo
        } else {
            self.far.wrapping_sub(self.split - self.lo)
        };
        p.wrapping_sub(shift) as usize
    }

    /// The particle of entry `e`.
    pub fn particle(&self, e: usize) -> u32 {
        let near = self.near_len();
        if e < near {
            self.lo + e as u32
        } else {
            self.far + (e - near) as u32
        }
    }

    /// The windows, as (first particle, first entry, count).
    fn windows(&self) -> [(u32, usize, usize); 2] {
        let near = self.near_len();
        [
            (self.lo, 0, near),
            (self.far, near, (self.far_end - self.far) as usize),
        ]
    }
}

/// A gap in a chunk's partners narrower than this many particles (4 kB of
/// entries) is kept in its array rather than split into two windows.
const MIN_GAP: u32 = 64;

/// The two windows of one chunk of listed slots (sorted by i, j > i):
/// the near one from its first particle past its last i by as many again
/// (its neighbours in the same layer of cells), the far one for the
/// partners beyond.
fn reach_of(c: &[PairSlot]) -> Reach {
    let lo = c[0].i;
    let last = c[c.len() - 1].i;
    let reach = last.saturating_add((last - lo).max(MIN_GAP));
    let (mut near_hi, mut far, mut far_hi) = (last, u32::MAX, 0);
    for s in c {
        if s.j <= reach {
            near_hi = near_hi.max(s.j);
        } else {
            far = far.min(s.j);
            far_hi = far_hi.max(s.j);
        }
    }
    if far == u32::MAX || far - near_hi <= MIN_GAP {
        return Reach::one(lo, near_hi.max(far_hi) + 1);
    }
    Reach {
        lo,
        split: near_hi + 1,
        far,
        far_end: far_hi + 1,
    }
}

/// The chunk arrays of a pair list, laid out when the list is built.
#[derive(Debug, Clone, Default)]
pub struct ChunkSums {
    /// Listed slots laid out (the extra slots after them have no chunk).
    pub listed: usize,
    /// The particles of each chunk's array.
    pub reach: Vec<Reach>,
    /// Chunk c's array is `sums[start[c]..start[c + 1]]`.
    pub start: Vec<usize>,
    /// The arrays, end to end.
    pub sums: Vec<PairSum>,
    /// The chunks reaching each block of `SUM_CHUNK` particles (a task of
    /// the per-particle sums), ascending: block b's are
    /// `block_chunks[block_start[b]..block_start[b + 1]]`.
    block_start: Vec<u32>,
    block_chunks: Vec<u32>,
    /// The fill's cursor per block (kept: a rebuild allocates nothing).
    block_cursor: Vec<u32>,
}

impl ChunkSums {
    /// The layout for the listed `pairs` (grouped by i): chunk c holds slots
    /// [c CHUNK, (c + 1) CHUNK).
    pub fn for_pairs(pairs: &[PairSlot]) -> ChunkSums {
        let mut s = ChunkSums::default();
        s.lay_out(pairs);
        s
    }

    /// Lay the arrays out for `pairs`, reusing the buffers.
    pub fn lay_out(&mut self, pairs: &[PairSlot]) {
        self.listed = pairs.len();
        // Headroom throughout, as for the lists: the next builds reuse the
        // buffers.
        let chunks = pairs.len().div_ceil(CHUNK);
        self.reach.clear();
        self.reach.reserve(chunks + chunks / 4 + 4);
        self.start.clear();
        self.start.reserve(chunks + chunks / 4 + 5);
        self.start.push(0);
        let mut n = 0;
        for c in pairs.chunks(CHUNK) {
            debug_assert!(c.windows(2).all(|w| w[0].i <= w[1].i) && c.iter().all(|s| s.j > s.i));
            let r = reach_of(c);
            n += r.entries();
            self.start.push(n);
            self.reach.push(r);
        }
        self.sums.reserve(n + n / 4 + 16);
        self.sums.clear();
        self.sums.resize(n, PairSum::default());
        self.index_blocks();
    }

    /// The chunks of each block of particles, in chunk order (a count,
    /// then a fill).
    fn index_blocks(&mut self) {
        let ends = self.reach.iter().map(|r| r.far_end.max(r.split));
        let blocks = ends.max().unwrap_or(0).div_ceil(SUM_CHUNK as u32) as usize;
        // The blocks each window overlaps; a block both reach counts once
        // (the far window starts at or after the near one's last block).
        let blocks_of = |r: &Reach| {
            let b = SUM_CHUNK as u32;
            let near = r.lo / b..r.split.div_ceil(b);
            let far = (r.far / b).max(near.end)..r.far_end.div_ceil(b);
            near.chain(if r.far_end > r.far { far } else { 0..0 })
        };
        self.block_start.clear();
        self.block_start.reserve(blocks + blocks / 4 + 2);
        self.block_start.resize(blocks + 1, 0);
        for r in &self.reach {
            for b in blocks_of(r) {
                self.block_start[b as usize + 1] += 1;
            }
        }
        for b in 0..blocks {
            self.block_start[b + 1] += self.block_start[b];
        }
        let incidences = self.block_start[blocks] as usize;
        self.block_chunks.clear();
        self.block_chunks.reserve(incidences + incidences / 4 + 16);
        self.block_chunks.resize(incidences, 0);
        self.block_cursor.clear();
        self.block_cursor.extend_from_slice(&self.block_start);
        for (c, r) in self.reach.iter().enumerate() {
            for b in blocks_of(r) {
                let k = &mut self.block_cursor[b as usize];
                self.block_chunks[*k as usize] = c as u32;
                *k += 1;
            }
        }
    }

    /// Listed slots laid out.
    pub fn slots(&self) -> usize {
        self.listed
    }

    /// Number of chunks.
    pub fn chunks(&self) -> usize {
        self.reach.len()
    }

    /// Chunk c's entries (particle `reach[c].particle(e)` at entry e).
    pub fn chunk(&self, c: usize) -> &[PairSum] {
        &self.sums[self.start[c]..self.start[c + 1]]
    }

    /// Each chunk's array with its reach, in chunk order.
    pub fn arrays_mut(&mut self) -> impl Iterator<Item = (&mut [PairSum], Reach)> + '_ {
        let mut rest = self.sums.as_mut_slice();
        self.start.windows(2).zip(&self.reach).map(move |(w, &r)| {
            let (a, tail) = std::mem::take(&mut rest).split_at_mut(w[1] - w[0]);
            rest = tail;
            (a, r)
        })
    }

    /// The arrays lent to the pair tasks, chunk c to task c.
    pub(crate) fn lend(&mut self) -> Arrays<'_> {
        Arrays::of(&mut self.sums, &self.start, &self.reach)
    }

    /// The arrays for the per-particle sums, which read and zero each
    /// particle's entries from parallel tasks (see `Drain`).
    pub(crate) fn drain(&mut self) -> Drain<'_> {
        Drain {
            arrays: Arrays::of(&mut self.sums, &self.start, &self.reach),
            block_start: &self.block_start,
            block_chunks: &self.block_chunks,
        }
    }
}

/// The chunk arrays lent to a phase's tasks: each takes the entries of its
/// own chunk (the pair tasks) or of its own particles (the sums, through
/// `Drain`).
pub(crate) struct Arrays<'a> {
    base: *mut PairSum,
    entries: usize,
    start: &'a [usize],
    reach: &'a [Reach],
    _sums: std::marker::PhantomData<&'a mut [PairSum]>,
}

// SAFETY: the entries are only reached through `Arrays::get` and
// `Drain::take`, whose callers take disjoint entries (see there).
unsafe impl Send for Arrays<'_> {}
unsafe impl Sync for Arrays<'_> {}

impl<'a> Arrays<'a> {
    fn of(sums: &'a mut [PairSum], start: &'a [usize], reach: &'a [Reach]) -> Self {
        Arrays {
            base: sums.as_mut_ptr(),
            entries: sums.len(),
            start,
            reach,
            _sums: std::marker::PhantomData,
        }
    }

    /// Chunk c's array and reach.
    ///
    /// # Safety
    /// While the returned slice lives, no other call may take an entry of
    /// chunk c: callers are the tasks of one phase, each with its own c.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn get(&self, c: usize) -> (&mut [PairSum], Reach) {
        let (a, b) = (self.start[c], self.start[c + 1]);
        assert!(a <= b && b <= self.entries, "entries of chunk {c}");
        // SAFETY: in bounds (asserted), and no other caller holds these
        // entries (this fn's contract).
        let s = unsafe { std::slice::from_raw_parts_mut(self.base.add(a), b - a) };
        (s, self.reach[c])
    }
}

/// The chunk arrays lent to the per-particle sums: each task takes the
/// entries of its own particles, adds them and leaves zeros. A particle's
/// entries belong to it alone, so tasks over disjoint particle ranges take
/// disjoint entries.
pub(crate) struct Drain<'a> {
    arrays: Arrays<'a>,
    block_start: &'a [u32],
    block_chunks: &'a [u32],
}

impl Drain<'_> {
    /// The chunks whose arrays reach particles [a, b), ascending: [a, b)
    /// is one block of `SUM_CHUNK` particles (one task of the sums).
    pub fn reaching(&self, a: usize, b: usize) -> impl Iterator<Item = usize> + '_ {
        assert!(
            a.is_multiple_of(SUM_CHUNK) && b <= a + SUM_CHUNK,
            "particles [{a}, {b}): one block of the sums"
        );
        let k = a / SUM_CHUNK;
        let found = match self.block_start.get(k..k + 2) {
            Some(&[s, e]) => &self.block_chunks[s as usize..e as usize],
            _ => &[],
        };
        found.iter().map(|&c| c as usize)
    }

    /// Chunk c's entries of particles [a, b), window by window (clipped to
    /// the particles of each, maybe empty), with the first particle each
    /// stands for.
    ///
    /// # Safety
    /// While the returned slices live, no other call may take an entry of
    /// the same chunk and particle: callers on several threads take
    /// disjoint particle ranges.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn take(&self, c: usize, a: usize, b: usize) -> [(&mut [PairSum], usize); 2] {
        let at = self.arrays.start[c];
        let r = self.arrays.reach[c];
        r.windows().map(|(p, e, len)| {
            let p = p as usize;
            let (from, to) = (a.max(p), b.min(p + len));
            let (from, to, first) = if from < to {
                (from, to, at + e + (from - p))
            } else {
                (a, a, at)
            };
            assert!(
                first + (to - from) <= self.arrays.start[c + 1],
                "entries of the chunk"
            );
            // SAFETY: in bounds (asserted: within chunk c's array), and no
            // other caller holds these entries (this fn's contract).
            let s =
                unsafe { std::slice::from_raw_parts_mut(self.arrays.base.add(first), to - from) };
            (s, from)
        })
    }
}

/// The touching pairs of one chunk, in slot order, as the kernels pack
/// them: the two particles, and what the contact law gave (the force on i
/// and n x F_t), one column per component.
pub struct Packed<'a> {
    pub i: &'a [u32],
    pub j: &'a [u32],
    pub force: [&'a [f64]; 3],
    pub torque: [&'a [f64]; 3],
}

/// Sum one chunk's touching pairs into its array (all zeros: see the
/// module notes), pair by pair in slot order: i gets the force and
/// n x F_t, j minus the force and plus n x F_t. Every kernel packs the same pairs with the same forces and
/// adds them in this order (the AVX-512 one a row of 8 lanes per particle,
/// the same additions): the same bits.
pub fn add_packed(pk: &Packed, sums: &mut [PairSum], reach: Reach) {
    debug_assert!(sums.iter().all(|e| *e == PairSum::default()), "zeroed sums");
    let m = pk.i.len();
    assert!(pk.j.len() == m && pk.force.iter().chain(&pk.torque).all(|c| c.len() == m));
    for k in 0..m {
        add_one(pk, k, sums, reach);
    }
}

/// Packed pair k into the sums.
#[inline(always)]
pub(super) fn add_one(pk: &Packed, k: usize, sums: &mut [PairSum], reach: Reach) {
    let f = Vec3::new(pk.force[0][k], pk.force[1][k], pk.force[2][k]);
    let t = Vec3::new(pk.torque[0][k], pk.torque[1][k], pk.torque[2][k]);
    let e = &mut sums[reach.entry(pk.i[k])];
    e.force += f;
    e.torque_dir += t;
    let e = &mut sums[reach.entry(pk.j[k])];
    e.force -= f;
    e.torque_dir += t;
}

/// A chunk's touching pairs packed one at a time (the scalar kernel's
/// packing; the AVX-512 kernel packs 8 at a time into its own buffers).
pub struct PackBuf {
    i: [MaybeUninit<u32>; CHUNK],
    j: [MaybeUninit<u32>; CHUNK],
    cols: [[MaybeUninit<f64>; CHUNK]; 6],
    len: usize,
}

impl PackBuf {
    pub fn new() -> PackBuf {
        // Uninitialised: only the pushed prefix is ever read.
        PackBuf {
            i: [const { MaybeUninit::uninit() }; CHUNK],
            j: [const { MaybeUninit::uninit() }; CHUNK],
            cols: [const { [const { MaybeUninit::uninit() }; CHUNK] }; 6],
            len: 0,
        }
    }

    // Called once per touching pair from the scalar kernel's loop: a call
    // there costs more than the push.
    #[inline(always)]
    pub fn push(&mut self, i: u32, j: u32, f: &SlotForce) {
        let k = self.len;
        assert!(k < CHUNK, "at most one chunk of pairs");
        self.i[k].write(i);
        self.j[k].write(j);
        for (c, v) in self
            .cols
            .iter_mut()
            .zip(f.force.iter().chain(f.torque_dir.iter()))
        {
            c[k].write(*v);
        }
        self.len += 1;
    }

    pub fn view(&self) -> Packed<'_> {
        let n = self.len;
        // SAFETY (both closures): entries [0, len) were written by `push`.
        let col = |c: &[MaybeUninit<f64>; CHUNK]| unsafe {
            std::slice::from_raw_parts(c.as_ptr() as *const f64, n)
        };
        let ints = |c: &[MaybeUninit<u32>; CHUNK]| unsafe {
            std::slice::from_raw_parts(c.as_ptr() as *const u32, n)
        };
        Packed {
            i: ints(&self.i),
            j: ints(&self.j),
            force: [col(&self.cols[0]), col(&self.cols[1]), col(&self.cols[2])],
            torque: [col(&self.cols[3]), col(&self.cols[4]), col(&self.cols[5])],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A half list as a z-major cell grid gives one: each particle's
    /// partners just above it (its layer) and a layer of `layer` particles
    /// on, sorted by i; `stray` adds one partner of particle 0 far away.
    fn layered(n: u32, layer: u32, stray: Option<u32>) -> Vec<PairSlot> {
        let mut pairs = Vec::new();
        for i in 0..n {
            let mut js = vec![i + 1, i + 3];
            js.extend([layer - 1, layer, layer + 2].map(|d| i + d));
            if i == 0 {
                js.extend(stray);
            }
            for j in js.into_iter().filter(|&j| j < n) {
                pairs.push(PairSlot {
                    i,
                    j,
                    spring: Vec3::zeros(),
                });
            }
        }
        pairs
    }

    /// Every pair's force into its chunk's array (i gets +F, j -F), then
    /// the drain block by block: each particle's sum, with every entry
    /// left zero.
    fn sums_through_the_arrays(s: &mut ChunkSums, pairs: &[PairSlot], n: usize) -> Vec<f64> {
        let force = |p: &PairSlot| force_of(p);
        for ((acc, reach), c) in s.arrays_mut().zip(pairs.chunks(CHUNK)) {
            for p in c {
                acc[reach.entry(p.i)].force.x += force(p);
                acc[reach.entry(p.j)].force.x -= force(p);
            }
        }
        let mut got = vec![0.0; n];
        let d = s.drain();
        for a in (0..n).step_by(SUM_CHUNK) {
            let b = (a + SUM_CHUNK).min(n);
            for c in d.reaching(a, b) {
                // SAFETY: one caller.
                for (acc, from) in unsafe { d.take(c, a, b) } {
                    for (k, e) in acc.iter_mut().enumerate() {
                        got[from + k] += e.force.x;
                        *e = PairSum::default();
                    }
                }
            }
        }
        assert!(s.sums.iter().all(|e| *e == PairSum::default()), "drained");
        got
    }

    /// Whole numbers: every order of the additions gives the same sums.
    fn force_of(p: &PairSlot) -> f64 {
        (p.i % 7) as f64 + 8.0 * (p.j % 5) as f64
    }

    fn direct_sums(pairs: &[PairSlot], n: usize) -> Vec<f64> {
        let mut want = vec![0.0; n];
        for c in pairs.chunks(CHUNK) {
            for p in c {
                let f = force_of(p);
                want[p.i as usize] += f;
                want[p.j as usize] -= f;
            }
        }
        want
    }

    #[test]
    fn a_chunk_covers_its_layer_and_the_next_not_the_gap() {
        let (n, layer) = (60_000, 20_000);
        let pairs = layered(n, layer, None);
        let mut s = ChunkSums::for_pairs(&pairs);
        // 2048 slots span about 410 particles (1024 above 40000, without
        // the far partners): two windows of about that, against one of
        // 20000 across the gap.
        for (c, r) in s.reach.iter().enumerate() {
            let slots = &pairs[c * CHUNK..((c + 1) * CHUNK).min(pairs.len())];
            let span = (slots[slots.len() - 1].i - slots[0].i + 1) as usize;
            assert!(r.entries() <= 2 * span + 8, "chunk {c}: {r:?}");
            for p in slots {
                for q in [p.i, p.j] {
                    assert!(r.entry(q) < r.entries() && r.particle(r.entry(q)) == q);
                }
            }
        }
        let two = s.reach.iter().filter(|r| r.far > r.split).count();
        assert!(two > s.chunks() / 2, "{two} of {} split", s.chunks());
        assert!(s.sums.len() < 1100 * s.chunks());
        // The per-particle sums are those of the pairs, chunk by chunk.
        let got = sums_through_the_arrays(&mut s, &pairs, n as usize);
        let want = direct_sums(&pairs, n as usize);
        assert_eq!(
            got.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            want.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }

    #[test]
    fn a_stray_partner_stretches_its_window_and_is_still_summed() {
        let (n, layer) = (9_000, 3_000);
        let pairs = layered(n, layer, Some(n - 1));
        let mut s = ChunkSums::for_pairs(&pairs);
        let r = s.reach[0];
        assert_eq!(r.far_end, n, "{r:?}");
        assert_eq!(r.particle(r.entry(n - 1)), n - 1);
        let got = sums_through_the_arrays(&mut s, &pairs, n as usize);
        assert_eq!(got, direct_sums(&pairs, n as usize));
    }

    #[test]
    fn a_narrow_gap_stays_in_one_window() {
        // Layers of 300: the chunk's own span and the next layer overlap.
        let (n, layer) = (3_000, 300);
        let pairs = layered(n, layer, None);
        let mut s = ChunkSums::for_pairs(&pairs);
        assert!(s
            .reach
            .iter()
            .all(|r| r.far == r.split && r.far == r.far_end));
        let got = sums_through_the_arrays(&mut s, &pairs, n as usize);
        assert_eq!(got, direct_sums(&pairs, n as usize));
    }
}
