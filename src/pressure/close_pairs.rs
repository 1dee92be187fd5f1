//! DFSPH's close-pair separation (docs/dfsph.md, "Close pairs"), the particles' counterpart of
//! the wall guard: a pair that would end the step closer than [`MIN_PAIR_DISTANCE`] r is put
//! back to that distance, each particle moving half the way, and loses its approach velocity,
//! shared equally so that momentum is kept (the change only removes kinetic energy).
//!
//! Why: the constant-density constraint is one scalar per particle, which a paired arrangement
//! meets as well as a lattice, and both DFSPH solves use the density kernel's gradient, which
//! fades as r -> 0 (poly6's peaks at 0.45 h = 1.8 r, the cubic spline's at h / 3): nothing in
//! the solves holds two close particles apart,
//! and a coincident pair, which its neighbours count twice, makes the Jacobi step oscillate.

use glam::Vec3A;
use rayon::prelude::*;

use crate::sph::pairs::{PairGeometry, PairList, PairScratch, BLOCK};

/// The least distance of two particles, in particle radii r: a quarter more than r (where a
/// pair has lost half its lattice spacing 2r, and the gap the wall guard keeps), so that
/// separated pairs stay clear of r.
pub const MIN_PAIR_DISTANCE: f32 = 1.25;

/// For every particle, the displacement `shift` that separates its close pairs at the
/// predicted positions x + dt v, and the velocity change `dv` that removes their approach;
/// returns how many pairs were separated. `pairs` are the step's pairs (found within h at the
/// step's start, so they hold every pair that can come within `min_distance` in one CFL step).
pub fn separate_close_pairs(
    pairs: &PairList,
    geometry: PairGeometry,
    vel: &[Vec3A],
    dt: f32,
    min_distance: f32,
    (shift, dv): (&mut [Vec3A], &mut [Vec3A]),
) -> u64 {
    let pos = geometry.pos;
    let min2 = min_distance * min_distance;
    let count: u64 = pairs
        .blocks(geometry)
        .zip(shift.par_chunks_mut(BLOCK))
        .zip(dv.par_chunks_mut(BLOCK))
        .enumerate()
        .map_init(
            PairScratch::default,
            |scratch, (b, ((block, shift), dv))| {
                let mut count = 0;
                for (kk, (s, u)) in shift.iter_mut().zip(dv.iter_mut()).enumerate() {
                    let i = b * BLOCK + kk;
                    let yi = pos[i] + vel[i] * dt;
                    (*s, *u) = (Vec3A::ZERO, Vec3A::ZERO);
                    for p in block.of(i, scratch) {
                        let j = p.j as usize;
                        let rij = yi - (pos[j] + vel[j] * dt);
                        let d2 = rij.length_squared();
                        if d2 >= min2 {
                            continue;
                        }
                        let d = d2.sqrt();
                        // coincident particles part along x, each the opposite way
                        let n = if d > 0.0 {
                            rij / d
                        } else if i < j {
                            Vec3A::X
                        } else {
                            Vec3A::NEG_X
                        };
                        *s += 0.5 * (min_distance - d) * n;
                        let approach = (vel[i] - vel[j]).dot(n);
                        if approach < 0.0 {
                            *u -= 0.5 * approach * n;
                        }
                        count += 1;
                    }
                }
                count
            },
        )
        .sum();
    // each pair was seen from both of its particles
    count / 2
}
