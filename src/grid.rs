//! Uniform-grid neighbour search with cell size h (SPEC sec. 2).
//!
//! Every step the grid is laid over the particles' bounding box, particles are counting-sorted by
//! cell, and the cells are numbered along a Z-order (Morton) curve, so particles that are close in
//! space are close in memory. The caller reorders its particle arrays with [`NeighbourGrid::order`]
//! and then asks for the 27 cell ranges around a point.

use glam::Vec3A;
use rayon::prelude::*;

#[derive(Default)]
pub struct NeighbourGrid {
    cell_size: f32,
    origin: Vec3A,
    dims: [u32; 3],
    /// Z-order rank of each cell, indexed by its row-major index; rebuilt when `dims` change.
    rank_of_cell: Vec<u32>,
    /// `cell_start[rank]..cell_start[rank + 1]` are the sorted particles of that cell.
    cell_start: Vec<u32>,
    /// Row-major cell index of each particle (input order), reused between steps.
    particle_cell: Vec<u32>,
    /// Sorted position -> original index: `new[i] = old[order[i]]`.
    order: Vec<u32>,
    /// Insertion cursor per cell during the scatter (kept to avoid allocating every step).
    cursor: Vec<u32>,
}

/// Spreads the low 10 bits of `v` so that they occupy every third bit.
fn spread_bits(v: u32) -> u64 {
    let mut x = (v & 0x1f_ffff) as u64;
    x = (x | (x << 32)) & 0x1f00000000ffff;
    x = (x | (x << 16)) & 0x1f0000ff0000ff;
    x = (x | (x << 8)) & 0x100f00f00f00f00f;
    x = (x | (x << 4)) & 0x10c30c30c30c30c3;
    x = (x | (x << 2)) & 0x1249249249249249;
    x
}

fn morton(x: u32, y: u32, z: u32) -> u64 {
    spread_bits(x) | (spread_bits(y) << 1) | (spread_bits(z) << 2)
}

impl NeighbourGrid {
    pub fn new(cell_size: f32) -> Self {
        Self {
            cell_size,
            ..Self::default()
        }
    }

