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
//! The order of every addition is fixed by the list and the chunk size
//! (slots per chunk are a constant, not a share of the threads), so the sums
//! are bit-identical on any thread count and with any kernel.
//!
//! Between steps every entry is zero: `lay_out` zeroes the arrays, and the
//! per-particle sums zero each entry as they read it (`Drain`), while its
//! line is in cache. The pair kernels add onto zeros without a zeroing pass
//! of their own (which cost 4.6 % of a step as a memset of 1.56 MB).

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

/// The chunk arrays of a pair list, laid out when the list is built.
#[derive(Debug, Clone, Default)]
pub struct ChunkSums {
    /// Listed slots laid out (the extra slots after them have no chunk).
    pub listed: usize,
    /// Entries reserved per chunk (the widest chunk's particle range).
    pub width: usize,
    /// Lowest particle index of each chunk (its first slot's i).
    pub lo: Vec<u32>,
    /// Particles each chunk reaches: entries [0, len) of its array are used.
    pub len: Vec<u32>,
    /// Chunk c's array is `sums[c * width..c * width + len[c]]`; entry e is
    /// particle `lo[c] + e`.
    pub sums: Vec<PairSum>,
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
        self.lo.clear();
        self.len.clear();
        for c in pairs.chunks(CHUNK) {
            let lo = c[0].i;
            let hi = c.iter().map(|s| s.i.max(s.j)).max().unwrap_or(lo);
            debug_assert!(c.iter().all(|s| s.i >= lo && s.j > s.i));
            self.lo.push(lo);
            self.len.push(hi - lo + 1);
        }
        self.width = self.len.iter().copied().max().unwrap_or(1) as usize;
        let n = self.lo.len() * self.width;
        // Headroom, as for the lists: the next builds reuse the buffer.
        self.sums.reserve(n + n / 4 + 16);
        self.sums.clear();
        self.sums.resize(n, PairSum::default());
    }

    /// Listed slots laid out.
    pub fn slots(&self) -> usize {
        self.listed
    }

    /// Number of chunks.
    pub fn chunks(&self) -> usize {
        self.lo.len()
    }

    /// Chunk c's used entries.
    pub fn chunk(&self, c: usize) -> &[PairSum] {
        let a = c * self.width;
        &self.sums[a..a + self.len[c] as usize]
    }

    /// The arrays for the per-particle sums, which read and zero each
    /// particle's entries from parallel tasks (see `Drain`).
    pub(crate) fn drain(&mut self) -> Drain<'_> {
        Drain {
            base: self.sums.as_mut_ptr(),
            entries: self.sums.len(),
            width: self.width,
            lo: &self.lo,
            len: &self.len,
            _sums: std::marker::PhantomData,
        }
    }
}

/// The chunk arrays lent to the per-particle sums: each task takes the
/// entries of its own particles, adds them and leaves zeros. A particle's
/// entries belong to it alone, so tasks over disjoint particle ranges take
/// disjoint entries.
pub(crate) struct Drain<'a> {
    base: *mut PairSum,
    entries: usize,
    width: usize,
    lo: &'a [u32],
    len: &'a [u32],
    _sums: std::marker::PhantomData<&'a mut [PairSum]>,
}

// SAFETY: the entries are only reached through `Drain::take`, whose callers
// take disjoint ranges (see there).
unsafe impl Send for Drain<'_> {}
unsafe impl Sync for Drain<'_> {}

impl Drain<'_> {
    /// The chunks whose arrays reach particles [a, b), ascending.
    pub fn reaching(&self, a: usize, b: usize) -> impl Iterator<Item = usize> + '_ {
        // lo is non-decreasing: chunks from the first with lo >= b reach
        // nothing below b.
        let (lo, len) = (self.lo, self.len);
        let end = lo.partition_point(|&l| (l as usize) < b);
        (0..end).filter(move |&c| lo[c] as usize + len[c] as usize > a)
    }

    /// Chunk c's entries of particles [a, b) (clipped to the particles the
    /// chunk reaches), and the first particle they stand for.
    ///
    /// # Safety
    /// While the returned slice lives, no other call may take an entry of
    /// the same chunk and particle: callers on several threads take
    /// disjoint particle ranges.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn take(&self, c: usize, a: usize, b: usize) -> (&mut [PairSum], usize) {
        let lo = self.lo[c] as usize;
        let from = a.max(lo);
        let to = b.min(lo + self.len[c] as usize).max(from);
        let start = c * self.width + (from - lo);
        assert!(start + (to - from) <= self.entries, "entries of the chunk");
        // SAFETY: in bounds (asserted), and no other caller holds these
        // entries (this fn's contract).
        let entries = unsafe { std::slice::from_raw_parts_mut(self.base.add(start), to - from) };
        (entries, from)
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
pub fn add_packed(pk: &Packed, sums: &mut [PairSum], lo: u32) {
    debug_assert!(sums.iter().all(|e| *e == PairSum::default()), "zeroed sums");
    let m = pk.i.len();
    assert!(pk.j.len() == m && pk.force.iter().chain(&pk.torque).all(|c| c.len() == m));
    for k in 0..m {
        add_one(pk, k, sums, lo);
    }
}

/// Packed pair k into the sums.
#[inline(always)]
pub(super) fn add_one(pk: &Packed, k: usize, sums: &mut [PairSum], lo: u32) {
    let f = Vec3::new(pk.force[0][k], pk.force[1][k], pk.force[2][k]);
    let t = Vec3::new(pk.torque[0][k], pk.torque[1][k], pk.torque[2][k]);
    let e = &mut sums[(pk.i[k] - lo) as usize];
    e.force += f;
    e.torque_dir += t;
    let e = &mut sums[(pk.j[k] - lo) as usize];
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
