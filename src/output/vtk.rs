//! VTK XML UnstructuredGrid files (`.vtu`) for ParaView and anything built on VTK: one frame's
//! particles as points with one VTK_VERTEX cell each (so every representation shows them), and
//! triangle meshes (posed walls, reconstructed surfaces) as VTK_TRIANGLE cells.
//!
//! Written with `vtkio` (the version splashsurf_lib pins and re-exports, so no second copy):
//! its XML writer stores every array base64-encoded inline, uncompressed, little endian.
//!
//! Particle point data: `velocity` (3 x Float32), `density`, `pressure` (Float32) and `id`
//! (UInt32); points are Float32. Mesh points are Float64 (wall poses keep their precision).

use std::path::Path;

use anyhow::{Context, Result};
use splashsurf_lib::vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataArray, DataSet, ElementType, IOBuffer,
    UnstructuredGridPiece, Version, VertexNumbers, Vtk,
};

use super::fields::{MeshRef, ParticleFields};
use super::up_axis::UpAxis;

/// Writes one frame of particles as a `.vtu` (the path should end in `.vtu`).
pub fn write_particles_vtu(path: &Path, fields: &ParticleFields, up: UpAxis) -> Result<()> {
    fields.check()?;
    let n = fields.len();
    let flat =
        |v: &[glam::Vec3A]| -> Vec<f32> { v.iter().flat_map(|p| up.map(p.to_array())).collect() };
    let attributes = vec![
        vectors("velocity", flat(fields.velocity)),
        scalars("density", fields.density.to_vec()),
        scalars("pressure", fields.pressure.to_vec()),
        scalars("id", fields.id.to_vec()),
    ];
    let piece = UnstructuredGridPiece {
        points: IOBuffer::F32(flat(fields.position)),
        cells: Cells {
            cell_verts: VertexNumbers::XML {
                connectivity: (0..n as u64).collect(),
                offsets: (1..=n as u64).collect(),
            },
            types: vec![CellType::Vertex; n],
        },
        data: Attributes {
            point: attributes,
            cell: Vec::new(),
        },
    };
    export(path, piece)
}

/// Writes a triangle mesh as a `.vtu` with VTK_TRIANGLE cells, plus optional per-vertex
/// 3-vectors (e.g. the surface's interpolated `velocity`), mapped by `up` like the vertices.
pub fn write_mesh_vtu(
    path: &Path,
    mesh: &MeshRef,
    point_vectors: &[(&str, &[[f32; 3]])],
    up: UpAxis,
) -> Result<()> {
    mesh.check()?;
    let nv = mesh.vertices.len();
    let nt = mesh.triangles.len();
    let mut point = Vec::new();
    for (name, values) in point_vectors {
        anyhow::ensure!(
            values.len() == nv,
            "mesh point data {name} has {} values for {nv} vertices",
            values.len()
        );
        point.push(vectors(
            name,
            values.iter().flat_map(|&v| up.map(v)).collect(),
        ));
    }
    let piece = UnstructuredGridPiece {
        points: IOBuffer::F64(mesh.vertices.iter().flat_map(|&v| up.map(v)).collect()),
        cells: Cells {
            cell_verts: VertexNumbers::XML {
                connectivity: mesh
                    .triangles
                    .iter()
                    .flat_map(|t| t.map(u64::from))
                    .collect(),
                offsets: (1..=nt as u64).map(|k| 3 * k).collect(),
            },
            types: vec![CellType::Triangle; nt],
        },
        data: Attributes {
            point,
            cell: Vec::new(),
        },
    };
    export(path, piece)
}

fn vectors(name: &str, data: Vec<f32>) -> Attribute {
    Attribute::DataArray(DataArray {
        name: name.into(),
        elem: ElementType::Vectors,
        data: IOBuffer::F32(data),
    })
}

fn scalars(name: &str, data: impl Into<IOBuffer>) -> Attribute {
    Attribute::DataArray(DataArray {
        name: name.into(),
        elem: ElementType::Scalars {
            num_comp: 1,
            lookup_table: None,
        },
        data: data.into(),
    })
}

fn export(path: &Path, piece: UnstructuredGridPiece) -> Result<()> {
    let vtk = Vtk {
        version: Version::new_xml(1, 0),
        byte_order: ByteOrder::LittleEndian,
        title: String::new(),
        file_path: None,
        data: DataSet::inline(piece),
    };
    vtk.export(path)
        .with_context(|| format!("cannot write {}", path.display()))
}
