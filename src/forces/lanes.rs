//! The f64 lanes the SIMD kernels compute in (`Lanes`: 4 in an AVX2
//! register, `F64x4`; 8 in an AVX-512 one, `F64x8`), 3-vectors of them
//! (`V3`), and the contact law over them (`Law`), written once for both
//! widths, as RustFFT's `AvxVector` serves its routines.
//!
//! Bit-identical to `contact::contact_force`: each lane performs the same
//! IEEE operations in the same order (no fused multiply-add even though the
//! CPUs have FMA: the methods are separate multiplies and adds, and Rust
//! never contracts them; a product's operands may be swapped, and -x is
//! -1 * x, both exact), and a mask picks exactly what the scalar branch
//! would have computed. `tests/simd_kernels.rs` checks this on random
//! states.
//!
//! A value of a lanes type exists only where the CPU has its instruction
//! set (its constructors are unsafe and say so), so arithmetic on it is
//! safe. Everything is `#[inline(always)]` and reached only from the
//! kernels' `#[target_feature]` functions: compiled there, each method is
//! one instruction; compiled anywhere else it would be a call.

use crate::contact::ContactParams;
use crate::math::Real;
use std::arch::x86_64::*;

/// f64 lanes of one register, and what the kernels do with them.
///
/// # Safety (of every unsafe fn of the trait)
/// The CPU must have the type's instruction set; a pointer's contract is
/// given with its fn.
pub(super) trait Lanes: Copy {
    /// Lanes per register.
    const LANES: usize;
    /// The lanes where a comparison holds.
    type Mask: Copy;
    /// An i32 per lane: f64 word offsets for gathers.
    type Index: Copy;

    /// `v` in every lane.
    unsafe fn splat(v: f64) -> Self;
    /// +0 in every lane.
    unsafe fn zero() -> Self;
    /// `LANES` contiguous f64: words `p..p + LANES` must be readable.
    unsafe fn load(p: *const f64) -> Self;
    /// Into `LANES` contiguous f64: words `p..p + LANES` must be writable.
    unsafe fn store(self, p: *mut f64);
    /// The f64 at word offsets `idx` from `base`: readable f64s of one
    /// allocation.
    unsafe fn gather(base: *const f64, idx: Self::Index) -> Self;
    /// `LANES` contiguous u32 as word offsets: words `p..p + LANES` must be
    /// readable.
    unsafe fn load_index(p: *const u32) -> Self::Index;
    /// `idx + k` per lane.
    unsafe fn index_add(idx: Self::Index, k: i32) -> Self::Index;
    /// `idx * k` per lane (the low 32 bits).
    unsafe fn index_mul(idx: Self::Index, k: i32) -> Self::Index;

    fn add(self, b: Self) -> Self;
    fn sub(self, b: Self) -> Self;
    fn mul(self, b: Self) -> Self;
    fn div(self, b: Self) -> Self;
    fn sqrt(self) -> Self;
    /// Lanes where `self > b` (ordered: false where either is NaN).
    fn gt(self, b: Self) -> Self::Mask;
    /// `self` where `m` holds, else +0.
    fn zero_unless(self, m: Self::Mask) -> Self;
    /// `yes` where `m` holds, else `no`.
    fn select(m: Self::Mask, yes: Self, no: Self) -> Self;
    /// Does `m` hold in any lane?
    fn any(m: Self::Mask) -> bool;
}

/// The four f64 lanes of an AVX2 register; its mask is a register too
/// (all ones where a comparison holds).
#[derive(Clone, Copy)]
pub(super) struct F64x4(__m256d);

