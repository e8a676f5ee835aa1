//! The slow, obviously right oracle for the cell-grid search (tests only use it).

use crate::math::{Real, Vec3};

/// Every pair (i < j) closer than `cutoff`, in (i, j) order.
pub fn brute_force_pairs(pos: &[Vec3], cutoff: Real) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for i in 0..pos.len() {
        for j in i + 1..pos.len() {
            if (pos[i] - pos[j]).norm_squared() < cutoff * cutoff {
                out.push((i as u32, j as u32));
            }
        }
    }
    out
}
