//! Exact inside/outside test against the original mesh: the winding number along a vertical
//! ray. Independent of the discrete boundary (no voxels, no planes), so it can judge it.
//!
//! The generalized winding number ([`TriMesh::winding_number`]) is exact but costs every
//! triangle for every point. Here a ray from the point straight up (+z) meets only the triangles
//! whose xy footprint covers the point, and those are found in a 2D grid of footprints. Each
//! crossing counts +1 where the surface faces up (the ray leaves) and -1 where it faces down, so
//! the sum is the winding number of a closed mesh. A ray through a shared edge or vertex is
//! counted once: every triangle tests its projection with the same edge functions (computed from
//! the edge's endpoints in one canonical order) and one tie rule, as a rasterizer does.
//!
//! [`InsideTest::inside_by_parity`] counts the same crossings without their signs (odd = inside),
//! so it does not trust the triangles' orientation: the independent count of particles inside
//! walls uses it.

use glam::{DVec2, DVec3};

use super::mesh::TriMesh;

/// Footprint grid over the xy bounds of a mesh.
#[derive(Clone, Debug)]
pub struct InsideTest {
    origin: DVec2,
    cell: f64,
    dims: [usize; 2],
    /// Triangles of cell (i, j): `triangles[offsets[c]..offsets[c + 1]]`, c = j * dims[0] + i.
    offsets: Vec<u32>,
    triangles: Vec<u32>,
    corners: Vec<[DVec3; 3]>,
}

/// At most this many footprint cells per triangle on average, and at most this many in all.
const CELLS_PER_TRIANGLE: f64 = 1.0;
const MAX_CELLS: f64 = 4.0e6;

impl InsideTest {
    pub fn new(mesh: &TriMesh) -> InsideTest {
        let corners: Vec<[DVec3; 3]> = (0..mesh.triangles.len() as u32)
            .map(|t| mesh.corners(t))
            .collect();
        let (lo, hi) = mesh.bounds();
        let (origin, extent) = (lo.truncate(), (hi - lo).truncate().max(DVec2::splat(1e-12)));
        let cells = (corners.len() as f64 * CELLS_PER_TRIANGLE).clamp(1.0, MAX_CELLS);
        let cell = (extent.x * extent.y / cells)
            .sqrt()
            .max(extent.max_element() / cells);
        let dims = [
            ((extent.x / cell).floor() as usize + 1),
            ((extent.y / cell).floor() as usize + 1),
        ];
        let mut test = InsideTest {
            origin,
            cell,
            dims,
            offsets: vec![0; dims[0] * dims[1] + 1],
            triangles: Vec::new(),
            corners,
        };
        // Counting sort of (cell, triangle) pairs by cell: one pass to count, one to place.
        let footprint = |c: &[DVec3; 3], test: &InsideTest| {
            let lo = test.cell_of(c[0].min(c[1]).min(c[2]).truncate());
            let hi = test.cell_of(c[0].max(c[1]).max(c[2]).truncate());
            (lo, hi)
        };
        for c in &test.corners {
            let ([i0, j0], [i1, j1]) = footprint(c, &test);
            for j in j0..=j1 {
                for i in i0..=i1 {
                    test.offsets[j * dims[0] + i + 1] += 1;
                }
            }
        }
        for k in 1..test.offsets.len() {
            test.offsets[k] += test.offsets[k - 1];
        }
        let mut next = test.offsets.clone();
        test.triangles = vec![0; *test.offsets.last().unwrap() as usize];
        for (t, c) in test.corners.iter().enumerate() {
            let ([i0, j0], [i1, j1]) = footprint(c, &test);
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let slot = &mut next[j * dims[0] + i];
                    test.triangles[*slot as usize] = t as u32;
                    *slot += 1;
                }
            }
        }
        test
    }

    fn cell_of(&self, p: DVec2) -> [usize; 2] {
        let q = ((p - self.origin) / self.cell).floor();
        [
            (q.x.max(0.0) as usize).min(self.dims[0] - 1),
            (q.y.max(0.0) as usize).min(self.dims[1] - 1),
        ]
    }

    /// Winding number of the mesh about `p`: 1 inside a closed outward-oriented mesh, 0
    /// outside (a point exactly on the surface may get either).
    pub fn winding_number(&self, p: DVec3) -> i32 {
        self.hits(p).sum()
    }

    /// Whether `p` is inside the closed surface by ray-crossing parity: an odd number of
    /// crossings of the upward ray. Unlike [`InsideTest::winding_number`] it ignores which way
    /// the triangles face, so it holds for a mesh turned inside out too: the independent judge
    /// of "inside a wall" that does not share the orientation the rest of the code relies on.
    /// A crossing is found with the same edge functions and tie rule, which do not depend on
    /// the orientation either, so a ray through a shared edge or vertex still counts once.
    pub fn inside_by_parity(&self, p: DVec3) -> bool {
        self.hits(p).filter(|&h| h != 0).count() % 2 == 1
    }

    /// The crossing (+1 up-facing, -1 down-facing, 0 none) of each triangle whose footprint
    /// cell holds `p`.
    fn hits(&self, p: DVec3) -> impl Iterator<Item = i32> + '_ {
        let q = p.truncate();
        let rel = (q - self.origin) / self.cell;
        // outside the footprint the ray meets nothing
        let outside =
            rel.min_element() < 0.0 || rel.x >= self.dims[0] as f64 || rel.y >= self.dims[1] as f64;
        let range = if outside {
            0..0
        } else {
            let [i, j] = self.cell_of(q);
            let c = j * self.dims[0] + i;
            self.offsets[c] as usize..self.offsets[c + 1] as usize
        };
        self.triangles[range]
            .iter()
            .map(move |&t| crossing(&self.corners[t as usize], p))
    }
}

