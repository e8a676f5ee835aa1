//! Frames (HDF5, one file per run, appended): every `frame_interval`, the
//! ids, positions, velocities, angular velocities and per-particle contact
//! force sums, one group per frame, with an XDMF sidecar for ParaView.
//! A restart drops the frames after the checkpoint's time and appends.

use super::h5::{
    get_attr, get_str_attr, put_attr, put_data, put_str_attr, waiting_for_lock, WRITER_PATIENCE,
};
use crate::diagnostics::contact_force_sums;
use crate::step::Simulation;
use std::path::{Path, PathBuf};

/// Schema name and version of frames files.
pub const FRAMES_SCHEMA: &str = "silo-frames";
pub const FRAMES_VERSION: u32 = 1;

/// A frames file being appended to. The HDF5 file is opened for each frame
/// and closed after it: between frames it holds no lock (so `silo-tools
/// field` can read a running job's frames) and a crash cannot leave it open
/// mid-write except during that one frame. Readers and the writer wait for
/// each other's lock (`h5::waiting_for_lock`).
pub struct FrameWriter {
    path: PathBuf,
    /// (group name, time, particles) of every frame in the file.
    frames: Vec<(String, f64, usize)>,
    sums: Vec<f64>,
    flat: Vec<f64>,
}

fn err(path: &Path, e: impl std::fmt::Display) -> String {
    format!("{}: {e}", path.display())
}

impl FrameWriter {
    /// Create `path`, or open it and drop the frames later than `t_resume`.
    pub fn open(path: &Path, depth: f64, t_resume: f64) -> Result<FrameWriter, String> {
        let mut frames = Vec::new();
        if path.exists() {
            let file = waiting_for_lock(WRITER_PATIENCE, || hdf5::File::open_rw(path))
                .map_err(|e| err(path, e))?;
            let schema = get_str_attr(&file, "schema").map_err(|e| err(path, e))?;
            let version: u32 = get_attr(&file, "schema_version").map_err(|e| err(path, e))?;
            if schema != FRAMES_SCHEMA || version != FRAMES_VERSION {
                return Err(err(
                    path,
                    format!("is a {schema} v{version} file, not {FRAMES_SCHEMA} v{FRAMES_VERSION}"),
                ));
            }
            let mut names = file.member_names().map_err(|e| err(path, e))?;
            names.retain(|n| n.starts_with("frame_"));
            names.sort();
            for name in names {
                let g = file.group(&name).map_err(|e| err(path, e))?;
                let t: f64 = get_attr(&g, "time").map_err(|e| err(path, e))?;
                let n = g.dataset("id").map(|d| d.size()).unwrap_or(0);
                if t > t_resume + 1e-9 {
                    drop(g);
                    file.unlink(&name).map_err(|e| err(path, e))?;
                } else {
                    frames.push((name, t, n));
                }
            }
        } else {
            let file = hdf5::File::create(path).map_err(|e| err(path, e))?;
            put_str_attr(&file, "schema", FRAMES_SCHEMA).map_err(|e| err(path, e))?;
            put_attr(&file, "schema_version", &FRAMES_VERSION).map_err(|e| err(path, e))?;
            put_attr(&file, "depth", &depth).map_err(|e| err(path, e))?;
        }
        Ok(FrameWriter {
            path: path.to_path_buf(),
            frames,
            sums: Vec::new(),
            flat: Vec::new(),
        })
    }

    /// Append the current state as a frame, then rewrite the XDMF sidecar.
    pub fn write(&mut self, sim: &Simulation) -> Result<(), String> {
        let path = self.path.clone();
        let e = |x: hdf5::Error| err(&path, x);
        let name = format!("frame_{:06}", self.frames.len());
        let file = waiting_for_lock(WRITER_PATIENCE, || hdf5::File::open_rw(&path)).map_err(e)?;
        let g = file.create_group(&name).map_err(e)?;
        put_attr(&g, "time", &sim.time).map_err(e)?;
        put_attr(&g, "step", &sim.step).map_err(e)?;
        let p = &sim.particles;
        let n = p.len();
        let ids: Vec<u64> = p.id.iter().map(|&i| i as u64).collect();
        put_data(&g, "id", &ids, &[n], "1").map_err(e)?;
        for (field, v, units) in [
            ("position", &p.pos, "m"),
            ("velocity", &p.vel, "m/s"),
            ("angular_velocity", &p.omega, "rad/s"),
        ] {
            self.flat.clear();
            self.flat.extend(v.iter().flat_map(|x| [x.x, x.y, x.z]));
            put_data(&g, field, &self.flat, &[n, 3], units).map_err(e)?;
        }
        contact_force_sums(sim, &mut self.sums);
        put_data(&g, "force_sum", &self.sums, &[n], "N").map_err(e)?;
        drop(g);
        file.close().map_err(e)?;
        self.frames.push((name, sim.time, n));
        self.write_xdmf()
    }

    fn write_xdmf(&self) -> Result<(), String> {
        let h5 = self
            .path
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let mut x = String::from(
            "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n<Domain>\n<Grid Name=\"frames\" GridType=\"Collection\" CollectionType=\"Temporal\">\n",
        );
        for (name, t, n) in &self.frames {
            x += &format!(
                "<Grid Name=\"{name}\"><Time Value=\"{t}\"/>\n<Topology TopologyType=\"Polyvertex\" NumberOfElements=\"{n}\"/>\n<Geometry GeometryType=\"XYZ\"><DataItem Dimensions=\"{n} 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">{h5}:/{name}/position</DataItem></Geometry>\n"
            );
            for (a, kind, dims) in [
                ("velocity", "Vector", format!("{n} 3")),
                ("angular_velocity", "Vector", format!("{n} 3")),
                ("force_sum", "Scalar", format!("{n}")),
            ] {
                x += &format!("<Attribute Name=\"{a}\" AttributeType=\"{kind}\" Center=\"Node\"><DataItem Dimensions=\"{dims}\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">{h5}:/{name}/{a}</DataItem></Attribute>\n");
            }
            x += &format!("<Attribute Name=\"id\" AttributeType=\"Scalar\" Center=\"Node\"><DataItem Dimensions=\"{n}\" NumberType=\"UInt\" Precision=\"8\" Format=\"HDF\">{h5}:/{name}/id</DataItem></Attribute>\n</Grid>\n");
        }
        x += "</Grid>\n</Domain>\n</Xdmf>\n";
        let side = self.path.with_extension("xmf");
        let tmp = self.path.with_extension("xmf.tmp");
        std::fs::write(&tmp, x).map_err(|e| err(&tmp, e))?;
        std::fs::rename(&tmp, &side).map_err(|e| err(&side, e))
    }

    /// Frames in the file.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }
}
