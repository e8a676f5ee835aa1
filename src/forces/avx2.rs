//! The pair and wall kernels with the contact law over 4 packed contacts
//! at once in AVX2 registers: for the CPUs without AVX-512 (AMD before
//! Zen 4, most desktop Intel parts), where the scalar loop spent 65 % of a
//! step in the pair kernel (perf, paper bed at 6000/min, 1 thread).
//!
//! Bit-identical to [`super::kernel::pair_slot`] and
//! [`super::kernel::wall_slot`], like the AVX-512 kernels: each lane
//! performs the same IEEE operations in the same order (no fused
//! multiply-add even though the CPU has FMA: the intrinsics below are
//! separate multiplies and adds, and Rust never contracts them), and a
//! blend picks exactly what the scalar branch would have computed.
//! `tests/simd_kernels.rs` checks this on random states.
//!
//! Unlike the AVX-512 kernels, pass 1 (the distance of every slot, or the
//! wall geometry) is scalar: AVX2 has no compress store, so the touching
//! slots are packed branch-free, every slot written at the packed end and
//! the end moved by one where it touches (the "touching or not" branch is
//! what the CPU cannot predict). The results go back to the slots with
//! scalar stores (no scatter in AVX2).

use super::chunk_sums::{add_packed, Packed, PairSum, Reach};
use super::kernel::{pair_slot, wall_slot};
use super::{ForceInputs, SlotForce, CHUNK};
use crate::contact::ContactParams;
use crate::math::{Real, Vec3};
use crate::neighbor::{PairSlot, WallSlot};
use crate::particles::Particles;
use crate::scene::Scene;
use std::arch::x86_64::*;
use std::mem::MaybeUninit;

/// Contacts per register: the f64 lanes of one AVX2 register.
const LANES: usize = 4;

/// A 3-vector per lane.
#[derive(Clone, Copy)]
struct V3 {
    x: __m256d,
    y: __m256d,
    z: __m256d,
}

#[inline]
#[target_feature(enable = "avx2")]
fn add(a: V3, b: V3) -> V3 {
    V3 {
        x: _mm256_add_pd(a.x, b.x),
        y: _mm256_add_pd(a.y, b.y),
        z: _mm256_add_pd(a.z, b.z),
    }
}

#[inline]
#[target_feature(enable = "avx2")]
fn sub(a: V3, b: V3) -> V3 {
    V3 {
        x: _mm256_sub_pd(a.x, b.x),
        y: _mm256_sub_pd(a.y, b.y),
        z: _mm256_sub_pd(a.z, b.z),
    }
}

#[inline]
#[target_feature(enable = "avx2")]
fn scale(s: __m256d, a: V3) -> V3 {
    V3 {
        x: _mm256_mul_pd(s, a.x),
        y: _mm256_mul_pd(s, a.y),
        z: _mm256_mul_pd(s, a.z),
    }
}

/// (a.x b.x + a.y b.y) + a.z b.z, nalgebra's order for a 3-vector.
#[inline]
#[target_feature(enable = "avx2")]
fn dot(a: V3, b: V3) -> __m256d {
    _mm256_add_pd(
        _mm256_add_pd(_mm256_mul_pd(a.x, b.x), _mm256_mul_pd(a.y, b.y)),
        _mm256_mul_pd(a.z, b.z),
    )
}

#[inline]
#[target_feature(enable = "avx2")]
fn cross(a: V3, b: V3) -> V3 {
    V3 {
        x: _mm256_sub_pd(_mm256_mul_pd(a.y, b.z), _mm256_mul_pd(a.z, b.y)),
        y: _mm256_sub_pd(_mm256_mul_pd(a.z, b.x), _mm256_mul_pd(a.x, b.z)),
        z: _mm256_sub_pd(_mm256_mul_pd(a.x, b.y), _mm256_mul_pd(a.y, b.x)),
    }
}

/// `yes` in the lanes where `m` is all ones, else `no`.
#[inline]
#[target_feature(enable = "avx2")]
fn select(m: __m256d, yes: V3, no: V3) -> V3 {
    V3 {
        x: _mm256_blendv_pd(no.x, yes.x, m),
        y: _mm256_blendv_pd(no.y, yes.y, m),
        z: _mm256_blendv_pd(no.z, yes.z, m),
    }
}

