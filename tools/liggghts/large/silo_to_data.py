#!/usr/bin/env python3
"""A silo checkpoint (HDF5, `silo pack` / `silo import`) as a LIGGGHTS data file.

  silo_to_data.py PACK.h5 OUT.data [--margin 0.001] [--types 2] [--expect "depth=0.32 width=1.6 ..."]

The coordinates are silo's unchanged (the convention `silo import` reads back):
x = depth in [0, geometry.depth], y = width in [0, silo.width], z up with the
orifice floor at z = 0 (the outlet channel floor, if any, at -outlet_channel_depth).
The box is the silo's extent plus --margin on every side. atom_style granular:
  Atoms:      id type diameter density x y z      (id = silo id + 1, type 1, in the
              checkpoint's order: spatial, silo keeps its spheres in cell order)
  Velocities: id vx vy vz wx wy wz               (written when any is nonzero)
--types is the number of atom types of the box (2: particles + walls, as
in.materials_walls wants). The tangential springs of the checkpoint cannot be
carried over: LIGGGHTS starts every contact with zero shear history.
It also prints what the bed looks like to silo's walls (the wall overlaps, the
particle-particle coordination), to check against a LIGGGHTS run of it.
"""
import argparse, math, re, sys
import h5py
import numpy as np

ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
ap.add_argument("pack")
ap.add_argument("out")
ap.add_argument("--margin", type=float, default=0.001, help="box margin beyond the walls (m)")
ap.add_argument("--types", type=int, default=2)
ap.add_argument("--expect", default="", help="the walls the LIGGGHTS input assumes, checked against the pack, e.g. \"depth=0.32 width=1.6 angle=30 orifice=0.24 channel=0\"")
a = ap.parse_args()

f = h5py.File(a.pack, "r")
text = f["input_yaml"][()]
text = text.decode() if isinstance(text, bytes) else str(text)
try:
    import yaml
    cfg = yaml.safe_load(text)
    g, s = cfg["geometry"], cfg["geometry"]["silo"]
    depth, width, height = float(g["depth"]), float(s["width"]), float(s["height"])
    angle, orifice = float(s["hopper_angle_deg"]), float(s["orifice_width"])
    channel = float(s.get("outlet_channel_depth", 0.0))
    diam, rho = float(cfg["particles"]["diameter"]), float(cfg["particles"]["density"])
except ImportError:
    def num(key):
        m = re.search(r"^\s*%s:\s*([-+0-9.eE]+)" % key, text, re.M)
        return float(m.group(1)) if m else None
    depth, width, height = num("depth"), num("width"), num("height")
    angle, orifice = num("hopper_angle_deg"), num("orifice_width")
    channel = num("outlet_channel_depth") or 0.0
    diam, rho = num("diameter"), num("density")
except (KeyError, TypeError):
    sys.exit("%s: the input is not a `geometry.silo` bed (an explicit profile is not supported)" % a.pack)

have = dict(depth=depth, width=width, height=height, angle=angle, orifice=orifice, channel=channel,
            diameter=diam, density=rho)
for kv in a.expect.split():
    k, v = kv.split("=")
    if abs(have[k] - float(v)) > 1e-9 * max(1.0, abs(float(v))):
        sys.exit("%s: geometry/particles %s = %.12g, but the LIGGGHTS input assumes %s" % (a.pack, k, have[k], v))
ids = f["particles/id"][:].astype(np.int64)
pos = f["particles/position"][:]
vel = f["particles/velocity"][:]
omg = f["particles/angular_velocity"][:]
# kept in the checkpoint's order, which is spatial (silo keeps its spheres in cell order)
n = len(ids)
r = 0.5 * diam

# silo's profile (src/config/geometry.rs): (y, z) points, the bed left of the travel direction
y0 = 0.5 * (width - orifice); y1 = y0 + orifice
wedge = y0 * math.tan(math.radians(angle))
pts = [(0.0, height)] + ([(0.0, wedge)] if wedge > 0 else []) + [(y0, 0.0)]
if channel > 0:
    pts += [(y0, -channel), (y1, -channel)]
