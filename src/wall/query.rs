//! The discrete boundary a particle queries: nearest voxel and its plane (SPEC sec. 4.3,
//! eq. 15), and the exact first crossing of a motion segment with the original mesh, the
//! no-penetration guard's safety net (sec. 8).

use std::mem::size_of;
use std::ops::ControlFlow;

use glam::{DVec3, I64Vec3, IVec3, Vec3A};
use rayon::prelude::*;
use rustc_hash::{FxHashMap, FxHashSet};

use super::mesh::{MeshError, TriMesh};
use super::topology::Topology;
use super::voxelizer::{
    cell_key, cell_of_key, clip_segment, closest_point_on_triangle, voxelize, Grid, Voxel,
    Voxelization, CELL_LIMIT,
};
use super::{weights, Crossing, WallKind, WallSample};

/// A wall mesh turned into voxels with planes, in the mesh's own (body) frame.
#[derive(Clone, Debug)]
pub struct DiscreteBoundary {
    mesh: TriMesh,
    topology: Topology,
    kind: WallKind,
    grid: Grid,
    reach: f64,
    voxelization: Voxelization,
    voxel_of_cell: FxHashMap<u64, u32>,
    candidates: CandidateLists,
    /// Closed bounds of all voxels: crossing segments are clipped to them.
    voxel_bounds: (DVec3, DVec3),
}

/// The wall weights a particle's density pass and pressure force need: one plane's
/// ([`WallWeights::of_plane`]) or a blend of several ([`DiscreteBoundary::smooth_weights`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallWeights {
    /// Wall density weight F_rho (kg/m^3).
    pub density: f32,
    /// Its gradient with respect to the particle's position.
    pub density_grad: Vec3A,
    /// The wall's share of the isotropic gradient moment.
    pub moment: f32,
}

impl WallWeights {
    /// One plane's weights at signed distance `d` along its normal `n`: SPEC's sec. 3 values.
    pub fn of_plane(d: f32, n: Vec3A, h: f32, rho0: f32) -> WallWeights {
        let alpha = d / h;
        WallWeights {
            density: weights::density(alpha, rho0),
            density_grad: n * (weights::density_slope(alpha, rho0) / h),
            moment: weights::gradient_moment(alpha),
        }
    }
}

/// The voxel nearest to a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NearestVoxel {
    pub voxel: u32,
    /// `p.distance_squared(centre)`, in f32.
    pub distance_squared: f32,
    /// How many candidates the search looked at (for statistics).
    pub candidates_scanned: u32,
}