/// Lanes where a > b (ordered: false where either is NaN).
#[inline]
#[target_feature(enable = "avx2")]
fn gt(a: __m256d, b: __m256d) -> __m256d {
    _mm256_cmp_pd::<_CMP_GT_OQ>(a, b)
}

/// Four contiguous f64 of a packed column.
///
/// # Safety
/// Words `b..b + 4` of `col` must be readable.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn load(col: *const f64, b: usize) -> __m256d {
    // SAFETY: this fn's contract.
    unsafe { _mm256_loadu_pd(col.add(b)) }
}

/// Rows `b..b + 4` of three packed columns as a 3-vector per lane.
///
/// # Safety
/// Words `b..b + 4` of each column must be readable.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn load3(cols: [*mut f64; 3], b: usize) -> V3 {
    // SAFETY: this fn's contract.
    unsafe {
        V3 {
            x: load(cols[0], b),
            y: load(cols[1], b),
            z: load(cols[2], b),
        }
    }
}

/// Row `b` of three packed columns.
///
/// # Safety
/// Word `b` of each column must be readable.
#[inline]
unsafe fn row3(cols: [*mut f64; 3], b: usize) -> Vec3 {
    // SAFETY: this fn's contract.
    unsafe { Vec3::new(*cols[0].add(b), *cols[1].add(b), *cols[2].add(b)) }
}

/// The 3-vectors of 4 particles (f64 word offsets 3 i, from `idx`).
///
/// # Safety
/// Words `idx + 0..3` of every lane must be readable f64s of one
/// allocation at `base`.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn gather(base: *const f64, idx: __m128i) -> V3 {
    let one = _mm_set1_epi32(1);
    let idy = _mm_add_epi32(idx, one);
    let idz = _mm_add_epi32(idy, one);
    // SAFETY: this fn's contract.
    unsafe {
        V3 {
            x: _mm256_i32gather_pd::<8>(base, idx),
            y: _mm256_i32gather_pd::<8>(base, idy),
            z: _mm256_i32gather_pd::<8>(base, idz),
        }
    }
}

/// The three components of `v` into columns `cols` at rows `b..b + 4`.
///
/// # Safety
/// Words `b..b + 4` of each column must be writable.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn store(cols: [*mut f64; 3], b: usize, v: V3) {
    // SAFETY: this fn's contract.
    unsafe {
        _mm256_storeu_pd(cols[0].add(b), v.x);
        _mm256_storeu_pd(cols[1].add(b), v.y);
        _mm256_storeu_pd(cols[2].add(b), v.z);
    }
}

/// The contact law's constants, one per lane.
#[derive(Clone, Copy)]
struct Law {
    zero: __m256d,
    minus_one: __m256d,
    kn: __m256d,
    beta_n: __m256d,
    neg_kt: __m256d,
    kt: __m256d,
    beta_t: __m256d,
    mu: __m256d,
    step: __m256d,
}

impl Law {
    #[inline]
    #[target_feature(enable = "avx2")]
    fn new(c: &ContactParams, spring_dt: Real) -> Law {
        Law {
            zero: _mm256_setzero_pd(),
            minus_one: _mm256_set1_pd(-1.0),
            kn: _mm256_set1_pd(c.kn),
            beta_n: _mm256_set1_pd(c.beta_n),
            neg_kt: _mm256_set1_pd(-c.kt),
            kt: _mm256_set1_pd(c.kt),
            beta_t: _mm256_set1_pd(c.beta_t),
            mu: _mm256_set1_pd(c.mu),
            step: _mm256_set1_pd(spring_dt),
        }
    }

    /// `contact::contact_force` in lanes, as the AVX-512 `Law::apply`:
    /// unit normal `nrm` from the particle to the other body, overlap
    /// `delta`, contact-point velocity `v_rel`, stored spring `sp_old`.
    /// Returns force, n x F_t and the new spring (`sp_old` itself without
    /// friction).
    #[inline]
    #[target_feature(enable = "avx2")]
    fn apply<const FRICTION: bool>(
        &self,
        nrm: V3,
        delta: __m256d,
        v_rel: V3,
        sp_old: V3,
    ) -> (V3, V3, V3) {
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
        } = *self;
        // Normal part, never attractive (positive_part: 0 unless f > 0).
        let vn = dot(v_rel, nrm);
        let f = _mm256_add_pd(_mm256_mul_pd(kn, delta), _mm256_mul_pd(beta_n, vn));
        let fn_mag = _mm256_and_pd(gt(f, zero), f);
        let mut force = scale(_mm256_mul_pd(minus_one, fn_mag), nrm);
        let mut torque = V3 {
            x: zero,
            y: zero,
            z: zero,
        };
        let mut spring = sp_old;

