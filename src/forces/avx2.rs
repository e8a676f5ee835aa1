//! The pair and wall kernels with the contact law over 4 packed contacts
//! at once in AVX2 registers: for the CPUs without AVX-512 (AMD before
//! Zen 4, most desktop Intel parts), where the scalar loop spent 65 % of a
//! step in the pair kernel (perf, paper bed at 6000/min, 1 thread).
//!
//! Bit-identical to [`super::kernel::pair_slot`] and
//! [`super::kernel::wall_slot`], like the AVX-512 kernels: the law is
//! `super::lanes::Law`, the same code for both widths.
//!
//! Unlike the AVX-512 kernels, pass 1 (the distance of every slot, or the
//! wall geometry) is scalar: AVX2 has no compress store, so the touching
//! slots are packed branch-free, every slot written at the packed end and
//! the end moved by one where it touches (the "touching or not" branch is
//! what the CPU cannot predict). The results go back to the slots with
//! scalar stores (no scatter in AVX2).

use super::chunk_sums::{add_packed, Packed, PairSum, Reach};
use super::kernel::{pair_slot, wall_slot};
use super::lanes::{F64x4, Lanes, Law, V3};
use super::{ForceInputs, SlotForce, CHUNK};
use crate::contact::ContactParams;
use crate::math::{Real, Vec3};
use crate::neighbor::{PairSlot, WallSlot};
use crate::particles::Particles;
use crate::scene::Scene;
use std::mem::MaybeUninit;

/// Contacts per register.
const LANES: usize = F64x4::LANES;

/// Row `b` of three packed columns.
///
/// # Safety
/// Word `b` of each column must be readable.
#[inline]
unsafe fn row3(cols: [*mut f64; 3], b: usize) -> Vec3 {
    // SAFETY: this fn's contract.
    unsafe { Vec3::new(*cols[0].add(b), *cols[1].add(b), *cols[2].add(b)) }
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
    // SAFETY: the CPU has AVX2 (this fn's contract).
    let (law, rr, two_r, unit) = unsafe {
        (
            Law::<F64x4>::new(c, spring_dt),
            F64x4::splat(r),
            F64x4::splat(2.0 * r),
            F64x4::splat(1.0),
        )
    };
    let vel = p.vel.as_ptr() as *const f64;
    let omega = p.omega.as_ptr() as *const f64;
    let full = count / LANES * LANES;
    // SAFETY: the CPU has AVX2; rows [b, b + 4) are in the packed prefix;
    // the packed particles are slot members, so i, j < n (indexed in pass
    // 1), and 3 i + 2 < 3 n fits an i32 (asserted).
    unsafe {
        for b in (0..full).step_by(LANES) {
            let ii = F64x4::index_mul(F64x4::load_index(pi.add(b)), 3);
            let jj = F64x4::index_mul(F64x4::load_index(pj.add(b)), 3);
            let d = V3::<F64x4>::load(sep, b);
            let dist = d.dot(d).sqrt();
            // One division, as the scalar n = d * (1 / |d|).
            let nrm = d.scale(unit.div(dist));
            let mut v_rel = V3::gather(vel, ii).sub(V3::gather(vel, jj));
            if FRICTION {
                let w = V3::gather(omega, ii).add(V3::gather(omega, jj)).scale(rr);
                v_rel = v_rel.add(w.cross(nrm));
            }
            let delta = two_r.sub(dist);
            let sp_old = V3::load(old, b);
            let (force, torque, sp) = law.apply::<FRICTION>(nrm, delta, v_rel, sp_old);
            force.store(sep, b);
            sp.store(old, b);
            torque.store(tq, b);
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

    // SAFETY: the CPU has AVX2 (this fn's contract).
    let (law, rr) = unsafe { (Law::<F64x4>::new(&fp.wall, spring_dt), F64x4::splat(r)) };
    let vel = p.vel.as_ptr() as *const f64;
    let omega = p.omega.as_ptr() as *const f64;
    let full = count / LANES * LANES;
    // SAFETY: the CPU has AVX2; rows [b, b + 4) are in the packed prefix;
    // the packed particles are slot members (3 i with i < n, indexed in
    // pass 1).
    unsafe {
        for b in (0..full).step_by(LANES) {
            let ii = F64x4::load_index(part.add(b));
            let nrm = V3::<F64x4>::load(nrm_of, b);
            let delta = F64x4::load(delta_of.add(b));
            let mut v_rel = V3::gather(vel, ii);
            if FRICTION {
                v_rel = v_rel.add(V3::gather(omega, ii).scale(rr).cross(nrm));
            }
            // Without friction the law hands the stored spring back.
            let sp_old = V3::load(old, b);
            let (force, torque, sp) = law.apply::<FRICTION>(nrm, delta, v_rel, sp_old);
            force.store(nrm_of, b);
            sp.store(old, b);
            torque.store(tq, b);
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