pts += [(y1, 0.0)] + ([(width, wedge)] if wedge > 0 else [(width, 0.0)]) + [(width, height)]
if wedge == 0:
    pts.insert(1, (0.0, 0.0))

# overlaps with the x planes and the profile segments (centre projecting inside the segment)
wall_n, wall_max, outside = 0, 0.0, 0
for s_ in (pos[:, 0], depth - pos[:, 0]):
    ov = r - s_
    wall_n += int((ov > 0).sum()); wall_max = max(wall_max, float(ov.max()))
    outside += int((s_ < 0).sum())
for (ay, az), (by, bz) in zip(pts[:-1], pts[1:]):
    dy, dz = by - ay, bz - az
    L = math.hypot(dy, dz); dy, dz = dy / L, dz / L
    qy, qz = pos[:, 1] - ay, pos[:, 2] - az
    t = qy * dy + qz * dz
    sd = qy * -dz + qz * dy                       # signed distance, > 0 inside
    on = (t >= 0) & (t <= L) & (sd > -r)
    ov = np.where(on, r - sd, 0.0)
    wall_n += int((ov > 0).sum()); wall_max = max(wall_max, float(ov.max()))
    outside += int((on & (sd < 0)).sum())

try:
    from scipy.spatial import cKDTree
    pairs = cKDTree(pos).query_pairs(diam, output_type="ndarray")
    dist = np.linalg.norm(pos[pairs[:, 0]] - pos[pairs[:, 1]], axis=1)
    coord = "%.3f (max overlap %.3e d)" % (2.0 * len(pairs) / n, (diam - dist.min()) / diam)
except ImportError:
    coord = "(no scipy)"

m = rho * math.pi / 6 * diam ** 3
ke = 0.5 * m * float((vel ** 2).sum())
lo = (-a.margin, -a.margin, -channel - a.margin)
hi = (depth + a.margin, width + a.margin, height + a.margin)
if (pos.min(0) < np.array(lo)).any() or (pos.max(0) > np.array(hi)).any():
    sys.exit("particles outside the box %s-%s: extent %s-%s" % (lo, hi, pos.min(0), pos.max(0)))

with open(a.out, "w") as o:
    o.write("LIGGGHTS data file from the silo checkpoint %s (silo_to_data.py)\n\n" % a.pack)
    o.write("%d atoms\n%d atom types\n\n" % (n, a.types))
    for k, ax in enumerate("xyz"):
        o.write("%.6f %.6f %slo %shi\n" % (lo[k], hi[k], ax, ax))
    o.write("\nAtoms\n\n")
    np.savetxt(o, np.column_stack([ids + 1, np.ones(n), np.full(n, diam), np.full(n, rho), pos]),
               fmt=["%d", "%d", "%.9g", "%.9g", "%.15e", "%.15e", "%.15e"])
    if vel.any() or omg.any():
        o.write("\nVelocities\n\n")
        np.savetxt(o, np.column_stack([ids + 1, vel, omg]), fmt=["%d"] + ["%.9e"] * 6)

print("wrote %s: %d atoms, box x %.4f..%.4f y %.4f..%.4f z %.4f..%.4f" % ((a.out, n) + sum(zip(lo, hi), ())))
print("silo walls: depth %.4g, width %.4g, height %.4g, hopper %.4g deg to z = %.6f, slot y %.4f..%.4f, "
      "outlet channel %.4g m (floor z = %.4g)" % (depth, width, height, angle, wedge, y0, y1, channel, 0.0 - channel))
print("bed: KE %.4e J (translational), max |v| %.3e m/s, max |w| %.3e rad/s, z %.4f..%.4f, "
      "coordination (p-p, touching) %s" % (ke, float(np.linalg.norm(vel, axis=1).max()),
                                           float(np.linalg.norm(omg, axis=1).max()),
                                           pos[:, 2].min(), pos[:, 2].max(), coord))
print("wall contacts %d, max wall overlap %.3e d, centres behind a wall %d" % (wall_n, wall_max / diam, outside))