        if FRICTION {
            let vt = sub(v_rel, scale(vn, nrm));
            // Turn the stored spring into the tangent plane, keeping its length.
            let old2 = dot(sp_old, sp_old);
            let sd = dot(sp_old, nrm);
            let turned = sub(sp_old, scale(sd, nrm));
            let new2 = dot(turned, turned);
            let k = _mm256_sqrt_pd(_mm256_div_pd(old2, new2));
            let turned = select(gt(new2, zero), scale(k, turned), turned);
            let mut sp = select(gt(old2, zero), turned, sp_old);
            sp = add(sp, scale(step, vt));

            let bvt = scale(beta_t, vt);
            let mut ft = sub(scale(neg_kt, sp), bvt);
            let limit = _mm256_mul_pd(mu, fn_mag);
            let ft2 = dot(ft, ft);
            let slip = gt(ft2, _mm256_mul_pd(limit, limit));
            if _mm256_movemask_pd(slip) != 0 {
                // Gross slip: force on the Coulomb limit, spring to match.
                let ft_slip = scale(_mm256_div_pd(limit, _mm256_sqrt_pd(ft2)), ft);
                let b = scale(minus_one, add(ft_slip, bvt));
                let sp_slip = V3 {
                    x: _mm256_div_pd(b.x, kt),
                    y: _mm256_div_pd(b.y, kt),
                    z: _mm256_div_pd(b.z, kt),
                };
                ft = select(slip, ft_slip, ft);
                sp = select(slip, sp_slip, sp);
            }
            force = add(force, ft);
            torque = cross(nrm, ft);
            spring = sp;
        }
        (force, torque, spring)
    }
}

/// Columns of one chunk's packed contacts, on the stack, uninitialised:
/// only the packed prefix [0, count) is ever read (zeroing them would
/// cost a pass of its own).
struct Columns {
    ints: [[MaybeUninit<u32>; CHUNK]; 3],
    reals: [[MaybeUninit<f64>; CHUNK]; 9],
}

impl Columns {
    fn new() -> Columns {
        Columns {
            ints: [const { [const { MaybeUninit::uninit() }; CHUNK] }; 3],
            reals: [const { [const { MaybeUninit::uninit() }; CHUNK] }; 9],
        }
    }

    fn int(&mut self, c: usize) -> *mut u32 {
        self.ints[c].as_mut_ptr() as *mut u32
    }

    /// Three f64 columns from column `first` on.
    fn vec(&mut self, first: usize) -> [*mut f64; 3] {
        assert!(first + 3 <= 9);
        let base = self.reals.as_mut_ptr() as *mut MaybeUninit<f64>;
        // SAFETY: columns first..first + 3 of the 9, CHUNK entries each.
        unsafe { [0, 1, 2].map(|c| base.add((first + c) * CHUNK) as *mut f64) }
    }
}