/// The methods whose intrinsics differ only in the width of the register.
macro_rules! same_shape {
    ($lanes:ident, $index:ident;
     splat $splat:ident, zero $zero:ident, load $load:ident, store $store:ident;
     index $load_index:ident, $index_add:ident, $index_mul:ident, $set1_index:ident;
     sqrt $sqrt:ident; $($op:ident $op_intrinsic:ident),*) => {
        #[inline(always)]
        unsafe fn splat(v: f64) -> Self {
            // SAFETY: the trait's contract.
            $lanes(unsafe { $splat(v) })
        }
        #[inline(always)]
        unsafe fn zero() -> Self {
            // SAFETY: the trait's contract.
            $lanes(unsafe { $zero() })
        }
        #[inline(always)]
        unsafe fn load(p: *const f64) -> Self {
            // SAFETY: the trait's contract.
            $lanes(unsafe { $load(p) })
        }
        #[inline(always)]
        unsafe fn store(self, p: *mut f64) {
            // SAFETY: the trait's contract.
            unsafe { $store(p, self.0) }
        }
        #[inline(always)]
        unsafe fn load_index(p: *const u32) -> $index {
            // SAFETY: the trait's contract.
            unsafe { $load_index(p as *const $index) }
        }
        #[inline(always)]
        unsafe fn index_add(idx: $index, k: i32) -> $index {
            // SAFETY: the trait's contract.
            unsafe { $index_add(idx, $set1_index(k)) }
        }
        #[inline(always)]
        unsafe fn index_mul(idx: $index, k: i32) -> $index {
            // SAFETY: the trait's contract.
            unsafe { $index_mul(idx, $set1_index(k)) }
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            // SAFETY: the lanes exist, so the CPU has their instructions.
            $lanes(unsafe { $sqrt(self.0) })
        }
        $(
            #[inline(always)]
            fn $op(self, b: Self) -> Self {
                // SAFETY: as in sqrt.
                $lanes(unsafe { $op_intrinsic(self.0, b.0) })
            }
        )*
    };
}

impl Lanes for F64x4 {
    const LANES: usize = 4;
    type Mask = F64x4;
    type Index = __m128i;

    same_shape! {
        F64x4, __m128i;
        splat _mm256_set1_pd, zero _mm256_setzero_pd, load _mm256_loadu_pd, store _mm256_storeu_pd;
        index _mm_loadu_si128, _mm_add_epi32, _mm_mullo_epi32, _mm_set1_epi32;
        sqrt _mm256_sqrt_pd;
        add _mm256_add_pd, sub _mm256_sub_pd, mul _mm256_mul_pd, div _mm256_div_pd
    }

    #[inline(always)]
    unsafe fn gather(base: *const f64, idx: __m128i) -> Self {
        // SAFETY: the trait's contract.
        F64x4(unsafe { _mm256_i32gather_pd::<8>(base, idx) })
    }
    #[inline(always)]
    fn gt(self, b: Self) -> F64x4 {
        // SAFETY: the lanes exist, so the CPU has their instructions.
        F64x4(unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(self.0, b.0) })
    }
    #[inline(always)]
    fn zero_unless(self, m: F64x4) -> Self {
        // SAFETY: as in gt.
        F64x4(unsafe { _mm256_and_pd(m.0, self.0) })
    }
    #[inline(always)]
    fn select(m: F64x4, yes: Self, no: Self) -> Self {
        // SAFETY: as in gt.
        F64x4(unsafe { _mm256_blendv_pd(no.0, yes.0, m.0) })
    }
    #[inline(always)]
    fn any(m: F64x4) -> bool {
        // SAFETY: as in gt.
        unsafe { _mm256_movemask_pd(m.0) != 0 }
    }
}

/// The eight f64 lanes of an AVX-512 register; its mask is a bit per lane.
#[derive(Clone, Copy)]
pub(super) struct F64x8(__m512d);

impl F64x8 {
    /// The register, for what only `super::avx512` does with it
    /// (compress stores, scatters).
    #[inline(always)]
    pub fn raw(self) -> __m512d {
        self.0
    }
}

impl Lanes for F64x8 {
    const LANES: usize = 8;
    type Mask = __mmask8;
    type Index = __m256i;

    same_shape! {
        F64x8, __m256i;
        splat _mm512_set1_pd, zero _mm512_setzero_pd, load _mm512_loadu_pd, store _mm512_storeu_pd;
        index _mm256_loadu_si256, _mm256_add_epi32, _mm256_mullo_epi32, _mm256_set1_epi32;
        sqrt _mm512_sqrt_pd;
        add _mm512_add_pd, sub _mm512_sub_pd, mul _mm512_mul_pd, div _mm512_div_pd
    }

    #[inline(always)]
    unsafe fn gather(base: *const f64, idx: __m256i) -> Self {
        // SAFETY: the trait's contract.
        F64x8(unsafe { _mm512_i32gather_pd::<8>(idx, base) })
    }
    #[inline(always)]
    fn gt(self, b: Self) -> __mmask8 {
        // SAFETY: the lanes exist, so the CPU has their instructions.
        unsafe { _mm512_cmp_pd_mask::<_CMP_GT_OQ>(self.0, b.0) }
    }
    #[inline(always)]
    fn zero_unless(self, m: __mmask8) -> Self {
        // SAFETY: as in gt.
        F64x8(unsafe { _mm512_maskz_mov_pd(m, self.0) })
    }
    #[inline(always)]
    fn select(m: __mmask8, yes: Self, no: Self) -> Self {
        // SAFETY: as in gt.
        F64x8(unsafe { _mm512_mask_blend_pd(m, no.0, yes.0) })
    }
    #[inline(always)]
    fn any(m: __mmask8) -> bool {
        m != 0
    }
}