impl DiscreteBoundary {
    /// Builds the discrete boundary of `mesh` on a grid of cell size `voxel_size` (a).
    ///
    /// `kind`: `Solid` uses the mesh as oriented (normals into the fluid), `Container` inverts
    /// it, `Shell` makes face and interior edge and vertex planes two-sided. Solids and
    /// containers need a closed mesh. `k` (in [0, 1)) scales the edge and vertex offsets;
    /// `reach` is the distance beyond which a particle feels no wall (the solver passes h + a).
    /// `label` names the mesh in errors.
    pub fn build(
        mesh: &TriMesh,
        kind: WallKind,
        voxel_size: f64,
        k: f64,
        reach: f64,
        label: &str,
    ) -> Result<DiscreteBoundary, MeshError> {
        let invalid = |message: String| MeshError::InvalidParameter {
            label: label.to_string(),
            message,
        };
        if !(voxel_size.is_finite() && voxel_size > 0.0) {
            return Err(invalid(format!("voxel size {voxel_size} must be positive")));
        }
        if !(k.is_finite() && (0.0..1.0).contains(&k)) {
            return Err(invalid(format!("k = {k} must lie in [0, 1)")));
        }
        if !(reach.is_finite() && reach > 0.0) {
            return Err(invalid(format!("reach {reach} must be positive")));
        }
        let mut mesh = mesh.clone();
        if kind == WallKind::Container {
            mesh.invert();
        }
        let topology = Topology::build(&mesh, label)?;
        if kind != WallKind::Shell {
            if let Some(e) = topology.border_edges().next() {
                let vertices = topology.edges()[e as usize].vertices;
                return Err(MeshError::OpenMesh {
                    label: label.to_string(),
                    edge: [vertices[0].min(vertices[1]), vertices[0].max(vertices[1])],
                    at: vertices.map(|v| mesh.vertices[v as usize]),
                    wall: if kind == WallKind::Solid {
                        "solid"
                    } else {
                        "container"
                    },
                });
            }
        }
        let (lo, hi) = mesh.bounds();
        let extent_cells = lo.abs().max(hi.abs()).max_element() / voxel_size + reach / voxel_size;
        if extent_cells + 4.0 >= CELL_LIMIT as f64 {
            return Err(invalid(format!(
                "the mesh and its reach extend {extent_cells:.0} voxels of size {voxel_size} from \
                 the origin, more than the {CELL_LIMIT} supported"
            )));
        }

        let grid = Grid {
            cell_size: voxel_size,
        };
        let voxelization = voxelize(
            &mesh,
            &topology,
            grid,
            k * voxel_size,
            kind == WallKind::Shell,
        );
        let voxels = &voxelization.voxels;
        let voxel_of_cell: FxHashMap<u64, u32> = voxels
            .iter()
            .enumerate()
            .filter_map(|(j, v)| cell_key(v.cell).map(|key| (key, j as u32)))
            .collect();
        let candidates = CandidateLists::build(voxels, &voxel_of_cell, grid, reach);
        let (cell_lo, cell_hi) = voxels.iter().fold((IVec3::MAX, IVec3::MIN), |(lo, hi), v| {
            (lo.min(v.cell), hi.max(v.cell))
        });
        let margin = 1e-9 * voxel_size;
        let voxel_bounds = (
            cell_lo.as_dvec3() * voxel_size - margin,
            (cell_hi + 1).as_dvec3() * voxel_size + margin,
        );
        Ok(DiscreteBoundary {
            mesh,
            topology,
            kind,
            grid,
            reach,
            voxelization,
            voxel_of_cell,
            candidates,
            voxel_bounds,
        })
    }

    /// The wall seen from `p` (eq. 15): the voxel j whose centre is nearest to `p` (Euclidean,
    /// f32; equal distances go to the lowest voxel index) gives `d = (p - r_j) . n_j + d_j` and
    /// `n_j`. `None` when that centre is farther than the reach (`distance_squared > r * r`,
    /// `r = reach() as f32`). Exact: the same answer as scanning all voxels.
    pub fn query(&self, p: Vec3A) -> Option<WallSample> {
        let nearest = self.nearest_voxel(p)?;
        let voxel = &self.voxelization.voxels[nearest.voxel as usize];
        Some(WallSample {
            d: (p - voxel.centre).dot(voxel.normal) + voxel.d,
            normal: voxel.normal,
            two_sided: voxel.two_sided,
            fills: voxel.fills,
        })
    }