/// Twice the signed area of (a, b, p), computed from the endpoints in lexicographic order so
/// that the two triangles sharing an edge get exactly opposite values.
fn edge_function(a: DVec2, b: DVec2, p: DVec2) -> f64 {
    let cross = |a: DVec2, b: DVec2| (b - a).perp_dot(p - a);
    if (a.x, a.y) < (b.x, b.y) {
        cross(a, b)
    } else {
        -cross(b, a)
    }
}

/// A point on edge a -> b (counter-clockwise order) belongs to the triangle on its left when the
/// edge runs down (or right): the triangle on the other side sees b -> a and declines it. This is
/// the answer for the point nudged by (1, epsilon), so a shared vertex is covered once too.
fn owns_edge(a: DVec2, b: DVec2) -> bool {
    let d = b - a;
    d.y < 0.0 || (d.y == 0.0 && d.x > 0.0)
}

/// +1 / -1 if the upward ray from `p` crosses the triangle where it faces up / down, else 0.
fn crossing(c: &[DVec3; 3], p: DVec3) -> i32 {
    let v = c.map(|x| x.truncate());
    let q = p.truncate();
    let area = edge_function(v[0], v[1], v[2]);
    if area == 0.0 {
        return 0; // vertical: no footprint
    }
    let orientation = area.signum();
    // e[k]: edge opposite corner k, so e[k] / area are barycentric coordinates
    let e = [
        edge_function(v[1], v[2], q),
        edge_function(v[2], v[0], q),
        edge_function(v[0], v[1], q),
    ];
    let covered = (0..3).all(|k| {
        let s = e[k] * orientation;
        let (a, b) = (v[(k + 1) % 3], v[(k + 2) % 3]);
        let (a, b) = if orientation > 0.0 { (a, b) } else { (b, a) };
        s > 0.0 || (s == 0.0 && owns_edge(a, b))
    });
    if !covered {
        return 0;
    }
    let z = (e[0] * c[0].z + e[1] * c[1].z + e[2] * c[2].z) / area;
    if z > p.z {
        orientation as i32
    } else {
        0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A UV sphere of radius `r` about the origin, normals out.
    pub(crate) fn sphere(r: f64, rings: u32, segments: u32) -> TriMesh {
        let mut vertices = vec![DVec3::new(0.0, 0.0, r), DVec3::new(0.0, 0.0, -r)];
        for i in 1..rings {
            let theta = std::f64::consts::PI * i as f64 / rings as f64;
            for j in 0..segments {
                let phi = std::f64::consts::TAU * j as f64 / segments as f64;
                vertices.push(
                    r * DVec3::new(
                        theta.sin() * phi.cos(),
                        theta.sin() * phi.sin(),
                        theta.cos(),
                    ),
                );
            }
        }
        let ring = |i: u32, j: u32| 2 + (i - 1) * segments + j % segments;
        let mut triangles = Vec::new();
        for j in 0..segments {
            triangles.push([0, ring(1, j), ring(1, j + 1)]);
            triangles.push([1, ring(rings - 1, j + 1), ring(rings - 1, j)]);
            for i in 1..rings - 1 {
                let (a, b) = (ring(i, j), ring(i, j + 1));
                let (c, d) = (ring(i + 1, j), ring(i + 1, j + 1));
                triangles.push([a, c, d]);
                triangles.push([a, d, b]);
            }
        }
        TriMesh {
            vertices,
            triangles,
        }
    }

    /// Points on a lattice that runs through the cube's vertices, edges and face diagonals
    /// (rays through shared edges and vertices), plus points off it.
    fn probe_points() -> Vec<DVec3> {
        let mut points = Vec::new();
        for i in -2..=6 {
            for j in -2..=6 {
                for k in [-1.0, 0.5, 1.5, 3.0] {
                    points.push(DVec3::new(i as f64 * 0.25, j as f64 * 0.25, k));
                    points.push(DVec3::new(i as f64 * 0.25 + 0.1, j as f64 * 0.3, k));
                }
            }
        }
        points
    }

    #[test]
    fn parity_agrees_with_the_winding_number_and_ignores_orientation() {
        let cube = TriMesh::from_box(DVec3::ZERO, DVec3::ONE);
        let mut reversed = cube.clone();
        reversed.invert();
        let (test, test_reversed) = (InsideTest::new(&cube), InsideTest::new(&reversed));
        let mut inside = 0;
        for p in probe_points() {
            let w = test.winding_number(p);
            assert!(w == 0 || w == 1, "{p}: {w}");
            assert_eq!(test.inside_by_parity(p), w == 1, "{p}");
            // The reversed cube has winding number -1 inside, but parity still says inside.
            assert_eq!(test_reversed.winding_number(p), -w, "{p}");
            assert_eq!(test_reversed.inside_by_parity(p), w == 1, "{p}");
            inside += w;
        }
        assert!(inside > 20, "{inside} probes inside");
    }

    #[test]
    fn parity_matches_the_analytic_sphere_for_random_points() {
        use rand::{Rng, SeedableRng};
        let r = 1.0;
        let mesh = sphere(r, 24, 48);
        let mut reversed = mesh.clone();
        reversed.invert();
        let (test, test_reversed) = (InsideTest::new(&mesh), InsideTest::new(&reversed));
        // The polyhedron lies inside the sphere, within 1 - cos(pi / 24) of its surface; skip
        // points in that band.
        let band = 1.0 - (std::f64::consts::PI / 24.0).cos();
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let mut checked = 0;
        for _ in 0..4000 {
            let p = DVec3::new(
                rng.random_range(-1.3..1.3),
                rng.random_range(-1.3..1.3),
                rng.random_range(-1.3..1.3),
            );
            let d = p.length();
            if (r - band - 1e-9..=r + 1e-9).contains(&d) {
                continue;
            }
            let expected = d < r;
            assert_eq!(test.inside_by_parity(p), expected, "{p}");
            assert_eq!(test_reversed.inside_by_parity(p), expected, "{p}");
            assert_eq!(test.winding_number(p) == 1, expected, "{p}");
            checked += 1;
        }
        assert!(checked > 3000);
    }
}
