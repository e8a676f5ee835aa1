//! The silo-fields HDF5 file of `silo-tools field`: coarse-grained velocity
//! fields on one y-z grid (layout in docs/analysis.md). Takes plain slices,
//! so io needs no analysis types; `analysis::field` computes the fields.

use super::{IoError, IoErrorKind};
use hdf5::types::VarLenUnicode;
use std::path::Path;

/// Schema name of the coarse-field HDF5 file.
pub const FIELDS_SCHEMA: &str = "silo-fields";
/// Its schema version.
pub const FIELDS_VERSION: u32 = 1;

/// One field of the file; each slice is nz x ny, row-major (row = z).
#[derive(Debug, Clone, Copy)]
pub struct FieldData<'a> {
    /// Group name.
    pub name: &'a str,
    /// The group's `description` attribute.
    pub description: &'a str,
    /// Areal number density, 1/m^2.
    pub density: &'a [f64],
    /// v_y, m/s.
    pub vy: &'a [f64],
    /// v_z, m/s.
    pub vz: &'a [f64],
}

/// Writes fields on one grid: root attributes `schema` = "silo-fields",
/// `schema_version` = 1, `width`, `cell` (m); datasets `y` (ny) and `z` (nz)
/// of cell centres, m; one group per field with attribute `description` and
/// datasets `density` (1/m^2), `vy`, `vz` (m/s), each nz x ny (row = z).
pub fn write_fields(
    path: &Path,
    width: f64,
    cell: f64,
    ys: &[f64],
    zs: &[f64],
    fields: &[FieldData],
) -> Result<(), IoError> {
    let fail = |m: String| IoError::new(path, IoErrorKind::Write, m);
    let e = |what: &str| {
        let what = what.to_string();
        move |err: hdf5::Error| fail(format!("cannot write {what}: {err}"))
    };
    // A new regular file (a link at the name is replaced, not followed).
    super::out_path::fresh_file(path).map_err(fail)?;
    let file = hdf5::File::create(path).map_err(e("file"))?;
    let text = |s: &str| -> Result<VarLenUnicode, IoError> {
        s.parse::<VarLenUnicode>()
            .map_err(|_| fail(format!("text `{s}` is not valid HDF5 UTF-8")))
    };
    let schema = text(FIELDS_SCHEMA)?;
    file.new_attr::<VarLenUnicode>()
        .create("schema")
        .and_then(|a| a.write_scalar(&schema))
        .map_err(e("schema"))?;
    file.new_attr::<u32>()
        .create("schema_version")
        .and_then(|a| a.write_scalar(&FIELDS_VERSION))
        .map_err(e("schema_version"))?;
    for (name, v) in [("width", width), ("cell", cell)] {
        file.new_attr::<f64>()
            .create(name)
            .and_then(|a| a.write_scalar(&v))
            .map_err(e(name))?;
    }
    file.new_dataset_builder()
        .with_data(ys)
        .create("y")
        .map_err(e("y"))?;
    file.new_dataset_builder()
        .with_data(zs)
        .create("z")
        .map_err(e("z"))?;
    let (ny, nz) = (ys.len(), zs.len());
    for f in fields {
        let grp = file.create_group(f.name).map_err(e(f.name))?;
        let description = text(f.description)?;
        grp.new_attr::<VarLenUnicode>()
            .create("description")
            .and_then(|a| a.write_scalar(&description))
            .map_err(e("description"))?;
        for (dname, data) in [("density", f.density), ("vy", f.vy), ("vz", f.vz)] {
            let arr = ndarray::ArrayView2::from_shape((nz, ny), data)
                .map_err(|err| fail(format!("{}/{dname}: {err}", f.name)))?;
            grp.new_dataset_builder()
                .with_data(arr)
                .create(dname)
                .map_err(e(dname))?;
        }
    }
    file.close().map_err(e("file"))
}