    /// The wall weights at `p` that the density pass needs, continuous across the voxels'
    /// plane switches: for each of the 8 voxel-grid cell centres around `p`, the plane of its
    /// nearest voxel (a voxel's own centre: that voxel) gives the density
    /// weight F_rho (eq. 10) and the gradient moment at `p`; these are blended trilinearly.
    /// Where the planes agree (along a face) this is SPEC's one-plane value; where they differ
    /// (at edges and vertices) the nearest-voxel rule jumps, by 0.087 rho0 at a 90 degree
    /// valley, while this ramps over one voxel. `None` when no centre around `p` has a voxel
    /// within reach.
    pub fn smooth_weights(&self, p: Vec3A, h: f32, rho0: f32) -> Option<WallWeights> {
        let a = self.grid.cell_size as f32;
        let u = p / a - 0.5;
        let base = u.floor();
        let t = u - base;
        // voxel j's plane seen from p: signed distance and normal, a shell's turned to p's side
        let seen = |j: u32| {
            let v = &self.voxelization.voxels[j as usize];
            let d = (p - v.centre).dot(v.normal) + v.d;
            if v.two_sided && d < 0.0 {
                (-d, -v.normal)
            } else {
                (d, v.normal)
            }
        };
        if let Some(j) = self.candidates.uniform_plane(base.as_ivec3()) {
            let (d, n) = seen(j);
            return Some(WallWeights::of_plane(d, n, h, rho0));
        }
        // distinct planes seen from p (d, n) with their summed trilinear weight and its
        // gradient (several centres often share a plane: evaluated once)
        let mut planes = [(0.0, Vec3A::ZERO, 0.0, Vec3A::ZERO); 8];
        let mut count = 0;
        for corner in 0..8 {
            let bit = Vec3A::new(
                (corner & 1) as f32,
                ((corner >> 1) & 1) as f32,
                ((corner >> 2) & 1) as f32,
            );
            let Some(j) = self.candidates.nearest_to_centre((base + bit).as_ivec3()) else {
                continue;
            };
            let (d, n) = seen(j);
            // trilinear weight (t or 1 - t per axis) and its gradient
            let sign = 2.0 * bit - Vec3A::ONE;
            let w = Vec3A::ONE - bit + t * sign;
            let dw = sign / a;
            let weight = w.x * w.y * w.z;
            let dweight = Vec3A::new(dw.x * w.y * w.z, w.x * dw.y * w.z, w.x * w.y * dw.z);
            let same = |q: &&mut (f32, Vec3A, f32, Vec3A)| {
                (q.0 - d).abs() <= 1e-6 * h && q.1.dot(n) > 1.0 - 1e-6
            };
            match planes[..count].iter_mut().find(same) {
                Some(q) => (q.2, q.3) = (q.2 + weight, q.3 + dweight),
                None => {
                    planes[count] = (d, n, weight, dweight);
                    count += 1;
                }
            }
        }
        (count > 0).then(|| {
            let mut blend = WallWeights::default();
            for &(d, n, weight, dweight) in &planes[..count] {
                let one = WallWeights::of_plane(d, n, h, rho0);
                blend.density += weight * one.density;
                blend.density_grad += one.density_grad * weight + dweight * one.density;
                blend.moment += weight * one.moment;
            }
            blend
        })
    }

    /// The voxel [`DiscreteBoundary::query`] uses for `p`, if within reach.
    pub fn nearest_voxel(&self, p: Vec3A) -> Option<NearestVoxel> {
        self.candidates.nearest(&self.voxelization.voxels, p)
    }

    /// The original mesh's surface near `p`: its distance and the unit direction from the
    /// closest surface point towards `p`, when that distance is below `max_dist`. `max_dist`
    /// must not exceed the voxel size: then every triangle that close overlaps one of the
    /// (at most 8) cells the ball of radius `max_dist` around `p` touches, and those are voxels.
    pub fn surface_near(&self, p: Vec3A, max_dist: f32) -> Option<(f32, Vec3A)> {
        debug_assert!(max_dist as f64 <= self.grid.cell_size);
        let x = p.as_dvec3();
        let r = max_dist as f64;
        let (lo, hi) = (self.grid.cell_of(x - r), self.grid.cell_of(x + r));
        let mut best: Option<(f64, DVec3)> = None;
        for z in lo.z..=hi.z {
            for y in lo.y..=hi.y {
                for cx in lo.x..=hi.x {
                    let voxel =
                        cell_key(IVec3::new(cx, y, z)).and_then(|k| self.voxel_of_cell.get(&k));
                    for &t in voxel.map_or(&[][..], |&v| self.voxel_triangles(v)) {
                        let q = closest_point_on_triangle(x, &self.mesh.corners(t));
                        let d2 = x.distance_squared(q);
                        if best.is_none_or(|(b, _)| d2 < b) {
                            best = Some((d2, q));
                        }
                    }
                }
            }
        }
        let (d2, q) = best?;
        let dist = d2.sqrt();
        (dist < r && dist > 0.0).then(|| (dist as f32, ((x - q) / dist).as_vec3a()))
    }

