//! The input's geometry as the scene's: the wall profile built from a
//! silo description or given point by point, and the walls of an input.
//! Errors name the YAML field; the scene itself knows nothing of the input.

use super::{num, Config, ConfigError, Geometry};
use crate::math::Real;
use crate::scene::{Orifice, Profile, Scene};

/// Most points of an explicit profile (a 600k-point profile took minutes
/// to be checked).
pub const MAX_PROFILE_POINTS: usize = 1000;

impl Geometry {
    /// The wall profile of this geometry (built from `silo`, or `profile`
    /// as given), checked by `scene::Profile::new`; errors name the field.
    pub fn wall_profile(&self) -> Result<Profile, ConfigError> {
        let g = self;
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
                            format!("must be a positive number, got {}", num(v)),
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
                        format!("must be in [0, 90), got {}", num(s.hopper_angle_deg)),
                    ));
                }
                if !(s.outlet_channel_depth.is_finite() && s.outlet_channel_depth >= 0.0) {
                    return Err(ConfigError::new(
                        "geometry.silo.outlet_channel_depth",
                        format!(
                            "must be zero or positive, got {}",
                            num(s.outlet_channel_depth)
                        ),
                    ));
                }
                if s.orifice_width >= s.width {
                    return Err(ConfigError::new(
                        "geometry.silo.orifice_width",
                        format!(
                            "{} is not narrower than the bed width {}",
                            num(s.orifice_width),
                            num(s.width)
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
                            "{} does not clear the wedge base ({} m tall)",
                            num(s.height),
                            if wedge < 1e6 {
                                format!("{wedge:.5}")
                            } else {
                                num(wedge)
                            }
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
                if p.len() > MAX_PROFILE_POINTS {
                    return Err(ConfigError::new(
                        "geometry.profile",
                        format!(
                            "{} points, above the limit of {MAX_PROFILE_POINTS}: the self-crossing check takes time in the square of the count, and every neighbour rebuild tests each particle against every wall",
                            p.len()
                        ),
                    ));
                }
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
                                    num(o.y_min),
                                    num(o.y_max)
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
        Profile::new(points, orifice).map_err(|e| {
            let field = match e.point {
                Some(k) => format!("geometry.profile[{k}]"),
                None => "geometry.profile".to_owned(),
            };
            ConfigError::new(field, e.message)
        })
    }
}

impl Config {
    /// The walls of this input.
    pub fn scene(&self) -> Result<Scene, ConfigError> {
        Ok(Scene::new(
            self.geometry.depth,
            self.geometry.wall_profile()?,
        ))
    }
}
