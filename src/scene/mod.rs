//! The container walls: the front and back planes x = 0 and x = depth, and the
//! y-z profile (side walls, hopper, orifice floor) extruded through the depth.
//!
//! The profile is a polyline of segments. Where two segments meet at a convex
//! corner (the bed's interior angle above 180 degrees, e.g. the lip of an
//! outlet channel) the corner is a wall feature of its own. Each feature owns
//! an exclusive region of space: a segment acts only on a sphere whose centre
//! projects inside it, a convex vertex only on one that projects outside both
//! neighbours. So a sphere at a corner feels one force from it, never two. At
//! a concave corner (interior angle below 180 degrees, e.g. hopper meeting
//! the floor) a sphere touches two faces and gets two forces, as a real one does.

mod profile;

pub use profile::{Orifice, Profile, ProfileError};

use crate::math::{Real, Vec3};

/// One straight piece of the y-z profile, extruded along x.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Start point (y, z), m.
    pub start: [Real; 2],
    /// Unit direction (y, z) from start to end.
    pub dir: [Real; 2],
    /// Length, m.
    pub len: Real,
    /// Unit normal (y, z) pointing into the bed.
    pub normal: [Real; 2],
}

/// A convex corner of the profile (or an open end at the top).
#[derive(Debug, Clone, PartialEq)]
pub struct Vertex {
    /// Position (y, z), m.
    pub at: [Real; 2],
    /// The segment that ends here, if any.
    pub before: Option<usize>,
    /// The segment that starts here, if any.
    pub after: Option<usize>,
}

/// A wall feature a sphere can touch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WallFeature {
    /// The plane x = 0 (normal +x).
    Front,
    /// The plane x = depth (normal -x).
    Back,
    /// A profile segment, by index.
    Segment(usize),
    /// A convex profile vertex, by index.
    Vertex(usize),
}

/// Where a sphere touches a wall: overlap and the wall normal into the bed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallTouch {
    /// Overlap, m (positive).
    pub delta: Real,
    /// Unit normal from the wall towards the sphere centre.
    pub normal: Vec3,
}

/// The walls of a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Depth along x, m.
    pub depth: Real,
    /// The profile points (y, z) it was built from.
    pub points: Vec<[Real; 2]>,
    /// Profile segments.
    pub segments: Vec<Segment>,
    /// Convex vertices and open ends.
    pub vertices: Vec<Vertex>,
    /// Every feature: Front, Back, the segments, then the vertices.
    pub features: Vec<WallFeature>,
    /// The slot particles are removed from, if the scene has one.
    pub orifice: Option<Orifice>,
}

fn dot2(a: [Real; 2], b: [Real; 2]) -> Real {
    a[0] * b[0] + a[1] * b[1]
}

impl Scene {
    /// The walls of a checked profile extruded through `depth`.
    pub fn new(depth: Real, profile: Profile) -> Scene {
        Self::of_points(depth, profile.points, profile.orifice)
    }

    fn of_points(depth: Real, points: Vec<[Real; 2]>, orifice: Option<Orifice>) -> Scene {
        let segments: Vec<Segment> = points
            .windows(2)
            .map(|w| {
                let d = [w[1][0] - w[0][0], w[1][1] - w[0][1]];
                let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
                let dir = [d[0] / len, d[1] / len];
                Segment {
                    start: w[0],
                    dir,
                    len,
                    // Left of the direction of travel is inside the bed.
                    normal: [-dir[1], dir[0]],
                }
            })
            .collect();
        let mut vertices = Vec::new();
        let last = segments.len() - 1;
        vertices.push(Vertex {
            at: points[0],
            before: None,
            after: Some(0),
        });
        for k in 1..segments.len() {
            let (a, b) = (&segments[k - 1], &segments[k]);
            let cross = a.dir[0] * b.dir[1] - a.dir[1] * b.dir[0];
            // A right turn (cross < 0) opens the bed's interior angle above
            // 180 degrees: a convex corner the sphere can roll over.
            if cross < -1e-12 {
                vertices.push(Vertex {
                    at: points[k],
                    before: Some(k - 1),
                    after: Some(k),
                });
            }
        }
        vertices.push(Vertex {
            at: points[points.len() - 1],
            before: Some(last),
            after: None,
        });
        let mut features = vec![WallFeature::Front, WallFeature::Back];
        features.extend((0..segments.len()).map(WallFeature::Segment));
        features.extend((0..vertices.len()).map(WallFeature::Vertex));
        Scene {
            depth,
            points,
            segments,
            vertices,
            features,
            orifice,
        }
    }

