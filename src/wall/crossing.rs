//! Exact queries against the original mesh that the no-penetration guard relies on (SPEC
//! sec. 8): the first crossing of a motion segment into the wall, and the mesh surface near a
//! point.

use std::ops::ControlFlow;

use glam::{DVec3, IVec3, Vec3A};

use super::boundary::DiscreteBoundary;
use super::geometry::{clip_segment, closest_point_on_triangle, segment_enters_triangle};
use super::voxelizer::Grid;
use super::{Crossing, WallKind};

impl DiscreteBoundary {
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
                    let voxel = self.voxel_in_cell(IVec3::new(cx, y, z));
                    for &t in voxel.map_or(&[][..], |v| self.voxel_triangles(v)) {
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
            let voxel = self.voxel_in_cell(cell);
            for &triangle in voxel.map_or(&[][..], |v| self.voxel_triangles(v)) {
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
