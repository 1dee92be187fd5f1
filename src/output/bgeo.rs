//! Houdini geometry per frame: the classic binary `.bgeo` (magic `Bgeo`, version 5), which
//! Houdini's File SOP reads, as `.bgeo` or gzip-compressed `.bgeo.gz`.
//!
//! splashsurf_lib's `particles_to_bgeo` writes positions only, but its lower-level
//! `write_bgeo_file` writes any point attribute given in a `BgeoFile`, so this module builds
//! that struct itself and uses splashsurf's encoder: point attributes `v` (vector, 3 floats:
//! Houdini's velocity name, so motion blur and advection pick it up), `density`, `pressure`
//! (float) and `id` (int, Houdini's particle id name). Positions are stored as Houdini's
//! homogeneous P (x, y, z, w = 1). No primitives are written: Houdini loads the points alone.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use anyhow::{bail, Context, Result};
use splashsurf_lib::io::bgeo_format::{
    write_bgeo_file, AttribDefinition, AttributeStorage, BgeoAttributeType, BgeoFile, BgeoHeader,
};

use super::fields::ParticleFields;
use super::up_axis::UpAxis;

/// Writes one frame as classic bgeo; gzip-compressed when the path ends in `.gz`.
pub fn write_particles_bgeo(path: &Path, fields: &ParticleFields, up: UpAxis) -> Result<()> {
    fields.check()?;
    let n = fields.len();
    let Ok(num_points) = i32::try_from(n) else {
        bail!("{n} particles are too many for bgeo (at most {})", i32::MAX);
    };
    let mut ids = Vec::with_capacity(n);
    for &id in fields.id {
        let Ok(id) = i32::try_from(id) else {
            bail!("particle id {id} does not fit bgeo's 32-bit signed int attribute");
        };
        ids.push(id);
    }
    let flat =
        |v: &[glam::Vec3A]| -> Vec<f32> { v.iter().flat_map(|p| up.map(p.to_array())).collect() };
    let attribute = |name: &str, size: usize, attr_type| AttribDefinition {
        name: name.into(),
        size,
        attr_type,
        default_values: vec![0; size],
    };
    let attribute_definitions = vec![
        attribute("v", 3, BgeoAttributeType::Vector),
        attribute("density", 1, BgeoAttributeType::Float),
        attribute("pressure", 1, BgeoAttributeType::Float),
        attribute("id", 1, BgeoAttributeType::Int),
    ];
    let attribute_data = vec![
        (
            "v".into(),
            AttributeStorage::Vector(3, flat(fields.velocity)),
        ),
        (
            "density".into(),
            AttributeStorage::Float(fields.density.to_vec()),
        ),
        (
            "pressure".into(),
            AttributeStorage::Float(fields.pressure.to_vec()),
        ),
        ("id".into(), AttributeStorage::Int(ids)),
    ];
    let bgeo = BgeoFile {
        header: BgeoHeader {
            magic_bytes: *b"Bgeo",
            version_char: b'V',
            version: 5,
            num_points,
            num_prims: 0,
            num_point_groups: 0,
            num_prim_groups: 0,
            num_point_attrib: attribute_definitions.len() as i32,
            num_vertex_attrib: 0,
            num_prim_attrib: 0,
            num_attrib: 0,
        },
        positions: AttributeStorage::Vector(3, flat(fields.position)),
        weights: AttributeStorage::Float(vec![1.0; n]),
        attribute_definitions,
        attribute_data,
    };
    let file = File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let gzip = path.extension().is_some_and(|e| e == "gz");
    write_bgeo_file(&bgeo, BufWriter::new(file), gzip)
        .with_context(|| format!("cannot write {}", path.display()))
}
