//! Mesh connectivity the planes need (SPEC sec. 6): unique edges with their one or two
//! triangles, and each vertex's triangles in cyclic order. Building it is also where
//! non-manifold and inconsistently oriented meshes are rejected.

use std::collections::hash_map::Entry;

use rustc_hash::FxHashMap;

use super::mesh::{MeshError, TriMesh};

/// Faces whose unit normals agree this closely count as coplanar.
pub const COPLANAR_DOT: f64 = 1.0 - 1e-9;

/// One triangle on one side of an edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EdgeSide {
    pub triangle: u32,
    /// The triangle's vertex that is not on the edge.
    pub opposite: u32,
}

/// An undirected edge. `first.triangle` traverses it from `vertices[0]` to `vertices[1]`;
/// `second`, if any, traverses it the other way (consistent orientation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Edge {
    pub vertices: [u32; 2],
    pub first: EdgeSide,
    /// `None` on the border of an open mesh.
    pub second: Option<EdgeSide>,
}

impl Edge {
    pub fn is_border(&self) -> bool {
        self.second.is_none()
    }

    /// Sorted vertex pair, as error messages print it.
    fn sorted(&self) -> [u32; 2] {
        let [a, b] = self.vertices;
        [a.min(b), a.max(b)]
    }
}

/// The triangles around one vertex.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fan<'a> {
    /// In cyclic order: consecutive triangles share an edge, and the order turns
    /// counter-clockwise about the normals. An open fan starts and ends at a border edge.
    pub triangles: &'a [u32],
    /// True on the border of an open mesh (the fan does not close).
    pub is_border: bool,
}

#[derive(Clone, Debug)]
pub struct Topology {
    edges: Vec<Edge>,
    /// Edge ids of each triangle's sides (a, b), (b, c), (c, a).
    triangle_edges: Vec<[u32; 3]>,
    fan_offsets: Vec<u32>,
    fan_triangles: Vec<u32>,
    vertex_on_border: Vec<bool>,
}

/// Position of `v` among the corners of `triangle` (the caller knows it is there).
pub fn corner_of(triangle: [u32; 3], v: u32) -> usize {
    triangle.iter().position(|&i| i == v).unwrap_or(0)
}

impl Topology {
    /// Validates the mesh ([`TriMesh::validate`]), then builds edges and fans. Errors: an edge
    /// with more than two triangles, two triangles traversing a shared edge in the same
    /// direction, a vertex whose triangles do not form a single fan (bow-tie).
    pub fn build(mesh: &TriMesh, label: &str) -> Result<Topology, MeshError> {
        mesh.validate(label)?;
        let (edges, triangle_edges) = build_edges(mesh, label)?;
        let mut topology = Topology {
            edges,
            triangle_edges,
            fan_offsets: Vec::new(),
            fan_triangles: Vec::new(),
            vertex_on_border: Vec::new(),
        };
        topology.build_fans(mesh, label)?;
        Ok(topology)
    }

    pub fn edges(&self) -> &[Edge] {
        &self.edges
    }

    /// A border edge, or one whose two faces are not coplanar: a real crease of the surface
    /// rather than a diagonal of a flat triangulation.
    pub fn is_crease(&self, mesh: &TriMesh, e: u32) -> bool {
        let edge = &self.edges[e as usize];
        edge.second.is_none_or(|second| {
            let n = |t: u32| mesh.triangle_normal(t);
            n(edge.first.triangle).dot(n(second.triangle)) < COPLANAR_DOT
        })
    }

    /// Edge ids of triangle `t`'s sides (a, b), (b, c), (c, a).
    pub fn triangle_edges(&self, t: u32) -> [u32; 3] {
        self.triangle_edges[t as usize]
    }

    pub fn fan(&self, v: u32) -> Fan<'_> {
        let v = v as usize;
        let range = self.fan_offsets[v] as usize..self.fan_offsets[v + 1] as usize;
        Fan {
            triangles: &self.fan_triangles[range],
            is_border: self.vertex_on_border[v],
        }
    }

    /// Ids of the edges with a single triangle.
    pub fn border_edges(&self) -> impl Iterator<Item = u32> + '_ {
        (0..self.edges.len() as u32).filter(|&e| self.edges[e as usize].is_border())
    }

    /// A closed mesh has no border edges.
    pub fn is_closed(&self) -> bool {
        self.border_edges().next().is_none()
    }

    /// Orders each vertex's triangles by walking across shared edges: for the corner
    /// (v, x, y) of a triangle, the next triangle is the one across edge (v, y).
    fn build_fans(&mut self, mesh: &TriMesh, label: &str) -> Result<(), MeshError> {
        let vertex_count = mesh.vertices.len();
        let mut incident_offsets = vec![0u32; vertex_count + 1];
        for tri in &mesh.triangles {
            for &v in tri {
                incident_offsets[v as usize + 1] += 1;
            }
        }
        for v in 0..vertex_count {
            incident_offsets[v + 1] += incident_offsets[v];
        }
        let mut incident = vec![0u32; incident_offsets[vertex_count] as usize];
        let mut fill = incident_offsets.clone();
        for (t, tri) in mesh.triangles.iter().enumerate() {
            for &v in tri {
                incident[fill[v as usize] as usize] = t as u32;
                fill[v as usize] += 1;
            }
        }

        self.fan_offsets = incident_offsets.clone();
        self.fan_triangles = Vec::with_capacity(incident.len());
        self.vertex_on_border = vec![false; vertex_count];
        for v in 0..vertex_count {
            let around = &incident[incident_offsets[v] as usize..incident_offsets[v + 1] as usize];
            let Some(&any) = around.first() else {
                continue;
            };
            let v = v as u32;
            // The edge (v, x) of triangle t, and the edge (v, y) leading to the next triangle.
            let side_edges = |t: u32| {
                let j = corner_of(mesh.triangles[t as usize], v);
                let edges = self.triangle_edges[t as usize];
                (
                    &self.edges[edges[j] as usize],
                    &self.edges[edges[(j + 2) % 3] as usize],
                )
            };
            // An open fan must start at the triangle whose (v, x) edge is a border edge.
            let open_start = around
                .iter()
                .copied()
                .find(|&t| side_edges(t).0.is_border());
            let start = open_start.unwrap_or(any);
            let first = self.fan_triangles.len();
            let mut t = start;
            loop {
                self.fan_triangles.push(t);
                let leading = side_edges(t).1;
                let next = match leading.second {
                    None => break,
                    Some(other) if leading.first.triangle == t => other.triangle,
                    Some(_) => leading.first.triangle,
                };
                if next == start || self.fan_triangles.len() - first >= around.len() {
                    break;
                }
                t = next;
            }
            if self.fan_triangles.len() - first != around.len() {
                return Err(MeshError::NonManifoldVertex {
                    label: label.to_string(),
                    vertex: v,
                    at: mesh.vertices[v as usize],
                });
            }
            self.vertex_on_border[v as usize] = open_start.is_some();
        }
        Ok(())
    }
}

