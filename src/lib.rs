//! silo: discrete-element simulation of dense granular flow in silos.
pub mod analysis;