    /// First point where the segment `a -> b` passes through a triangle of the mesh into the
    /// wall: from the triangle's front (the fluid side its normal points to, or its plane) to
    /// strictly behind it; for a shell, from either side (strictly off the plane) to the other
    /// side or onto the triangle. A segment that starts on the surface and leaves it is no
    /// crossing, so a particle stopped on a wall can move away again. Triangles are closed,
    /// with a relative tolerance so that a hit on an edge shared by two triangles is never lost
    /// to rounding. `normal` is the triangle's unit normal turned towards `a`; equal `t` go to
    /// the lowest triangle index. Walks the cells the segment passes through: every cell a triangle
    /// touches is a voxel listing it.
    pub fn first_crossing(&self, a: Vec3A, b: Vec3A) -> Option<Crossing> {
        let (a, b) = (a.as_dvec3(), b.as_dvec3());
        if !(a.is_finite() && b.is_finite()) {
            return None;
        }
        let direction = b - a;
        let (lo, hi) = self.voxel_bounds;
        let (t_start, t_end) = clip_segment(a, direction, lo, hi)?;
        let mut best: Option<(f64, u32)> = None;
        let two_sided = self.kind == WallKind::Shell;
        walk_cells(self.grid, a, direction, t_start, t_end, |cell, t_enter| {
            if best.is_some_and(|(t, _)| t < t_enter) {
                return ControlFlow::Break(());
            }
            let voxel = cell_key(cell).and_then(|key| self.voxel_of_cell.get(&key));
            for &triangle in voxel.map_or(&[][..], |&v| self.voxel_triangles(v)) {
                let corners = self.mesh.corners(triangle);
                let Some(t) = segment_enters_triangle(a, direction, &corners, two_sided) else {
                    continue;
                };
                if best.is_none_or(|(bt, btri)| t < bt || (t == bt && triangle < btri)) {
                    best = Some((t, triangle));
                }
            }
            ControlFlow::Continue(())
        });
        best.map(|(t, triangle)| {
            let normal = self.mesh.triangle_normal(triangle);
            let towards_a = if normal.dot(direction) > 0.0 {
                -normal
            } else {
                normal
            };
            Crossing {
                t: t as f32,
                normal: towards_a.as_vec3a(),
            }
        })
    }

    pub fn voxel_count(&self) -> usize {
        self.voxelization.voxels.len()
    }

    /// All voxels, sorted by cell (z, then y, then x).
    pub fn voxels(&self) -> &[Voxel] {
        &self.voxelization.voxels
    }

    /// Triangles overlapping voxel `j`.
    pub fn voxel_triangles(&self, j: u32) -> &[u32] {
        let offsets = &self.voxelization.triangle_offsets;
        let range = offsets[j as usize] as usize..offsets[j as usize + 1] as usize;
        &self.voxelization.triangles[range]
    }

    pub fn reach(&self) -> f64 {
        self.reach
    }

    pub fn voxel_size(&self) -> f64 {
        self.grid.cell_size
    }

    pub fn kind(&self) -> WallKind {
        self.kind
    }

    /// The mesh the boundary was built from, inverted for a container.
    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }

    pub fn topology(&self) -> &Topology {
        &self.topology
    }

    pub fn is_closed(&self) -> bool {
        self.topology.is_closed()
    }

    /// Number of query cells with a candidate list.
    pub fn query_cell_count(&self) -> usize {
        self.candidates.offsets.len() - 1
    }

    /// Total entries of all candidate lists.
    pub fn candidate_entries(&self) -> usize {
        self.candidates.voxels.len()
    }

    /// Heap bytes of the voxels, their triangle lists, the cell maps and the candidate lists
    /// (the mesh copy and topology not included).
    pub fn heap_bytes(&self) -> usize {
        let v = &self.voxelization;
        vec_bytes(&v.voxels)
            + vec_bytes(&v.triangle_offsets)
            + vec_bytes(&v.triangles)
            + map_bytes(&self.voxel_of_cell)
            + self.candidates.list_of_cell.heap_bytes()
            + vec_bytes(&self.candidates.offsets)
            + vec_bytes(&self.candidates.uniform_stencil)
            + vec_bytes(&self.candidates.voxels)
    }
}

fn vec_bytes<T>(v: &Vec<T>) -> usize {
    v.capacity() * size_of::<T>()
}

/// Buckets plus one control byte each (hashbrown's layout).
fn map_bytes<K, V>(m: &FxHashMap<K, V>) -> usize {
    m.capacity() * (size_of::<(K, V)>() + 1)
}