/// One chunk of pair slots in two passes: the distance of every slot,
/// closing all of them and packing the touching ones; then the contact
/// law over the packed pairs, 4 at a time, and the new springs, the forces
/// (when `record`) and the chunk's sums (when given) from the packed
/// results.
///
/// # Safety
/// The CPU must have AVX2, and `slots.len() <= CHUNK`.
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
pub unsafe fn chunk<const FRICTION: bool>(
    slots: &mut [PairSlot],
    out: &mut [SlotForce],
    record: bool,
    sums: Option<&mut (&mut [PairSum], Reach)>,
    p: &Particles,
    c: &ContactParams,
    r: Real,
    spring_dt: Real,
) {
    assert!(slots.len() <= CHUNK && slots.len() == out.len());
    let n = p.pos.len();
    assert!(p.vel.len() == n && p.omega.len() == n && 3 * n < i32::MAX as usize);
    let mut cols = Columns::new();
    let (packed, pi, pj) = (cols.int(0), cols.int(1), cols.int(2));
    // Separations, then forces, of the packed pairs.
    let sep = cols.vec(0);
    // Stored springs, then the new ones.
    let old = cols.vec(3);
    // n x F_t.
    let tq = cols.vec(6);
    let touch2 = 4.0 * r * r;

    // Pass 1: distances; every slot closed, the touching ones packed.
    let mut count = 0usize;
    for (k, s) in slots.iter_mut().enumerate() {
        let (i, j) = (s.i as usize, s.j as usize);
        let d = p.pos[j] - p.pos[i];
        // Open as in the scalar test (a NaN "touches").
        let open = d.norm_squared() >= touch2;
        // SAFETY: count <= k < slots.len() <= CHUNK: within the columns.
        unsafe {
            *packed.add(count) = k as u32;
            *pi.add(count) = s.i;
            *pj.add(count) = s.j;
            for (col, v) in sep
                .iter()
                .chain(&old)
                .zip([d.x, d.y, d.z, s.spring.x, s.spring.y, s.spring.z])
            {
                *col.add(count) = v;
            }
        }
        count += (!open) as usize;
        s.spring = crate::math::ZERO;
    }
    if record {
        out.fill(SlotForce::default());
    }

    // Pass 2: the contact law, 4 packed pairs at a time.
    let law = Law::new(c, spring_dt);
    let rr = _mm256_set1_pd(r);
    let two_r = _mm256_set1_pd(2.0 * r);
    let unit = _mm256_set1_pd(1.0);
    let three = _mm_set1_epi32(3);
    let vel = p.vel.as_ptr() as *const f64;
    let omega = p.omega.as_ptr() as *const f64;
    let full = count / LANES * LANES;
    // SAFETY: rows [b, b + 4) are in the packed prefix; the packed
    // particles are slot members, so i, j < n (indexed in pass 1), and
    // 3 i + 2 < 3 n fits an i32 (asserted).
    unsafe {
        for b in (0..full).step_by(LANES) {
            let ii = _mm_mullo_epi32(_mm_loadu_si128(pi.add(b) as *const __m128i), three);
            let jj = _mm_mullo_epi32(_mm_loadu_si128(pj.add(b) as *const __m128i), three);
            let d = load3(sep, b);
            let dist = _mm256_sqrt_pd(dot(d, d));
            // One division, as the scalar n = d * (1 / |d|).
            let nrm = scale(_mm256_div_pd(unit, dist), d);
            let mut v_rel = sub(gather(vel, ii), gather(vel, jj));
            if FRICTION {
                let w = scale(rr, add(gather(omega, ii), gather(omega, jj)));
                v_rel = add(v_rel, cross(w, nrm));
            }
            let delta = _mm256_sub_pd(two_r, dist);
            let sp_old = load3(old, b);
            let (force, torque, sp) = law.apply::<FRICTION>(nrm, delta, v_rel, sp_old);
            store(sep, b, force);
            store(old, b, sp);
            store(tq, b, torque);
        }
    }
    // The last packed pairs (fewer than 4) through the scalar law.
    // SAFETY: rows < count, written in pass 1.
    unsafe {
        for b in full..count {
            let k = *packed.add(b) as usize;
            let s = &mut slots[k];
            s.spring = row3(old, b);
            let f = pair_slot::<FRICTION>(s, p, c, r, spring_dt).expect("a packed slot touches");
            for (col, v) in sep
                .iter()
                .chain(&tq)
                .zip(f.force.iter().chain(&f.torque_dir))
            {
                *col.add(b) = *v;
            }
            for (col, v) in old.iter().zip(&s.spring) {
                *col.add(b) = *v;
            }
        }
    }
    // The packed results back to their slots.
    // SAFETY: rows < count, written above; the packed slots are < slots.len().
    unsafe {
        for b in 0..count {
            let k = *packed.add(b) as usize;
            slots[k].spring = row3(old, b);
            if record {
                out[k] = SlotForce {
                    force: row3(sep, b),
                    torque_dir: row3(tq, b),
                };
            }
        }
    }
    if let Some((acc, reach)) = sums {
        // SAFETY: rows [0, count) of every column were written above.
        unsafe {
            let col = |c: *mut f64| std::slice::from_raw_parts(c as *const f64, count);
            let pk = Packed {
                i: std::slice::from_raw_parts(pi, count),
                j: std::slice::from_raw_parts(pj, count),
                force: sep.map(col),
                torque: tq.map(col),
            };
            add_packed(&pk, acc, *reach);
        }
    }
}

