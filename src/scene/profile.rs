//! The y-z wall profile: built from a silo description or given point by
//! point, and checked to close the bed.

use crate::config::{ConfigError, Geometry};
use crate::math::Real;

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

/// The profile points and orifice of a geometry, validated: at least two
/// segments, both ends at the same top height and every other point below
/// it, no zero-length segment, no self-crossing, the bed on the inner side.
pub fn build_profile(g: &Geometry) -> Result<(Vec<[Real; 2]>, Option<Orifice>), ConfigError> {
    let (points, orifice) = match (&g.silo, &g.profile) {
        (Some(_), Some(_)) => {
            return Err(ConfigError::new(
                "geometry",
                "give either `silo` or `profile`, not both",
            ))
        }
        (None, None) => {
            return Err(ConfigError::new(
                "geometry",
                "missing the wall profile: give `silo` or `profile`",
            ))
        }
        (Some(s), None) => {
            if g.orifice.is_some() {
                return Err(ConfigError::new(
                    "geometry.orifice",
                    "only with `profile`: a `silo` has its orifice built in",
                ));
            }
            let f = |name: &str, v: Real| -> Result<(), ConfigError> {
                if !v.is_finite() || v <= 0.0 {
                    Err(ConfigError::new(
                        format!("geometry.silo.{name}"),
                        format!("must be a positive number, got {v}"),
                    ))
                } else {
                    Ok(())
                }
            };
            f("width", s.width)?;
            f("height", s.height)?;
            f("orifice_width", s.orifice_width)?;
            if !(s.hopper_angle_deg.is_finite() && (0.0..90.0).contains(&s.hopper_angle_deg)) {
                return Err(ConfigError::new(
                    "geometry.silo.hopper_angle_deg",
                    format!("must be in [0, 90), got {}", s.hopper_angle_deg),
                ));
            }
            if !(s.outlet_channel_depth.is_finite() && s.outlet_channel_depth >= 0.0) {
                return Err(ConfigError::new(
                    "geometry.silo.outlet_channel_depth",
                    format!("must be zero or positive, got {}", s.outlet_channel_depth),
                ));
            }
            if s.orifice_width >= s.width {
                return Err(ConfigError::new(
                    "geometry.silo.orifice_width",
                    format!(
                        "{} is not narrower than the bed width {}",
                        s.orifice_width, s.width
                    ),
                ));
            }
            let y0 = 0.5 * (s.width - s.orifice_width);
            let y1 = y0 + s.orifice_width;
            let wedge = y0 * s.hopper_angle_deg.to_radians().tan();
            if wedge >= s.height {
                return Err(ConfigError::new(
                    "geometry.silo.height",
                    format!(
                        "{} does not clear the wedge base ({wedge:.5} m tall)",
                        s.height
                    ),
                ));
            }
            let mut p = vec![[0.0, s.height]];
            if wedge > 0.0 {
                p.push([0.0, wedge]);
            }
            p.push([y0, 0.0]);
            let c = s.outlet_channel_depth;
            if c > 0.0 {
                p.push([y0, -c]);
                p.push([y1, -c]);
            }
            p.push([y1, 0.0]);
            if wedge > 0.0 {
                p.push([s.width, wedge]);
            } else {
                p.push([s.width, 0.0]);
            }
            p.push([s.width, s.height]);
            if wedge == 0.0 {
                // Flat bottom: corner points at both ends of the floor.
                p.insert(1, [0.0, 0.0]);
            }
            let orifice = Orifice {
                y_min: y0,
                y_max: y1,
                floor: -c,
            };
            (p, Some(orifice))
        }
        (None, Some(p)) => {
            let orifice = match &g.orifice {
                None => None,
                Some(o) => {
                    if !(o.y_min.is_finite() && o.y_max.is_finite() && o.floor.is_finite())
                        || o.y_min >= o.y_max
                    {
                        return Err(ConfigError::new(
                            "geometry.orifice",
                            format!(
                                "needs finite y_min < y_max, got {} and {}",
                                o.y_min, o.y_max
                            ),
                        ));
                    }
                    Some(Orifice {
                        y_min: o.y_min,
                        y_max: o.y_max,
                        floor: o.floor,
                    })
                }
            };
            (p.clone(), orifice)
        }
    };
    check_profile(&points)?;
    Ok((points, orifice))
}

fn check_profile(p: &[[Real; 2]]) -> Result<(), ConfigError> {
    let field = "geometry.profile";
    if p.len() < 3 {
        return Err(ConfigError::new(
            field,
            format!("needs at least 3 points, got {}", p.len()),
        ));
    }
    for (k, q) in p.iter().enumerate() {
        if !q[0].is_finite() || !q[1].is_finite() {
            return Err(ConfigError::new(
                format!("{field}[{k}]"),
                "is not a finite number",
            ));
        }
    }
    let top = p[0][1];
    let n = p.len();
    if p[n - 1][1] != top {
        return Err(ConfigError::new(
            field,
            format!(
                "does not close the bed: the last point is at z = {} but the first at z = {top}; both ends must reach the top",
                p[n - 1][1]
            ),
        ));
    }
    for (k, q) in p.iter().enumerate().take(n - 1).skip(1) {
        if q[1] >= top {
            return Err(ConfigError::new(
                format!("{field}[{k}]"),
                format!("z = {} is not below the top z = {top}", q[1]),
            ));
        }
    }
    for k in 0..n - 1 {
        let d = ((p[k + 1][0] - p[k][0]).powi(2) + (p[k + 1][1] - p[k][1]).powi(2)).sqrt();
        if d < 1e-9 {
            return Err(ConfigError::new(
                format!("{field}[{}]", k + 1),
                "repeats the previous point (zero-length wall)",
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
                return Err(ConfigError::new(
                    field,
                    format!("walls {a} and {b} cross each other"),
                ));
            }
        }
    }
    if polygon_area(p) <= 0.0 {
        return Err(ConfigError::new(
            field,
            "runs the wrong way round: list the points from the top of the left wall down, along the bottom and up the right wall",
        ));
    }
    Ok(())
}