/// For every query cell c (grid cell within reach of some voxel, allowing for the cell's
/// size), the voxels that can be nearest to a point of c, sorted by distance to c's centre.
///
/// A point p of c is at most rho = sqrt(3) a / 2 from c, so its nearest voxel is within
/// D_c + rho of p and D_c + 2 rho of c (D_c: c to its nearest voxel centre), and matters only
/// if within reach + rho of c. Voxel centres are cell centres, so all of this is exact lattice
/// arithmetic. A candidate that a nearer one beats over the whole cell is dropped.
#[derive(Clone, Debug)]
struct CandidateLists {
    /// Query cell -> list index.
    list_of_cell: CellIndex,
    /// List i is `voxels[offsets[i]..offsets[i + 1]]`.
    offsets: Vec<u32>,
    voxels: Vec<u32>,
    cell_size: f32,
    inv_cell_size: f32,
    /// Added to |p - c| in the scan's stopping bound to absorb f32 rounding (length units).
    stop_slack: f32,
    reach_squared: f32,
    /// Per list: the 8 query cells from this one to +1 on each axis have centres whose nearest
    /// voxels share one plane (so a particle amid those centres sees that plane alone).
    uniform_stencil: Vec<bool>,
}

/// Query cells are indexed by a dense array over their bounding box when that has at most this
/// many cells per query cell (4 bytes each, against about 20-30 for a hash map entry).
const DENSE_FACTOR: usize = 8;

/// Query cell -> index of its candidate list. Box tanks and compact meshes fill much of their
/// bounding box with query cells, and a dense array is then both smaller and faster (no hashing,
/// neighbouring cells close in memory) than a hash map; sparse layouts (a long diagonal mesh)
/// keep the map.
#[derive(Clone, Debug)]
enum CellIndex {
    /// `lists[(z * dims.y + y) * dims.x + x]` for cell `min + (x, y, z)`; `u32::MAX`: none.
    Dense {
        min: IVec3,
        dims: IVec3,
        lists: Vec<u32>,
    },
    Sparse(FxHashMap<u64, u32>),
}

impl CellIndex {
    /// Index for sorted, distinct cell `keys`, list i belonging to `keys[i]`.
    fn new(keys: &[u64], dense_factor: usize) -> CellIndex {
        let cells: Vec<IVec3> = keys.iter().map(|&k| cell_of_key(k)).collect();
        let (min, max) = cells.iter().fold((IVec3::MAX, IVec3::MIN), |(lo, hi), &c| {
            (lo.min(c), hi.max(c))
        });
        let dims = (max - min + 1).max(IVec3::ZERO);
        let volume = dims.as_i64vec3().element_product() as u64;
        if volume > 0 && volume <= (dense_factor * cells.len()) as u64 {
            let mut lists = vec![u32::MAX; volume as usize];
            let d = dims.as_i64vec3();
            for (i, &c) in cells.iter().enumerate() {
                let q = (c - min).as_i64vec3();
                lists[((q.z * d.y + q.y) * d.x + q.x) as usize] = i as u32;
            }
            return CellIndex::Dense { min, dims, lists };
        }
        CellIndex::Sparse(
            keys.iter()
                .enumerate()
                .map(|(i, &key)| (key, i as u32))
                .collect(),
        )
    }

    fn get(&self, cell: IVec3) -> Option<u32> {
        match self {
            CellIndex::Dense { min, dims, lists } => {
                // in i64: a far point's cell may sit at the ends of the i32 range
                let q = cell.as_i64vec3() - min.as_i64vec3();
                let d = dims.as_i64vec3();
                if q.cmplt(I64Vec3::ZERO).any() || q.cmpge(d).any() {
                    return None;
                }
                let i = lists[((q.z * d.y + q.y) * d.x + q.x) as usize];
                (i != u32::MAX).then_some(i)
            }
            CellIndex::Sparse(map) => map.get(&cell_key(cell)?).copied(),
        }
    }

    fn heap_bytes(&self) -> usize {
        match self {
            CellIndex::Dense { lists, .. } => vec_bytes(lists),
            CellIndex::Sparse(map) => map_bytes(map),
        }
    }
}

/// Candidates are checked for domination against this many nearest ones.
const DOMINATION_REFERENCES: usize = 4;