/// One chunk of wall slots in two passes: the feature geometry slot by
/// slot (each kind of feature has its own test), every slot closed and
/// the touching ones packed with their overlap and normal; then the
/// contact law over the packed contacts in lanes.
///
/// # Safety
/// The CPU must have AVX2, and `walls.len() <= CHUNK`.
#[target_feature(enable = "avx2")]
pub unsafe fn wall_chunk<const FRICTION: bool>(
    walls: &mut [WallSlot],
    out: &mut [SlotForce],
    scene: &Scene,
    at: ForceInputs,
) {
    let ForceInputs { p, fp, spring_dt } = at;
    assert!(walls.len() <= CHUNK && walls.len() == out.len());
    let n = p.pos.len();
    assert!(p.vel.len() == n && p.omega.len() == n && 3 * n < i32::MAX as usize);
    let r = fp.radius;
    let mut cols = Columns::new();
    let (packed, part) = (cols.int(0), cols.int(1));
    // Normals (from the particle towards the wall), then forces.
    let nrm_of = cols.vec(0);
    // Stored springs, then the new ones.
    let old = cols.vec(3);
    // Overlaps, then n x F_t (x in column 6).
    let tq = cols.vec(6);
    let delta_of = tq[0];

    let mut count = 0usize;
    for (k, s) in walls.iter_mut().enumerate() {
        let i = s.i as usize;
        let t = scene.touch(scene.features[s.feature as usize], &p.pos[i], r);
        // SAFETY: count <= k < walls.len() <= CHUNK: within the columns.
        unsafe {
            *packed.add(count) = k as u32;
            *part.add(count) = 3 * s.i;
            if let Some(t) = &t {
                *delta_of.add(count) = t.delta;
                for (col, v) in nrm_of.iter().zip(&t.normal) {
                    *col.add(count) = -*v;
                }
                for (col, v) in old.iter().zip(&s.spring) {
                    *col.add(count) = *v;
                }
            }
        }
        count += t.is_some() as usize;
        s.spring = crate::math::ZERO;
    }
    out.fill(SlotForce::default());

    let law = Law::new(&fp.wall, spring_dt);
    let rr = _mm256_set1_pd(r);
    let vel = p.vel.as_ptr() as *const f64;
    let omega = p.omega.as_ptr() as *const f64;
    let full = count / LANES * LANES;
    // SAFETY: rows [b, b + 4) are in the packed prefix; the packed
    // particles are slot members (3 i with i < n, indexed in pass 1).
    unsafe {
        for b in (0..full).step_by(LANES) {
            let ii = _mm_loadu_si128(part.add(b) as *const __m128i);
            let nrm = load3(nrm_of, b);
            let delta = load(delta_of, b);
            let mut v_rel = gather(vel, ii);
            if FRICTION {
                v_rel = add(v_rel, cross(scale(rr, gather(omega, ii)), nrm));
            }
            // Without friction the law hands the stored spring back.
            let sp_old = load3(old, b);
            let (force, torque, sp) = law.apply::<FRICTION>(nrm, delta, v_rel, sp_old);
            store(nrm_of, b, force);
            store(old, b, sp);
            store(tq, b, torque);
        }
    }
    // SAFETY: rows < count, written above; the packed slots are < walls.len().
    unsafe {
        for b in full..count {
            let k = *packed.add(b) as usize;
            let s = &mut walls[k];
            s.spring = row3(old, b);
            out[k] = wall_slot::<FRICTION>(s, p, scene, fp, spring_dt);
        }
        for b in 0..full {
            let k = *packed.add(b) as usize;
            walls[k].spring = row3(old, b);
            out[k] = SlotForce {
                force: row3(nrm_of, b),
                torque_dir: row3(tq, b),
            };
        }
    }
}
