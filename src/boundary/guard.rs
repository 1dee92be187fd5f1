//! The no-penetration guard (SPEC sec. 8; docs/method.md (M14)), run after every integration.
//!
//! Wall weights are soft: a particle that came closer than `wall_gap` to the wall plane it saw
//! at the start of the step (so on the side it came from) is put back to that distance and
//! loses its velocity into the wall; where that plane fills a concave edge or corner, the gap is
//! kept from the mesh's faces instead (the plane lies in front of them). Then the motion segment
//! of every particle near a wall is checked against the original mesh, and a particle whose
//! segment crosses a triangle is stopped just before it: since particles start outside, none
//! can end inside.
//!
//! Everything is judged in each wall's body frame, so for a moving wall it is the motion
//! relative to the wall: the segment runs from the old position mapped by the old pose to the
//! new position mapped by the new pose, and the velocity removed is the one into the wall
//! relative to the wall's own velocity there.

use glam::Vec3A;
use rayon::prelude::*;

use super::{GuardPlane, Wall};
use crate::motion::WallPose;

/// How many particle corrections each of the guard's two rules made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct GuardHits {
    /// Pushes back to the gap (from the local plane or from the mesh itself).
    pub plane: u64,
    /// Motions stopped by the exact segment test against the mesh.
    pub crossing: u64,
}

impl std::ops::Add for GuardHits {
    type Output = GuardHits;
    fn add(self, o: GuardHits) -> GuardHits {
        GuardHits {
            plane: self.plane + o.plane,
            crossing: self.crossing + o.crossing,
        }
    }
}

/// A wall's pose at the start and at the end of the step (`None`: static).
type Frames = Option<(WallPose, WallPose)>;

/// Applies the guard to every particle (positions and velocities): `old_pos` are the
/// positions at the start of the step, `poses` and `new_poses` the walls' poses then and now,
/// `gap` the guard's gap and `h` the kernel support (a plane out of reach means the mesh is
/// farther than h).
pub fn guard(
    (pos, vel): (&mut [Vec3A], &mut [Vec3A]),
    old_pos: &[Vec3A],
    walls: &[Wall],
    (poses, new_poses): (&[Option<WallPose>], &[Option<WallPose>]),
    gap: f32,
    h: f32,
) -> GuardHits {
    let frames: Vec<Frames> = poses
        .iter()
        .zip(new_poses)
        .map(|(a, b)| a.zip(*b))
        .collect();
    pos.par_iter_mut()
        .zip(vel.par_iter_mut())
        .enumerate()
        .with_min_len(512)
        .map(|(i, (x, v))| {
            let mut hits = GuardHits::default();
            for (wall, frame) in walls.iter().zip(&frames) {
                guard_particle(wall, i, old_pos[i], (x, v), frame, (gap, h), &mut hits);
            }
            hits
        })
        .reduce(GuardHits::default, |a, b| a + b)
}

/// The guard of one particle (`i`, start `old`, now at `x` with velocity `v`) against one wall.
fn guard_particle(
    wall: &Wall,
    i: usize,
    old: Vec3A,
    (x, v): (&mut Vec3A, &mut Vec3A),
    frame: &Frames,
    (gap, h): (f32, f32),
    hits: &mut GuardHits,
) {
    let (start, mut end) = match frame {
        Some((before, after)) => (before.to_body(old), after.to_body(*x)),
        None => (old, *x),
    };
    let hits_before = *hits;
    match wall.model.guard_plane(i) {
        GuardPlane::Seen { d, normal, fills } => {
            let n = frame.map_or(normal, |(before, _)| before.unrotate(normal));
            let d = d + (end - start).dot(n);
            push_off_planes(wall, (start, &mut end), v, frame, (d, n, fills), gap, hits);
        }
        // No voxel within h + a at the start: the mesh is more than h away.
        GuardPlane::OutOfReach if (end - start).length_squared() < h * h => return,
        // Boundary particles have no planes: their crossing test always runs.
        GuardPlane::OutOfReach | GuardPlane::NoPlanes => {}
    }
    if let Some(c) = wall.boundary.first_crossing(start, end) {
        // Stop at the hit, lifted off the surface by a hair so that rounding cannot creep onto
        // it; if that still enters the wall (a concave corner), stop short on the segment, or
        // stay where it was (outside).
        let seg = end - start;
        let lifted = start + seg * c.t + c.normal * (1e-4 * gap);
        let short = start + seg * (c.t * 0.999);
        end = [lifted, short]
            .into_iter()
            .find(|&y| wall.boundary.first_crossing(start, y).is_none())
            .unwrap_or(start);
        stop(v, c.normal, end, frame);
        hits.crossing += 1;
    }
    if *hits != hits_before {
        *x = frame.map_or(end, |(_, after)| after.to_world(end));
    }
}

/// The plane push and the face pushes of (M14), in the body frame: `d` is the distance the
/// motion's end would have from the plane `n` seen at the start.
fn push_off_planes(
    wall: &Wall,
    (start, end): (Vec3A, &mut Vec3A),
    v: &mut Vec3A,
    frame: &Frames,
    (d, n, fills): (f32, Vec3A, bool),
    gap: f32,
    hits: &mut GuardHits,
) {
    let mut pushes = 0; // directions pushed so far
                        // (a hair of slack so particles resting at the gap are not re-pushed) A plane that fills a
                        // concave edge or corner lies in front of the faces: the mesh check below keeps the gap
                        // from each face there instead.
    if d < gap * 0.999 && !fills {
        *end += n * (gap - d);
        stop(v, n, *end, frame);
        hits.plane += 1;
        pushes = 1;
    }
    // The plane is exact on faces only; near edges and vertices keep the same gap from the mesh
    // itself. One push per face of a concave corner; a particle that would need a third stays
    // where it started instead (projected onto the corner, such particles would merge for good).
    for _ in 0..3 {
        let Some((dist, away)) = wall.boundary.surface_near(*end, gap * 0.999) else {
            break;
        };
        *end = if pushes < 2 {
            *end + away * (gap - dist)
        } else {
            start
        };
        stop(v, away, *end, frame);
        hits.plane += 1;
        if pushes == 2 {
            break;
        }
        pushes += 1;
    }
}

/// Removes the velocity into the wall along the body-frame normal `n` at body-frame point `at`,
/// relative to the wall's own velocity there (SPEC sec. 8).
fn stop(v: &mut Vec3A, n: Vec3A, at: Vec3A, frame: &Frames) {
    let (normal, v_wall) = match frame {
        Some((_, after)) => (after.rotate(n), after.velocity_at(after.to_world(at))),
        None => (n, Vec3A::ZERO),
    };
    let vn = (*v - v_wall).dot(normal);
    if vn < 0.0 {
        *v -= normal * vn;
    }
}