impl CandidateLists {
    fn build(
        voxels: &[Voxel],
        voxel_of_cell: &FxHashMap<u64, u32>,
        grid: Grid,
        reach: f64,
    ) -> CandidateLists {
        let reach_cells = reach / grid.cell_size;
        let max_coordinate = voxels
            .iter()
            .map(|v| v.cell.abs().max_element())
            .max()
            .unwrap_or(0) as f64;
        // Half-size of the cell a query point is taken to lie in, in cells: widened so that f32
        // rounding (of the point's cell, the voxel centres and the distances, all growing with
        // the coordinates' magnitude) cannot make a dropped voxel the nearest.
        let half = 0.5 + 1e-3 + (max_coordinate + reach_cells + 2.0) * 2f64.powi(-18);
        let rho = 3f64.sqrt() * half;
        let cap = reach_cells + rho;
        let offsets = lattice_offsets(cap);
        let cells = query_cells(voxels, &offsets);

        let lists: Vec<Vec<u32>> = cells
            .par_iter()
            .map(|&key| {
                let cell = cell_of_key(key);
                let mut found: Vec<(IVec3, u32)> = Vec::new();
                let mut limit = cap * cap;
                for &(offset, r2) in &offsets {
                    if r2 as f64 > limit {
                        break;
                    }
                    let Some(&v) = cell_key(cell + offset).and_then(|k| voxel_of_cell.get(&k))
                    else {
                        continue;
                    };
                    if found.is_empty() {
                        limit = limit.min(((r2 as f64).sqrt() + 2.0 * rho).powi(2));
                    }
                    found.push((offset, v));
                }
                let references = &found[..found.len().min(DOMINATION_REFERENCES)];
                found
                    .iter()
                    .filter(|&&(offset, _)| {
                        !references
                            .iter()
                            .any(|&(nearer, _)| dominates(nearer, offset, half))
                    })
                    .map(|&(_, v)| v)
                    .collect()
            })
            .collect();

        let mut list_offsets = Vec::with_capacity(lists.len() + 1);
        list_offsets.push(0u32);
        let mut flat = Vec::with_capacity(lists.iter().map(Vec::len).sum());
        for list in &lists {
            flat.extend_from_slice(list);
            list_offsets.push(flat.len() as u32);
        }
        let list_of_cell = CellIndex::new(&cells, DENSE_FACTOR);
        let first = |cell: IVec3| {
            let list = list_of_cell.get(cell)? as usize;
            (list_offsets[list] < list_offsets[list + 1]).then(|| flat[list_offsets[list] as usize])
        };
        let uniform_stencil = cells
            .par_iter()
            .map(|&key| {
                let cell = cell_of_key(key);
                let Some(own) = first(cell) else {
                    return false;
                };
                (1..8).all(|c| {
                    let corner = cell + IVec3::new(c & 1, (c >> 1) & 1, (c >> 2) & 1);
                    first(corner)
                        .is_some_and(|v| coplanar(&voxels[v as usize], &voxels[own as usize]))
                })
            })
            .collect();
        let reach = reach as f32;
        CandidateLists {
            list_of_cell,
            offsets: list_offsets,
            voxels: flat,
            cell_size: grid.cell_size as f32,
            inv_cell_size: (1.0 / grid.cell_size) as f32,
            stop_slack: ((half - 0.5) * grid.cell_size) as f32,
            reach_squared: reach * reach,
            uniform_stencil,
        }
    }

    /// The voxel nearest to the centre of `cell` (a query cell: one within reach of a voxel),
    /// the first of its candidates: they come sorted by their distance from the centre. Equal
    /// distances go to the lower (z, y, x) offset, not the lower voxel index as in `nearest`;
    /// either is a fixed choice per cell.
    /// The voxel of `cell`'s centre when the 8-cell stencil from `cell` is uniform.
    fn uniform_plane(&self, cell: IVec3) -> Option<u32> {
        let list = self.list_of_cell.get(cell)? as usize;
        self.uniform_stencil[list].then(|| self.voxels[self.offsets[list] as usize])
    }

    fn nearest_to_centre(&self, cell: IVec3) -> Option<u32> {
        let list = self.list_of_cell.get(cell)? as usize;
        (self.offsets[list] < self.offsets[list + 1])
            .then(|| self.voxels[self.offsets[list] as usize])
    }