/// A 3-vector per lane.
#[derive(Clone, Copy)]
pub(super) struct V3<L> {
    pub x: L,
    pub y: L,
    pub z: L,
}

impl<L: Lanes> V3<L> {
    #[inline(always)]
    pub fn splat(v: L) -> Self {
        V3 { x: v, y: v, z: v }
    }

    #[inline(always)]
    pub fn add(self, b: Self) -> Self {
        V3 {
            x: self.x.add(b.x),
            y: self.y.add(b.y),
            z: self.z.add(b.z),
        }
    }

    #[inline(always)]
    pub fn sub(self, b: Self) -> Self {
        V3 {
            x: self.x.sub(b.x),
            y: self.y.sub(b.y),
            z: self.z.sub(b.z),
        }
    }

    /// `s` times each component (the product in this order).
    #[inline(always)]
    pub fn scale(self, s: L) -> Self {
        V3 {
            x: s.mul(self.x),
            y: s.mul(self.y),
            z: s.mul(self.z),
        }
    }

    /// Each component over `s`.
    #[inline(always)]
    pub fn div(self, s: L) -> Self {
        V3 {
            x: self.x.div(s),
            y: self.y.div(s),
            z: self.z.div(s),
        }
    }

    /// (a.x b.x + a.y b.y) + a.z b.z, nalgebra's order for a 3-vector.
    #[inline(always)]
    pub fn dot(self, b: Self) -> L {
        self.x.mul(b.x).add(self.y.mul(b.y)).add(self.z.mul(b.z))
    }

    /// nalgebra's cross product, term for term.
    #[inline(always)]
    pub fn cross(self, b: Self) -> Self {
        V3 {
            x: self.y.mul(b.z).sub(self.z.mul(b.y)),
            y: self.z.mul(b.x).sub(self.x.mul(b.z)),
            z: self.x.mul(b.y).sub(self.y.mul(b.x)),
        }
    }

    /// `yes` where `m` holds, else `no`.
    #[inline(always)]
    pub fn select(m: L::Mask, yes: Self, no: Self) -> Self {
        V3 {
            x: L::select(m, yes.x, no.x),
            y: L::select(m, yes.y, no.y),
            z: L::select(m, yes.z, no.z),
        }
    }

    /// Rows `b..b + LANES` of three columns.
    ///
    /// # Safety
    /// The CPU must have `L`'s instruction set, and those words of each
    /// column must be readable.
    #[inline(always)]
    pub unsafe fn load(cols: [*mut f64; 3], b: usize) -> Self {
        // SAFETY: this fn's contract.
        unsafe {
            V3 {
                x: L::load(cols[0].add(b)),
                y: L::load(cols[1].add(b)),
                z: L::load(cols[2].add(b)),
            }
        }
    }

    /// Into rows `b..b + LANES` of three columns.
    ///
    /// # Safety
    /// Those words of each column must be writable.
    #[inline(always)]
    pub unsafe fn store(self, cols: [*mut f64; 3], b: usize) {
        // SAFETY: this fn's contract; the lanes exist, so the CPU has
        // their instructions.
        unsafe {
            self.x.store(cols[0].add(b));
            self.y.store(cols[1].add(b));
            self.z.store(cols[2].add(b));
        }
    }

    /// The 3-vectors at f64 word offsets `idx` (+0, +1, +2).
    ///
    /// # Safety
    /// The CPU must have `L`'s instruction set, and words `idx + 0..3` of
    /// every lane must be readable f64s of one allocation at `base`.
    #[inline(always)]
    pub unsafe fn gather(base: *const f64, idx: L::Index) -> Self {
        // SAFETY: this fn's contract.
        unsafe {
            let idy = L::index_add(idx, 1);
            let idz = L::index_add(idy, 1);
            V3 {
                x: L::gather(base, idx),
                y: L::gather(base, idy),
                z: L::gather(base, idz),
            }
        }
    }
}

