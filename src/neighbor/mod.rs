//! Neighbour search: a cell grid, a half Verlet list of particle pairs with a
//! skin, and a list of nearby wall features per particle. The tangential
//! springs of open contacts are stored in the list slots (next to the pair
//! they belong to) and carried over a rebuild by particle id.
//!
//! The lists are workspace: rebuilt from the stored reference positions they
//! come out identical, so dropping them changes no bit of the result.

mod brute_force;
mod cell_grid;
mod fast;
mod verlet_list;

pub use brute_force::brute_force_pairs;
pub use cell_grid::CellGrid;
pub use verlet_list::{NeighborLists, PairSlot, WallSlot};