    fn nearest(&self, voxels: &[Voxel], p: Vec3A) -> Option<NearestVoxel> {
        if !p.is_finite() {
            return None;
        }
        let cell = (p * self.inv_cell_size).floor();
        // Cells beyond the packable range are farther than the reach from every voxel.
        let list = self.list_of_cell.get(cell.as_ivec3())?;
        let centre = (cell + 0.5) * self.cell_size;
        let range = self.offsets[list as usize] as usize..self.offsets[list as usize + 1] as usize;
        let mut best = NearestVoxel {
            voxel: u32::MAX,
            distance_squared: f32::INFINITY,
            candidates_scanned: 0,
        };
        // |r - p| >= |r - c| - |p - c|, and candidates come sorted by |r - c|: once that bound
        // exceeds the best distance, no later candidate can be nearer.
        let from_centre = p.distance(centre) + self.stop_slack;
        let mut stop_squared = f32::INFINITY;
        for &v in &self.voxels[range] {
            let r = voxels[v as usize].centre;
            if r.distance_squared(centre) > stop_squared {
                break;
            }
            best.candidates_scanned += 1;
            let d2 = p.distance_squared(r);
            if d2 < best.distance_squared || (d2 == best.distance_squared && v < best.voxel) {
                best.voxel = v;
                best.distance_squared = d2;
                stop_squared = (d2.sqrt() + from_centre).powi(2);
            }
        }
        (best.distance_squared <= self.reach_squared).then_some(best)
    }
}

/// Whether two voxels' planes are the same plane (up to f32 rounding of their offsets), with
/// the same sidedness.
fn coplanar(a: &Voxel, b: &Voxel) -> bool {
    let offset = |v: &Voxel| v.centre.dot(v.normal) - v.d;
    let scale = 1e-6 * (1.0 + a.centre.abs().max_element() + b.centre.abs().max_element());
    a.two_sided == b.two_sided
        && a.normal.dot(b.normal) > 1.0 - 1e-6
        && (offset(a) - offset(b)).abs() <= scale
}

/// Whether the voxel at lattice offset `nearer` is strictly nearer than the one at `farther`
/// to every point of the cube of half-size `half` around the origin: the difference of
/// squared distances, linear in the point, is smallest at a corner.
fn dominates(nearer: IVec3, farther: IVec3, half: f64) -> bool {
    let w = (farther - nearer).as_dvec3();
    let gap = farther.as_dvec3().length_squared() - nearer.as_dvec3().length_squared();
    gap - 2.0 * half * w.abs().element_sum() > 0.0
}

/// Integer offsets within `radius`, with their squared length, sorted by (length, z, y, x).
fn lattice_offsets(radius: f64) -> Vec<(IVec3, i32)> {
    let n = radius.ceil() as i32;
    let mut offsets = Vec::new();
    for z in -n..=n {
        for y in -n..=n {
            for x in -n..=n {
                let r2 = x * x + y * y + z * z;
                if r2 as f64 <= radius * radius {
                    offsets.push((IVec3::new(x, y, z), r2));
                }
            }
        }
    }
    offsets.sort_by_key(|&(o, r2)| (r2, o.z, o.y, o.x));
    offsets
}

/// Keys of all cells within the offsets' radius of some voxel, sorted. Voxels come sorted by
/// cell, so each chunk covers a compact region and deduplicates most of its cells locally.
fn query_cells(voxels: &[Voxel], offsets: &[(IVec3, i32)]) -> Vec<u64> {
    let mut keys: Vec<u64> = voxels
        .par_chunks(256)
        .flat_map_iter(|chunk| {
            let mut set = FxHashSet::default();
            for v in chunk {
                set.extend(offsets.iter().filter_map(|&(o, _)| cell_key(v.cell + o)));
            }
            set.into_iter()
        })
        .collect();
    keys.par_sort_unstable();
    keys.dedup();
    keys
}

