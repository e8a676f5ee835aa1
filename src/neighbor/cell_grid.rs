//! A uniform cell grid over the bed, cells at least one cutoff wide, so that
//! every pair within the cutoff lies in the same or adjacent cells.

use crate::math::{Real, Vec3};

/// Particles binned into cells; cells ordered z-major, then y, then x.
#[derive(Debug, Clone, Default)]
pub struct CellGrid {
    lo: [Real; 3],
    inv_size: [Real; 3],
    dims: [usize; 3],
    /// Cell of each particle.
    pub cell_of: Vec<u32>,
    /// Particles of cell c are `items[start[c]..start[c + 1]]`, ascending.
    pub start: Vec<u32>,
    pub items: Vec<u32>,
    cursor: Vec<u32>,
}

impl CellGrid {
    /// A grid over the box [lo, hi] with cells no narrower than `cutoff`.
    pub fn new(lo: [Real; 3], hi: [Real; 3], cutoff: Real) -> Self {
        let mut dims = [1usize; 3];
        let mut inv_size = [0.0; 3];
        for a in 0..3 {
            let ext = (hi[a] - lo[a]).max(cutoff);
            dims[a] = ((ext / cutoff).floor() as usize).max(1);
            inv_size[a] = dims[a] as Real / ext;
        }
        CellGrid {
            lo,
            inv_size,
            dims,
            ..Default::default()
        }
    }

    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Cell coordinates of a point; points outside the box go to the border
    /// cells, which keeps the search exact (only slower for strays).
    #[inline]
    pub fn coords(&self, p: &Vec3) -> [usize; 3] {
        let mut c = [0usize; 3];
        for a in 0..3 {
            let f = ((p[a] - self.lo[a]) * self.inv_size[a]).floor();
            c[a] = if f <= 0.0 {
                0
            } else {
                (f as usize).min(self.dims[a] - 1)
            };
        }
        c
    }

    #[inline]
    pub fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Bin all positions (counting sort, stable in particle index).
    pub fn bin(&mut self, pos: &[Vec3]) {
        let ncell = self.dims[0] * self.dims[1] * self.dims[2];
        let mut cell_of = std::mem::take(&mut self.cell_of);
        cell_of.clear();
        cell_of.extend(pos.iter().map(|p| self.index(self.coords(p)) as u32));
        self.cell_of = cell_of;
        self.start.clear();
        self.start.resize(ncell + 1, 0);
        for &c in &self.cell_of {
            self.start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            self.start[c + 1] += self.start[c];
        }
        self.items.clear();
        self.items.resize(pos.len(), 0);
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.start[..ncell]);
        for (k, &c) in self.cell_of.iter().enumerate() {
            let slot = &mut self.cursor[c as usize];
            self.items[*slot as usize] = k as u32;
            *slot += 1;
        }
    }

    /// Neighbouring cell range along each axis (clamped at the border).
    #[inline]
    pub fn stencil(&self, c: [usize; 3]) -> [(usize, usize); 3] {
        let mut r = [(0, 0); 3];
        for a in 0..3 {
            r[a] = (c[a].saturating_sub(1), (c[a] + 1).min(self.dims[a] - 1));
        }
        r
    }
}