    /// Sorts `positions` into cells. Afterwards [`Self::order`] gives the permutation that the
    /// caller must apply to every per-particle array (including `positions`) before querying.
    pub fn build(&mut self, positions: &[Vec3A]) {
        let n = positions.len();
        let (lo, hi) = positions
            .par_iter()
            .fold(
                || (Vec3A::splat(f32::MAX), Vec3A::splat(f32::MIN)),
                |(lo, hi), &p| (lo.min(p), hi.max(p)),
            )
            .reduce(
                || (Vec3A::splat(f32::MAX), Vec3A::splat(f32::MIN)),
                |a, b| (a.0.min(b.0), a.1.max(b.1)),
            );
        let (lo, hi) = if n == 0 {
            (Vec3A::ZERO, Vec3A::ZERO)
        } else {
            (lo, hi)
        };
        self.origin = lo;
        let extent = ((hi - lo) / self.cell_size).floor();
        let dims = [
            extent.x as u32 + 1,
            extent.y as u32 + 1,
            extent.z as u32 + 1,
        ];
        if dims != self.dims || self.rank_of_cell.is_empty() {
            self.dims = dims;
            self.rebuild_ranks();
        }
        let ncells = self.rank_of_cell.len();

        self.particle_cell.resize(n, 0);
        let (origin, inv, d) = (self.origin, 1.0 / self.cell_size, self.dims);
        let ranks = &self.rank_of_cell;
        self.particle_cell
            .par_iter_mut()
            .zip(positions.par_iter())
            .for_each(|(c, &p)| {
                let q = ((p - origin) * inv).floor();
                let x = (q.x as u32).min(d[0] - 1);
                let y = (q.y as u32).min(d[1] - 1);
                let z = (q.z as u32).min(d[2] - 1);
                *c = ranks[(x + d[0] * (y + d[1] * z)) as usize];
            });

        // Counting sort by rank: histogram, exclusive prefix sum, stable scatter.
        self.cell_start.clear();
        self.cell_start.resize(ncells + 1, 0);
        for &c in &self.particle_cell {
            self.cell_start[c as usize + 1] += 1;
        }
        for i in 0..ncells {
            self.cell_start[i + 1] += self.cell_start[i];
        }
        self.order.resize(n, 0);
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.cell_start[..ncells]);
        for (i, &c) in self.particle_cell.iter().enumerate() {
            let slot = &mut self.cursor[c as usize];
            self.order[*slot as usize] = i as u32;
            *slot += 1;
        }
    }

    fn rebuild_ranks(&mut self) {
        let [nx, ny, nz] = self.dims;
        let mut cells: Vec<(u64, u32)> = (0..nz)
            .flat_map(|z| (0..ny).flat_map(move |y| (0..nx).map(move |x| (x, y, z))))
            .map(|(x, y, z)| (morton(x, y, z), x + nx * (y + ny * z)))
            .collect();
        cells.par_sort_unstable_by_key(|c| c.0);
        self.rank_of_cell = vec![0; cells.len()];
        for (rank, &(_, cell)) in cells.iter().enumerate() {
            self.rank_of_cell[cell as usize] = rank as u32;
        }
    }

    /// The permutation from the last [`Self::build`]: `sorted[i] = unsorted[order[i]]`.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// Calls `f(start, end)` for each non-empty particle range of the (up to) 27 cells around `p`
    /// (indices into the sorted arrays).
    #[inline]
    pub fn for_each_neighbour_range(&self, p: Vec3A, mut f: impl FnMut(usize, usize)) {
        let q = ((p - self.origin) / self.cell_size).floor();
        let c = [q.x as i64, q.y as i64, q.z as i64];
        let d = [
            self.dims[0] as i64,
            self.dims[1] as i64,
            self.dims[2] as i64,
        ];
        for z in (c[2] - 1).max(0)..=(c[2] + 1).min(d[2] - 1) {
            for y in (c[1] - 1).max(0)..=(c[1] + 1).min(d[1] - 1) {
                for x in (c[0] - 1).max(0)..=(c[0] + 1).min(d[0] - 1) {
                    let rank = self.rank_of_cell[(x + d[0] * (y + d[1] * z)) as usize] as usize;
                    let (s, e) = (self.cell_start[rank], self.cell_start[rank + 1]);
                    if s != e {
                        f(s as usize, e as usize);
                    }
                }
            }
        }
    }
}

/// Applies `order` to `data` in place using `scratch` (`data[i] = old[order[i]]`).
pub fn permute<T: Copy + Send + Sync>(data: &mut Vec<T>, scratch: &mut Vec<T>, order: &[u32]) {
    scratch.clear();
    scratch.par_extend(order.par_iter().map(|&o| data[o as usize]));
    std::mem::swap(data, scratch);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> f32 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Every pair within h must be found through the 27 cells (compared with an O(n^2) scan).
    #[test]
    fn finds_all_pairs_within_h() {
        let mut seed = 7;
        let h = 0.1;
        let pts: Vec<Vec3A> = (0..1500)
            .map(|_| Vec3A::new(lcg(&mut seed), lcg(&mut seed) * 0.5, lcg(&mut seed) * 0.3))
            .collect();
        let mut grid = NeighbourGrid::new(h);
        grid.build(&pts);
        let mut sorted = pts.clone();
        permute(&mut sorted, &mut Vec::new(), grid.order());
        for (i, &p) in sorted.iter().enumerate() {
            let mut found = Vec::new();
            grid.for_each_neighbour_range(p, |s, e| {
                found.extend((s..e).filter(|&j| (sorted[j] - p).length_squared() < h * h))
            });
            found.sort_unstable();
            let brute: Vec<usize> = (0..sorted.len())
                .filter(|&j| (sorted[j] - p).length_squared() < h * h)
                .collect();
            assert_eq!(found, brute, "particle {i}");
        }
    }

    #[test]
    fn morton_interleaves_bits() {
        assert_eq!(morton(1, 0, 0), 1);
        assert_eq!(morton(0, 1, 0), 2);
        assert_eq!(morton(0, 0, 1), 4);
        assert_eq!(morton(3, 0, 0), 9);
        assert_eq!(morton(0x3ff, 0x3ff, 0x3ff), (1u64 << 30) - 1);
    }
}