/// Visits the cells the segment `origin + t direction`, t in [t_start, t_end], passes through,
/// in order, with the parameter where each is entered (3D DDA, Amanatides & Woo 1987).
///
/// Where the segment passes through a cell edge or corner, the cells it only touches there are
/// not visited: the touching points also belong to the (closed) visited cells. Where rounding
/// misorders two steps, the cell skipped holds the segment only within ~1e-16 of a visited
/// cell, and the voxelizer's widened cells
/// ([`CELL_WIDENING`](super::voxelizer::CELL_WIDENING)) list every triangle there in the
/// visited cell as well.
fn walk_cells(
    grid: Grid,
    origin: DVec3,
    direction: DVec3,
    t_start: f64,
    t_end: f64,
    mut visit: impl FnMut(IVec3, f64) -> ControlFlow<()>,
) {
    let a = grid.cell_size;
    let mut cell = grid.cell_of(origin + direction * t_start);
    let last = grid.cell_of(origin + direction * t_end);
    let mut step = IVec3::ZERO;
    let mut t_next = DVec3::INFINITY;
    let mut t_delta = DVec3::INFINITY;
    for i in 0..3 {
        if direction[i] != 0.0 {
            step[i] = direction[i].signum() as i32;
            let boundary = (cell[i] + (step[i] > 0) as i32) as f64 * a;
            t_next[i] = (boundary - origin[i]) / direction[i];
            t_delta[i] = a / direction[i].abs();
        }
    }
    let mut t = t_start;
    // Bounded by the cell distance covered (plus a few for rounding at the ends).
    for _ in 0..(last - cell).abs().element_sum() + 4 {
        if visit(cell, t).is_break() {
            return;
        }
        let axis = t_next.min_position();
        t = t_next[axis];
        if t > t_end {
            return;
        }
        cell[axis] += step[axis];
        t_next[axis] += t_delta[axis];
    }
}

/// Parameter t in [0, 1] where `origin + t direction` enters the wall through the closed
/// triangle (see [`DiscreteBoundary::first_crossing`] for which side changes count).
fn segment_enters_triangle(
    origin: DVec3,
    direction: DVec3,
    tri: &[DVec3; 3],
    two_sided: bool,
) -> Option<f64> {
    let n = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
    let da = (origin - tri[0]).dot(n);
    let db = (origin + direction - tri[0]).dot(n);
    let enters = if two_sided {
        (da > 0.0 && db <= 0.0) || (da < 0.0 && db >= 0.0)
    } else {
        da >= 0.0 && db < 0.0
    };
    if !enters {
        return None;
    }
    let t = da / (da - db);
    let x = origin + direction * t;
    // Inside the closed triangle: the point is on the inner side of all three edges, up to a
    // tolerance relative to the triangle's size (|n|^2 = (2 area)^2).
    let tolerance = -1e-9 * n.length_squared();
    let inside = (0..3).all(|k| {
        let (p, q) = (tri[k], tri[(k + 1) % 3]);
        (q - p).cross(x - p).dot(n) >= tolerance
    });
    inside.then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The dense and the hashed cell index answer alike, inside, around and far outside the
    /// cells' bounds.
    #[test]
    fn dense_and_sparse_cell_indices_agree() {
        let mut keys: Vec<u64> = (0..2000i32)
            .filter_map(|k| cell_key(IVec3::new(k % 17 - 8, (k / 17) % 13 - 3, k / 221 - 20)))
            .filter(|key| key % 3 != 0)
            .collect();
        keys.sort_unstable();
        keys.dedup();
        let dense = CellIndex::new(&keys, 8);
        let sparse = CellIndex::new(&keys, 0);
        assert!(matches!(dense, CellIndex::Dense { .. }));
        assert!(matches!(sparse, CellIndex::Sparse(_)));
        let mut probes: Vec<IVec3> = Vec::new();
        for x in -10..10 {
            for y in -5..12 {
                for z in -22..-8 {
                    probes.push(IVec3::new(x, y, z));
                }
            }
        }
        probes.extend([IVec3::MAX, IVec3::MIN, IVec3::new(i32::MAX, 0, -20)]);
        let mut found = 0;
        for c in probes {
            assert_eq!(dense.get(c), sparse.get(c), "cell {c}");
            found += dense.get(c).is_some() as usize;
        }
        assert!(found > 1000, "{found}");
    }
}
