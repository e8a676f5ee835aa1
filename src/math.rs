//! Precision named once: every physical quantity is a `Real`, every vector a `Vec3`.
//!
//! Positions stay f64: an f32 coordinate near 1 m resolves only about 6e-8 m,
//! coarser than the 1e-8 m a creeping particle moves in one 1e-5 s step.

/// The floating-point type of all physics.
pub type Real = f64;

/// A 3-vector (x = depth, y = width, z = height).
pub type Vec3 = nalgebra::Vector3<Real>;

/// The zero vector, as a const for initialisers.
pub const ZERO: Vec3 = Vec3::new(0.0, 0.0, 0.0);