fn build_edges(mesh: &TriMesh, label: &str) -> Result<(Vec<Edge>, Vec<[u32; 3]>), MeshError> {
    let mut edge_of: FxHashMap<[u32; 2], u32> = FxHashMap::default();
    edge_of.reserve(mesh.triangles.len() * 3 / 2 + 1);
    let mut edges: Vec<Edge> = Vec::with_capacity(mesh.triangles.len() * 3 / 2 + 1);
    let mut triangle_edges = Vec::with_capacity(mesh.triangles.len());
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let t = t as u32;
        let mut ids = [0u32; 3];
        for j in 0..3 {
            let (from, to) = (tri[j], tri[(j + 1) % 3]);
            let side = EdgeSide {
                triangle: t,
                opposite: tri[(j + 2) % 3],
            };
            ids[j] = match edge_of.entry([from.min(to), from.max(to)]) {
                Entry::Vacant(slot) => {
                    slot.insert(edges.len() as u32);
                    edges.push(Edge {
                        vertices: [from, to],
                        first: side,
                        second: None,
                    });
                    edges.len() as u32 - 1
                }
                Entry::Occupied(slot) => {
                    let edge = &mut edges[*slot.get() as usize];
                    if edge.second.is_some() {
                        return Err(non_manifold_edge(mesh, label, edge.sorted()));
                    }
                    if edge.vertices[0] == from {
                        return Err(MeshError::InconsistentOrientation {
                            label: label.to_string(),
                            triangles: [edge.first.triangle, t],
                            edge: edge.sorted(),
                        });
                    }
                    edge.second = Some(side);
                    *slot.get()
                }
            };
        }
        triangle_edges.push(ids);
    }
    Ok((edges, triangle_edges))
}

/// The error for an edge found to have a third triangle; counts all of them for the message.
fn non_manifold_edge(mesh: &TriMesh, label: &str, edge: [u32; 2]) -> MeshError {
    let count = mesh
        .triangles
        .iter()
        .filter(|tri| {
            (0..3).any(|j| [tri[j].min(tri[(j + 1) % 3]), tri[j].max(tri[(j + 1) % 3])] == edge)
        })
        .count();
    MeshError::NonManifoldEdge {
        label: label.to_string(),
        edge,
        at: edge.map(|v| mesh.vertices[v as usize]),
        count,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn box_is_closed_with_cyclic_fans() {
        let mesh = TriMesh::from_box(DVec3::ZERO, DVec3::ONE);
        let topology = Topology::build(&mesh, "box").unwrap();
        assert_eq!(topology.edges().len(), 18);
        assert!(topology.is_closed());
        for v in 0..8 {
            let fan = topology.fan(v);
            assert!(!fan.is_border);
            let n = fan.triangles.len();
            for i in 0..n {
                // Consecutive triangles share an edge through v, and the fan turns with the
                // orientation: the corner (v, x, y) of one is followed by (v, y, z).
                let a = mesh.triangles[fan.triangles[i] as usize];
                let b = mesh.triangles[fan.triangles[(i + 1) % n] as usize];
                let y = a[(corner_of(a, v) + 2) % 3];
                assert_eq!(b[(corner_of(b, v) + 1) % 3], y);
            }
        }
    }

    #[test]
    fn open_fan_runs_from_border_to_border() {
        // A square split into 4 triangles around its centre, missing one triangle.
        let mesh = TriMesh {
            vertices: vec![
                DVec3::ZERO,
                DVec3::new(1.0, -1.0, 0.0),
                DVec3::new(1.0, 1.0, 0.0),
                DVec3::new(-1.0, 1.0, 0.0),
                DVec3::new(-1.0, -1.0, 0.0),
            ],
            triangles: vec![[0, 2, 3], [0, 1, 2], [0, 3, 4]],
        };
        let topology = Topology::build(&mesh, "sheet").unwrap();
        let fan = topology.fan(0);
        assert!(fan.is_border);
        assert_eq!(fan.triangles, &[1, 0, 2]);
        assert!(!topology.is_closed());
        assert_eq!(topology.border_edges().count(), 5);
    }
}