/// The contact law's constants, one per lane.
#[derive(Clone, Copy)]
pub(super) struct Law<L> {
    zero: L,
    minus_one: L,
    kn: L,
    beta_n: L,
    neg_kt: L,
    kt: L,
    beta_t: L,
    mu: L,
    step: L,
    /// `ContactParams::pulls`: one branch per call, the same for every lane.
    pulls: bool,
    /// `ContactParams::hertz`, 1 / d in every lane: one branch per call.
    hertz: Option<L>,
}

impl<L: Lanes> Law<L> {
    /// # Safety
    /// The CPU must have `L`'s instruction set.
    #[inline(always)]
    pub unsafe fn new(c: &ContactParams, spring_dt: Real) -> Self {
        // SAFETY: this fn's contract.
        unsafe {
            Law {
                zero: L::zero(),
                minus_one: L::splat(-1.0),
                kn: L::splat(c.kn),
                beta_n: L::splat(c.beta_n),
                neg_kt: L::splat(-c.kt),
                kt: L::splat(c.kt),
                beta_t: L::splat(c.beta_t),
                mu: L::splat(c.mu),
                step: L::splat(spring_dt),
                pulls: c.pulls,
                hertz: c.hertz.map(|inv_d| L::splat(inv_d)),
            }
        }
    }

    /// `contact::contact_force` in lanes: unit normal `nrm` from the
    /// particle to the other body, overlap `delta`, contact-point velocity
    /// `v_rel`, stored spring `sp_old`. Returns force, n x F_t and the new
    /// spring (`sp_old` itself without friction).
    #[inline(always)]
    pub fn apply<const FRICTION: bool>(
        &self,
        nrm: V3<L>,
        delta: L,
        v_rel: V3<L>,
        sp_old: V3<L>,
    ) -> (V3<L>, V3<L>, V3<L>) {
        let Law {
            zero,
            minus_one,
            kn,
            beta_n,
            neg_kt,
            kt,
            beta_t,
            mu,
            step,
            pulls,
            hertz,
        } = *self;
        // `ContactParams::at`: Hertzian, each coefficient times
        // sqrt(delta / d), in the scalar law's order.
        let (kn, beta_n, neg_kt, kt, beta_t) = match hertz {
            None => (kn, beta_n, neg_kt, kt, beta_t),
            Some(inv_d) => {
                let h = delta.mul(inv_d).sqrt();
                (
                    kn.mul(h),
                    beta_n.mul(h),
                    neg_kt.mul(h),
                    kt.mul(h),
                    beta_t.mul(h),
                )
            }
        };
        // Normal part, never attractive (positive_part: 0 unless f > 0)
        // unless the dashpot may pull; the friction limit on the
        // compression alone, as in the scalar law.
        let vn = v_rel.dot(nrm);
        let f = kn.mul(delta).add(beta_n.mul(vn));
        let pressed = f.zero_unless(f.gt(zero));
        let fn_mag = if pulls { f } else { pressed };
        let mut force = nrm.scale(minus_one.mul(fn_mag));
        let mut torque = V3::splat(zero);
        let mut spring = sp_old;

        if FRICTION {
            let vt = v_rel.sub(nrm.scale(vn));
            // Turn the stored spring into the tangent plane, keeping its length.
            let old2 = sp_old.dot(sp_old);
            let sd = sp_old.dot(nrm);
            let turned = sp_old.sub(nrm.scale(sd));
            let new2 = turned.dot(turned);
            let k = old2.div(new2).sqrt();
            let turned = V3::select(new2.gt(zero), turned.scale(k), turned);
            let mut sp = V3::select(old2.gt(zero), turned, sp_old);
            sp = sp.add(vt.scale(step));

            let bvt = vt.scale(beta_t);
            let mut ft = sp.scale(neg_kt).sub(bvt);
            let limit = mu.mul(pressed);
            let ft2 = ft.dot(ft);
            let slip = ft2.gt(limit.mul(limit));
            if L::any(slip) {
                // Gross slip: force on the Coulomb limit, spring to match.
                let ft_slip = ft.scale(limit.div(ft2.sqrt()));
                let sp_slip = ft_slip.add(bvt).scale(minus_one).div(kt);
                ft = V3::select(slip, ft_slip, ft);
                sp = V3::select(slip, sp_slip, sp);
            }
            force = force.add(ft);
            torque = nrm.cross(ft);
            spring = sp;
        }
        (force, torque, spring)
    }
}