    /// The same walls with the two open ends raised to `top` (packing drops
    /// particles from above the real top).
    pub fn with_top(&self, top: Real) -> Scene {
        let mut points = self.points.clone();
        let n = points.len();
        points[0][1] = top;
        points[n - 1][1] = top;
        Scene::of_points(self.depth, points, self.orifice)
    }

    /// z of the open top, m.
    pub fn top(&self) -> Real {
        self.points[0][1]
    }

    /// (y_min, y_max, z_min) of the profile, m.
    pub fn extent(&self) -> (Real, Real, Real) {
        let mut lo = (Real::INFINITY, Real::NEG_INFINITY, Real::INFINITY);
        for p in &self.points {
            lo.0 = lo.0.min(p[0]);
            lo.1 = lo.1.max(p[0]);
            lo.2 = lo.2.min(p[1]);
        }
        lo
    }

    /// Distance from `p` to the feature (unsigned, for building wall lists).
    pub fn distance(&self, feature: WallFeature, p: &Vec3) -> Real {
        match feature {
            WallFeature::Front => p.x.abs(),
            WallFeature::Back => (self.depth - p.x).abs(),
            WallFeature::Segment(k) => {
                let s = &self.segments[k];
                let q = [p.y - s.start[0], p.z - s.start[1]];
                let t = dot2(q, s.dir).clamp(0.0, s.len);
                let c = [s.start[0] + t * s.dir[0], s.start[1] + t * s.dir[1]];
                ((p.y - c[0]).powi(2) + (p.z - c[1]).powi(2)).sqrt()
            }
            WallFeature::Vertex(k) => {
                let v = self.vertices[k].at;
                ((p.y - v[0]).powi(2) + (p.z - v[1]).powi(2)).sqrt()
            }
        }
    }

    /// The contact of a sphere (centre `p`, radius `r`) with one feature, if
    /// the centre lies in the feature's own region and the sphere overlaps it.
    /// A centre more than `r` behind a face is not in contact (it cannot be
    /// reached without tunnelling, which the overlap limit stops first).
    #[inline]
    pub fn touch(&self, feature: WallFeature, p: &Vec3, r: Real) -> Option<WallTouch> {
        let (s, normal) = match feature {
            WallFeature::Front => (p.x, Vec3::new(1.0, 0.0, 0.0)),
            WallFeature::Back => (self.depth - p.x, Vec3::new(-1.0, 0.0, 0.0)),
            WallFeature::Segment(k) => {
                let seg = &self.segments[k];
                let q = [p.y - seg.start[0], p.z - seg.start[1]];
                let t = dot2(q, seg.dir);
                if !(0.0..=seg.len).contains(&t) {
                    return None;
                }
                (
                    dot2(q, seg.normal),
                    Vec3::new(0.0, seg.normal[0], seg.normal[1]),
                )
            }
            WallFeature::Vertex(k) => {
                let v = &self.vertices[k];
                if let Some(a) = v.before {
                    let seg = &self.segments[a];
                    let t = dot2([p.y - seg.start[0], p.z - seg.start[1]], seg.dir);
                    if t <= seg.len {
                        return None;
                    }
                }
                if let Some(b) = v.after {
                    let seg = &self.segments[b];
                    let t = dot2([p.y - seg.start[0], p.z - seg.start[1]], seg.dir);
                    if t >= 0.0 {
                        return None;
                    }
                }
                let d = [p.y - v.at[0], p.z - v.at[1]];
                let dist = (d[0] * d[0] + d[1] * d[1]).sqrt();
                if dist == 0.0 {
                    return None;
                }
                (dist, Vec3::new(0.0, d[0] / dist, d[1] / dist))
            }
        };
        if s < r && s > -r {
            Some(WallTouch {
                delta: r - s,
                normal,
            })
        } else {
            None
        }
    }

    /// Whether a sphere centre lies inside the bed (inside the x planes and
    /// inside the profile closed at its top).
    pub fn contains(&self, p: &Vec3) -> bool {
        if p.x < 0.0 || p.x > self.depth {
            return false;
        }
        // Point in polygon (profile closed by the top), crossing rule on y.
        let n = self.points.len();
        let mut inside = false;
        for k in 0..n {
            let a = self.points[k];
            let b = self.points[(k + 1) % n];
            if (a[1] > p.z) != (b[1] > p.z) {
                let y = a[0] + (p.z - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
                if p.y < y {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// Area of the profile closed at the top, m^2.
    pub fn area(&self) -> Real {
        profile::polygon_area(&self.points)
    }
}
