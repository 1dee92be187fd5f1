//! `[[fluid_mesh]]`: closed triangle meshes filled with the fluid's start lattice. A mesh is
//! loaded and placed as a wall's is (scale, rotate, translate); its lattice is the one a
//! `[[fluid_block]]` spanning the mesh's bounds would get (centres at min + r + 2r i), and a
//! site is kept where the exact ray-crossing test of `wall::inside` puts it inside the mesh
//! and no wall blocks it.

use anyhow::{bail, Result};
use glam::DVec3;

use crate::scene::{FluidMeshSpec, Scene};
use crate::sph::resolution::Resolution;
use crate::wall::inside::InsideTest;
use crate::wall::topology::Topology;
use crate::wall::TriMesh;

use super::{v3, wall_name, StartFluid};

/// A fluid mesh loaded, checked closed and placed in the world.
pub struct PlacedFluidMesh {
    /// The mesh file as the scene names it, resolved: every message starts with it.
    pub label: String,
    pub mesh: TriMesh,
    pub velocity: DVec3,
}

/// Every `[[fluid_mesh]]` of `scene`, in order, loaded, checked and placed.
pub fn place_fluid_meshes(scene: &Scene) -> Result<Vec<PlacedFluidMesh>> {
    scene
        .fluid_mesh
        .iter()
        .enumerate()
        .map(|(i, spec)| place(scene, i, spec))
        .collect()
}

fn place(scene: &Scene, i: usize, spec: &FluidMeshSpec) -> Result<PlacedFluidMesh> {
    let label = scene.resolve(&spec.mesh).display().to_string();
    // the loader's errors (missing, unreadable, degenerate) already start with the file
    let mut mesh = TriMesh::load(&scene.resolve(&spec.mesh))?;
    // an open mesh has no inside to fill: name the first border edge so it can be found
    let topology = Topology::build(&mesh, &label)?;
    if let Some(e) = topology.border_edges().next() {
        let [a, b] = topology.edges()[e as usize].vertices;
        let (pa, pb) = (mesh.vertices[a as usize], mesh.vertices[b as usize]);
        bail!(
            "{label}: fluid_mesh[{i}] is open (edge ({a}, {b}) from {:?} to {:?} has only one \
             triangle); a fluid mesh must be closed to have an inside to fill",
            pa.to_array(),
            pb.to_array()
        );
    }
    mesh.transform(spec.scale, v3(spec.rotate_deg), v3(spec.translate));
    Ok(PlacedFluidMesh {
        label,
        mesh,
        velocity: v3(spec.velocity),
    })
}

/// The sites of the lattice of spacing 2r anchored at the mesh's lower bounds (min + r + 2r i,
/// as a block over those bounds), over the bounds, inside or not.
fn bounding_lattice(mesh: &TriMesh, res: &Resolution) -> impl Iterator<Item = DVec3> {
    let (lo, hi) = mesh.bounds();
    let (r, spacing) = (res.radius, res.spacing);
    // ceil: the last site may lie up to r past the bounds, where the inside test drops it
    let n = ((hi - lo) / spacing).ceil().max(DVec3::ONE).as_uvec3();
    (0..n.z).flat_map(move |k| {
        (0..n.y).flat_map(move |j| {
            (0..n.x).map(move |i| {
                lo + DVec3::splat(r) + DVec3::new(i as f64, j as f64, k as f64) * spacing
            })
        })
    })
}

/// Fills each placed mesh into `fluid`. Errors name the file: a mesh that holds no lattice
/// site, and one all of whose sites a wall blocks; a partial overlap with walls is a warning,
/// as the blocks' drops are only counted.
pub(super) fn fill_meshes(
    meshes: &[PlacedFluidMesh],
    res: &Resolution,
    fluid: &mut StartFluid,
    warnings: &mut Vec<String>,
) -> Result<()> {
    for (i, m) in meshes.iter().enumerate() {
        let inside = InsideTest::new(&m.mesh);
        let mut by_wall = vec![0usize; fluid.walls.len()];
        let mut sites = 0usize;
        for p in bounding_lattice(&m.mesh, res).filter(|&p| inside.inside_by_parity(p)) {
            sites += 1;
            if let Some(w) = fluid.add(p, m.velocity) {
                by_wall[w] += 1;
            }
        }
        let (lo, hi) = m.mesh.bounds();
        if sites == 0 {
            bail!(
                "{}: fluid_mesh[{i}] holds no particle: no site of the lattice of spacing 2r = \
                 {} m lies inside it (placed bounds {:?} .. {:?}); enlarge it (scale) or lower \
                 simulation.particle_radius",
                m.label,
                res.spacing,
                lo.to_array(),
                hi.to_array()
            );
        }
        let dropped: usize = by_wall.iter().sum();
        if dropped == 0 {
            continue;
        }
        let walls: Vec<String> = by_wall
            .iter()
            .enumerate()
            .filter(|(_, &n)| n > 0)
            .map(|(j, &n)| format!("{n} by {}", wall_name(j, &fluid.walls[j].label)))
            .collect();
        let what = format!(
            "{}: fluid_mesh[{i}] overlaps the walls: of its {sites} lattice sites {dropped} lie \
             in a wall's material (outside a container) or within its start gap ({})",
            m.label,
            walls.join(", ")
        );
        if dropped == sites {
            bail!("{what}, none is left; move it (translate) into the fluid's side of the walls");
        }
        warnings.push(format!("{what} and were dropped"));
    }
    Ok(())
}
