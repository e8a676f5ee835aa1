//! The y-z wall profile, checked to close the bed: the scene's own
//! description of its geometry (the input builds one, `config::Geometry`).

use crate::math::Real;
use std::fmt;

/// The slot particles are removed from: y in [y_min, y_max], floor at `floor`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orifice {
    pub y_min: Real,
    pub y_max: Real,
    /// z of the floor closing the slot, m.
    pub floor: Real,
}

/// Signed area (shoelace) of the polygon closed from the last point back to
/// the first; positive when the points run counter-clockwise in (y, z).
pub(crate) fn polygon_area(points: &[[Real; 2]]) -> Real {
    let n = points.len();
    let mut twice = 0.0;
    for k in 0..n {
        let a = points[k];
        let b = points[(k + 1) % n];
        twice += a[0] * b[1] - b[0] * a[1];
    }
    0.5 * twice
}

fn segments_cross(a: [Real; 2], b: [Real; 2], c: [Real; 2], d: [Real; 2]) -> bool {
    let orient = |p: [Real; 2], q: [Real; 2], r: [Real; 2]| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    let (o1, o2) = (orient(a, b, c), orient(a, b, d));
    let (o3, o4) = (orient(c, d, a), orient(c, d, b));
    o1 * o2 < 0.0 && o3 * o4 < 0.0
}

/// A wall profile that closes the bed, with the slot particles are
/// removed from (None: a closed bed).
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// (y, z) points, m, from the top of the left wall, down and along the
    /// bottom, up to the top of the right wall.
    pub points: Vec<[Real; 2]>,
    pub orifice: Option<Orifice>,
}

/// Why points do not make a profile: the point at fault (None: the whole
/// profile) and the reason.
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileError {
    pub point: Option<usize>,
    pub message: String,
}

impl fmt::Display for ProfileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.point {
            Some(k) => write!(f, "point {k}: {}", self.message),
            None => f.write_str(&self.message),
        }
    }
}

impl std::error::Error for ProfileError {}

impl Profile {
    /// The profile of `points`, checked: at least two segments, both ends
    /// at the same top height and every other point below it, no
    /// zero-length segment, no self-crossing, the bed on the inner side.
    pub fn new(points: Vec<[Real; 2]>, orifice: Option<Orifice>) -> Result<Profile, ProfileError> {
        check_profile(&points)?;
        Ok(Profile { points, orifice })
    }
}

fn check_profile(p: &[[Real; 2]]) -> Result<(), ProfileError> {
    let whole = |message| ProfileError {
        point: None,
        message,
    };
    let at = |k, message| ProfileError {
        point: Some(k),
        message,
    };
    if p.len() < 3 {
        return Err(whole(format!("needs at least 3 points, got {}", p.len())));
    }
    for (k, q) in p.iter().enumerate() {
        if !q[0].is_finite() || !q[1].is_finite() {
            return Err(at(k, "is not a finite number".into()));
        }
    }
    let top = p[0][1];
    let n = p.len();
    if p[n - 1][1] != top {
        return Err(whole(format!(
            "does not close the bed: the last point is at z = {} but the first at z = {top}; both ends must reach the top",
            p[n - 1][1]
        )));
    }
    for (k, q) in p.iter().enumerate().take(n - 1).skip(1) {
        if q[1] >= top {
            return Err(at(
                k,
                format!("z = {} is not below the top z = {top}", q[1]),
            ));
        }
    }
    for k in 0..n - 1 {
        let d = ((p[k + 1][0] - p[k][0]).powi(2) + (p[k + 1][1] - p[k][1]).powi(2)).sqrt();
        if d < 1e-9 {
            return Err(at(
                k + 1,
                "repeats the previous point (zero-length wall)".into(),
            ));
        }
    }
    // Closing segment (top) included, so that a wall crossing the top counts.
    let seg = |k: usize| (p[k], p[(k + 1) % n]);
    for a in 0..n {
        for b in a + 2..n {
            if a == 0 && b == n - 1 {
                continue;
            }
            let (s0, s1) = seg(a);
            let (t0, t1) = seg(b);
            if segments_cross(s0, s1, t0, t1) {
                return Err(whole(format!("walls {a} and {b} cross each other")));
            }
        }
    }
    if polygon_area(p) <= 0.0 {
        return Err(whole(
            "runs the wrong way round: list the points from the top of the left wall down, along the bottom and up the right wall".into(),
        ));
    }
    Ok(())
}
