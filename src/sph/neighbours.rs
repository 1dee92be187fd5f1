//! Uniform-grid neighbour search with cell size h (SPEC sec. 2).
//!
//! Every step the grid is laid over the particles' bounding box, particles are counting-sorted by
//! cell, and the cells are numbered along a Z-order (Morton) curve, so particles that are close in
//! space are close in memory. The caller reorders its particle arrays with [`NeighbourGrid::order`]
//! and then asks for the 27 cell ranges around a point, or gathers them into a
//! [`Neighbourhood`] whose distance loops vectorize.

use std::ops::Range;

use glam::{Vec3A, Vec4};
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

/// Cell of `p` in a grid at `origin` with cells of size `1 / inv`, clamped to `dims`: one
/// formula for sorting and for queries, so that both agree on points at cell faces.
#[inline]
fn cell_coords(origin: Vec3A, inv: f32, dims: [u32; 3], p: Vec3A) -> [u32; 3] {
    let q = ((p - origin) * inv).floor();
    [
        (q.x as u32).min(dims[0] - 1),
        (q.y as u32).min(dims[1] - 1),
        (q.z as u32).min(dims[2] - 1),
    ]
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

    /// Heap bytes of the cell tables and the per-particle cell and order arrays.
    pub fn heap_bytes(&self) -> usize {
        [
            &self.rank_of_cell,
            &self.cell_start,
            &self.particle_cell,
            &self.order,
            &self.cursor,
        ]
        .iter()
        .map(|v| v.capacity() * std::mem::size_of::<u32>())
        .sum()
    }

    /// Sorts `positions` into cells. Afterwards [`Self::order`] gives the permutation that the
    /// caller must apply to every per-particle array (including `positions`) before querying.
    pub fn build(&mut self, positions: &[Vec3A]) {
        let mut cells = std::mem::take(&mut self.particle_cell);
        self.build_with_cells(positions, &mut cells);
        self.particle_cell = cells;
    }

    /// [`Self::build`] with the caller's buffer for the particles' cells (dead once the order
    /// is known: the caller may reuse it, e.g. as reorder scratch).
    pub fn build_with_cells(&mut self, positions: &[Vec3A], particle_cell: &mut Vec<u32>) {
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

        particle_cell.resize(n, 0);
        let (origin, inv, d) = (self.origin, 1.0 / self.cell_size, self.dims);
        let ranks = &self.rank_of_cell;
        particle_cell
            .par_iter_mut()
            .zip(positions.par_iter())
            .for_each(|(c, &p)| {
                let [x, y, z] = cell_coords(origin, inv, d, p);
                *c = ranks[(x + d[0] * (y + d[1] * z)) as usize];
            });

        // Counting sort by rank: histogram, exclusive prefix sum, stable scatter.
        self.cell_start.clear();
        self.cell_start.resize(ncells + 1, 0);
        for &c in particle_cell.iter() {
            self.cell_start[c as usize + 1] += 1;
        }
        for i in 0..ncells {
            self.cell_start[i + 1] += self.cell_start[i];
        }
        self.order.resize(n, 0);
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.cell_start[..ncells]);
        for (i, &c) in particle_cell.iter().enumerate() {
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

    /// Integer cell coordinates of `p`: the cell [`Self::build`] sorted it into.
    #[inline]
    fn cell_of(&self, p: Vec3A) -> [i64; 3] {
        cell_coords(self.origin, 1.0 / self.cell_size, self.dims, p).map(i64::from)
    }

    /// Sorted-index range of the particles in the cell holding `p` (a point inside the grid).
    #[inline]
    pub fn cell_range(&self, p: Vec3A) -> Range<usize> {
        let [x, y, z] = self.cell_of(p);
        let [nx, ny, _] = self.dims.map(i64::from);
        let rank = self.rank_of_cell[(x + nx * (y + ny * z)) as usize] as usize;
        self.cell_start[rank] as usize..self.cell_start[rank + 1] as usize
    }

    /// Calls `f(start, end)` for each non-empty particle range of the (up to) 27 cells around `p`
    /// (indices into the sorted arrays).
    #[inline]
    pub fn for_each_neighbour_range(&self, p: Vec3A, mut f: impl FnMut(usize, usize)) {
        let c = self.cell_of(p);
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

/// Lane width of a [`Neighbourhood`]: its arrays are padded to a multiple of it, so that the
/// distance loops run over whole lanes (two SSE or one AVX register of f32).
pub const LANES: usize = 8;

/// For each 4-bit mask, the set lanes in increasing order (then zeros).
const PASSING_LANES: [[u32; 4]; 16] = {
    let mut table = [[0; 4]; 16];
    let mut mask = 0;
    while mask < 16 {
        let (mut lane, mut k) = (0, 0);
        while lane < 4 {
            if mask & (1 << lane) != 0 {
                table[mask][k] = lane as u32;
                k += 1;
            }
            lane += 1;
        }
        mask += 1;
    }
    table
};

/// Padding slots sit this far away, so that every distance test on them fails (its square,
/// summed over three axes, stays finite in f32).
const FAR: f32 = 1e15;

/// The particles of the (up to) 27 cells around one cell, gathered into contiguous arrays with
/// the positions split by axis, so that the distance loops over them vectorize. A loop over
/// sorted particles gathers once per cell (about 8 particles at h = 4r), not once per particle.
#[derive(Default)]
pub struct Neighbourhood {
    /// Sorted-index range of the cell this was gathered for.
    cell: Range<usize>,
    /// Slot of that cell's first particle in the gathered arrays.
    own_slot: usize,
    /// Sorted index of each gathered particle (`u32::MAX` in padding slots).
    index: Vec<u32>,
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    /// The result of the last [`Self::within`] call, and the slot of its particle.
    hits: Vec<u32>,
    hit_count: usize,
    hit_own: usize,
}

impl Neighbourhood {
    /// Makes this the neighbourhood of sorted particle `i` (`pos` sorted by `grid`), unless it
    /// already is, i.e. was gathered for the cell of `i`.
    pub fn gather(&mut self, grid: &NeighbourGrid, pos: &[Vec3A], i: usize) {
        if self.cell.contains(&i) {
            return;
        }
        let p = pos[i];
        self.cell = grid.cell_range(p);
        self.index.clear();
        self.x.clear();
        self.y.clear();
        self.z.clear();
        let own_start = self.cell.start;
        let mut own_slot = 0;
        grid.for_each_neighbour_range(p, |s, e| {
            if s == own_start {
                own_slot = self.index.len();
            }
            let run = &pos[s..e];
            self.index.extend(s as u32..e as u32);
            self.x.extend(run.iter().map(|q| q.x));
            self.y.extend(run.iter().map(|q| q.y));
            self.z.extend(run.iter().map(|q| q.z));
        });
        self.own_slot = own_slot;
        let padded = self.index.len().div_ceil(LANES) * LANES;
        self.index.resize(padded, u32::MAX);
        self.x.resize(padded, FAR);
        self.y.resize(padded, FAR);
        self.z.resize(padded, FAR);
    }

    /// Calls `f(chunk, r2)` with the squared distances from `p` of each lane-sized chunk.
    #[inline(always)]
    fn for_each_lane_chunk(&self, p: Vec3A, f: impl FnMut(usize, [f32; LANES])) {
        lane_distances(&self.x, &self.y, &self.z, p, f);
    }

    /// Sum of `w(r^2)` over every gathered particle, `p`'s own included; `w` must vanish on
    /// padding (at r^2 >= 3 FAR^2), as a kernel of compact support does.
    #[inline]
    pub fn sum(&self, p: Vec3A, w: impl Fn(f32) -> f32) -> f32 {
        // one partial sum per lane: f32 addition is not associative, so a single accumulator
        // would keep the compiler from vectorizing
        let mut acc = [0.0f32; LANES];
        self.for_each_lane_chunk(p, |_, r2| {
            for l in 0..LANES {
                acc[l] += w(r2[l]);
            }
        });
        acc.iter().sum()
    }

    /// Slots (indices into [`Self::index`], [`Self::x`], ...) of the gathered particles closer
    /// to `p` than `sqrt(radius2)`, except sorted particle `i` itself (`p` must be its
    /// position). Padded to a multiple of 4 with the slot of `i`: its offset from `p` is zero,
    /// so it adds nothing to a pair sum weighted by the offset or the velocity difference.
    /// The result is read with [`Self::hits`].
    pub fn within(&mut self, p: Vec3A, radius2: f32, i: usize) {
        let own = self.own_slot + i - self.cell.start;
        let n = self.index.len();
        self.hits.resize(n + 4, 0);
        let (px, py, pz, limit) = (
            Vec4::splat(p.x),
            Vec4::splat(p.y),
            Vec4::splat(p.z),
            Vec4::splat(radius2),
        );
        let mut m = 0;
        let chunks = self
            .x
            .chunks_exact(4)
            .zip(self.y.chunks_exact(4))
            .zip(self.z.chunks_exact(4));
        for (c, ((x, y), z)) in chunks.enumerate() {
            let dx = px - Vec4::from_slice(x);
            let dy = py - Vec4::from_slice(y);
            let dz = pz - Vec4::from_slice(z);
            let r2 = dx * dx + dy * dy + dz * dz;
            let mut inside = r2.cmplt(limit).bitmask();
            if own / 4 == c {
                inside &= !(1 << (own % 4));
            }
            // branch-free compaction (about 15 % of the candidates are in range, in no
            // predictable pattern): write the passing lanes' slots in one go
            let base = (4 * c) as u32;
            let lanes = PASSING_LANES[inside as usize].map(|l| base + l);
            self.hits[m..m + 4].copy_from_slice(&lanes);
            m += inside.count_ones() as usize;
        }
        let padded = m.div_ceil(4) * 4;
        self.hits[m..padded].fill(own as u32);
        self.hit_count = padded;
        self.hit_own = own;
    }

    /// [`Self::sum`] for the particle of the last [`Self::within`] at `p`, from its hits alone
    /// and bit for bit: `w` must vanish from that call's radius on, so every other candidate
    /// adds +0.0 to its lane (no change), and the hits and the particle itself are added to
    /// their lanes in slot order, as `sum` adds them.
    #[inline]
    pub fn sum_within(&self, p: Vec3A, w: impl Fn(f32) -> f32) -> f32 {
        let own = self.hit_own;
        // the same r^2 as `lane_distances`
        let term = |s: usize| {
            let (dx, dy, dz) = (self.x[s] - p.x, self.y[s] - p.y, self.z[s] - p.z);
            w(dx * dx + dy * dy + dz * dz)
        };
        let mut acc = [0.0f32; LANES];
        let mut own_pending = true;
        for &s in self.hits() {
            let s = s as usize;
            if s == own {
                break; // the padding: the hits before it increase and exclude the particle
            }
            if own_pending && s > own {
                acc[own % LANES] += term(own);
                own_pending = false;
            }
            acc[s % LANES] += term(s);
        }
        if own_pending {
            acc[own % LANES] += term(own);
        }
        acc.iter().sum()
    }

    /// The slots found by the last [`Self::within`], padding included.
    pub fn hits(&self) -> &[u32] {
        &self.hits[..self.hit_count]
    }

    /// Sorted particle index of each slot.
    pub fn index(&self) -> &[u32] {
        &self.index
    }

    /// Positions of the slots, by axis.
    pub fn x(&self) -> &[f32] {
        &self.x
    }

    pub fn y(&self) -> &[f32] {
        &self.y
    }

    pub fn z(&self) -> &[f32] {
        &self.z
    }
}

/// Calls `f(chunk, r2)` with the squared distances from `p` of each lane-sized chunk of the
/// points `(x, y, z)` (lengths a multiple of [`LANES`]).
#[inline(always)]
fn lane_distances(
    x: &[f32],
    y: &[f32],
    z: &[f32],
    p: Vec3A,
    mut f: impl FnMut(usize, [f32; LANES]),
) {
    let chunks = x
        .chunks_exact(LANES)
        .zip(y.chunks_exact(LANES))
        .zip(z.chunks_exact(LANES));
    for (c, ((x, y), z)) in chunks.enumerate() {
        let (x, y, z): (&[f32; LANES], &[f32; LANES], &[f32; LANES]) = (
            x.try_into().expect("lane chunk"),
            y.try_into().expect("lane chunk"),
            z.try_into().expect("lane chunk"),
        );
        let mut r2 = [0.0; LANES];
        for l in 0..LANES {
            let (dx, dy, dz) = (x[l] - p.x, y[l] - p.y, z[l] - p.z);
            r2[l] = dx * dx + dy * dy + dz * dz;
        }
        f(c, r2);
    }
}

/// Applies `order` to `data` in place using `scratch` (`data[i] = old[order[i]]`).
pub fn permute<T: Copy + Send + Sync>(data: &mut Vec<T>, scratch: &mut Vec<T>, order: &[u32]) {
    scratch.clear();
    scratch.par_extend(order.par_iter().map(|&o| data[o as usize]));
    std::mem::swap(data, scratch);
}

/// [`permute`] of an f32 array through a u32 scratch (the bits copied back, unchanged), so
/// that the 4-byte arrays share one scratch buffer.
pub fn permute_bits(data: &mut [f32], scratch: &mut Vec<u32>, order: &[u32]) {
    scratch.clear();
    scratch.par_extend(order.par_iter().map(|&o| data[o as usize].to_bits()));
    data.par_iter_mut()
        .zip(scratch.par_iter())
        .with_min_len(4096)
        .for_each(|(d, &s)| *d = f32::from_bits(s));
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> f32 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 40) as f32 / (1u64 << 24) as f32
    }

    /// 1,500 random points in a 1 x 0.5 x 0.3 box, sorted into a grid of cell size h.
    pub(crate) fn random_points_in_grid(mut seed: u64, h: f32) -> (NeighbourGrid, Vec<Vec3A>) {
        let pts: Vec<Vec3A> = (0..1500)
            .map(|_| Vec3A::new(lcg(&mut seed), lcg(&mut seed) * 0.5, lcg(&mut seed) * 0.3))
            .collect();
        let mut grid = NeighbourGrid::new(h);
        grid.build(&pts);
        let mut sorted = pts;
        permute(&mut sorted, &mut Vec::new(), grid.order());
        (grid, sorted)
    }

    /// Every pair within h must be found through the 27 cells (compared with an O(n^2) scan).
    #[test]
    fn finds_all_pairs_within_h() {
        let h = 0.1;
        let (grid, sorted) = random_points_in_grid(7, h);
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

    /// The gathered neighbourhood finds the same neighbours as an O(n^2) scan (itself
    /// excluded), and pads with the particle itself to a multiple of 4; a kernel sum over its
    /// hits is the sum over every candidate, bit for bit.
    #[test]
    fn neighbourhood_finds_all_neighbours_within_h() {
        let h = 0.1;
        let poly6 = crate::sph::kernels::Poly6::new(h);
        let (grid, sorted) = random_points_in_grid(11, h);
        let mut nb = Neighbourhood::default();
        for (i, &p) in sorted.iter().enumerate() {
            nb.gather(&grid, &sorted, i);
            nb.within(p, h * h, i);
            let hits = nb.hits();
            assert_eq!(hits.len() % 4, 0);
            let mut found: Vec<usize> = hits
                .iter()
                .map(|&s| nb.index()[s as usize] as usize)
                .collect();
            let pad = found.iter().rev().take_while(|&&j| j == i).count();
            assert!(pad < 4, "particle {i}: {pad} padding entries");
            found.truncate(found.len() - pad);
            found.sort_unstable();
            let brute: Vec<usize> = (0..sorted.len())
                .filter(|&j| j != i && (sorted[j] - p).length_squared() < h * h)
                .collect();
            assert_eq!(found, brute, "particle {i}");
            for &s in hits {
                let q = sorted[nb.index()[s as usize] as usize];
                let s = s as usize;
                assert_eq!((nb.x()[s], nb.y()[s], nb.z()[s]), (q.x, q.y, q.z));
            }
            let w = |r2| poly6.w_r2(r2);
            assert_eq!(
                nb.sum_within(p, w).to_bits(),
                nb.sum(p, w).to_bits(),
                "particle {i}"
            );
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
