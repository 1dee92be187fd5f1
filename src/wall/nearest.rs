//! The nearest voxel to a point (SPEC sec. 4.3): per query cell, a precomputed list of the
//! voxels that can be nearest to a point in it, sorted by distance, scanned with an exact
//! stopping bound.

use glam::{IVec3, Vec3A};
use rayon::prelude::*;
use rustc_hash::FxHashMap;

use super::cell_index::{CellIndex, ListHead, DENSE_FACTOR, UNIFORM_STENCIL};
use super::vec_bytes;
use super::voxelizer::{cell_key, cell_of_key, Grid, Voxel};

/// The voxel nearest to a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NearestVoxel {
    pub voxel: u32,
    /// `p.distance_squared(centre)`, in f32.
    pub distance_squared: f32,
    /// How many candidates the search looked at (for statistics).
    pub candidates_scanned: u32,
}

/// For every query cell c (grid cell within reach of some voxel, allowing for the cell's
/// size), the voxels that can be nearest to a point of c, sorted by distance to c's centre.
///
/// A point p of c is at most rho = sqrt(3) a / 2 from c, so its nearest voxel is within
/// D_c + rho of p and D_c + 2 rho of c (D_c: c to its nearest voxel centre), and matters only
/// if within reach + rho of c. Voxel centres are cell centres, so all of this is exact lattice
/// arithmetic. A candidate that a nearer one beats over the whole cell is dropped.
///
/// A list is stored as its first voxel plus a shared *pattern*, the other voxels' index
/// differences from the first: voxels are numbered in cell order, so along a flat face or a
/// straight edge neighbouring query cells see the same differences, and a box tank's millions
/// of lists share a few thousand patterns.
#[derive(Clone, Debug)]
pub(super) struct CandidateLists {
    /// Query cell -> its list's head.
    heads: CellIndex,
    /// Pattern i is `deltas[pattern_starts[i]..pattern_starts[i + 1]]`: each candidate's voxel
    /// index less the list's first (0 for the first itself), in the list's order.
    pattern_starts: Vec<u32>,
    deltas: Vec<i32>,
    cell_size: f32,
    inv_cell_size: f32,
    /// Added to |p - c| in the scan's stopping bound to absorb f32 rounding (length units).
    stop_slack: f32,
    reach_squared: f32,
}

/// Query cells whose candidates are searched at once during the build: bounds the set-up's
/// transient lists to this many.
const BUILD_CHUNK: usize = 1 << 16;

/// Candidates are checked for domination against this many nearest ones.
const DOMINATION_REFERENCES: usize = 4;

impl CandidateLists {
    /// Number of query cells with a list.
    pub(super) fn list_count(&self) -> usize {
        self.heads.heads().count()
    }

    /// Total entries of all lists.
    pub(super) fn entry_count(&self) -> usize {
        self.heads
            .heads()
            .map(|h| self.pattern(h.pattern).len())
            .sum()
    }

    /// The voxel of `cell` itself, if it has one: a list's candidates come nearest first, so a
    /// cell that is a voxel lists that voxel first (every voxel's cell is within reach).
    pub(super) fn voxel_in_cell(
        &self,
        voxels: &[Voxel],
        cell: IVec3,
        cell_size: f64,
    ) -> Option<u32> {
        let first = self.heads.get(cell)?.first;
        let voxel = voxels.get(first as usize)?;
        (voxel.cell(cell_size) == cell).then_some(first)
    }

    /// Number of distinct patterns the lists share.
    pub(super) fn pattern_count(&self) -> usize {
        self.pattern_starts.len() - 1
    }

    /// Heap bytes of the cell index, the list heads and the patterns.
    pub(super) fn heap_bytes(&self) -> usize {
        self.heads.heap_bytes() + vec_bytes(&self.pattern_starts) + vec_bytes(&self.deltas)
    }

    /// The deltas of the pattern a head names (its uniform-stencil bit ignored).
    #[inline(always)]
    fn pattern(&self, pattern: u32) -> &[i32] {
        let i = (pattern & !UNIFORM_STENCIL) as usize;
        &self.deltas[self.pattern_starts[i] as usize..self.pattern_starts[i + 1] as usize]
    }

    pub(super) fn build(
        voxels: &[Voxel],
        voxel_of_cell: &FxHashMap<u64, u32>,
        grid: Grid,
        reach: f64,
    ) -> CandidateLists {
        // voxel indices differ by less than 2^31, so a pattern's deltas fit an i32
        assert!(voxels.len() < 1 << 31, "too many voxels");
        let reach_cells = reach / grid.cell_size;
        let max_coordinate = voxels
            .iter()
            .map(|v| v.cell(grid.cell_size).abs().max_element())
            .max()
            .unwrap_or(0) as f64;
        // Half-size of the cell a query point is taken to lie in, in cells: widened so that f32
        // rounding (of the point's cell, the voxel centres and the distances, all growing with
        // the coordinates' magnitude) cannot make a dropped voxel the nearest.
        let half = 0.5 + 1e-3 + (max_coordinate + reach_cells + 2.0) * 2f64.powi(-18);
        let rho = 3f64.sqrt() * half;
        let cap = reach_cells + rho;
        let offsets = lattice_offsets(cap);
        let cells = query_cells(voxels, grid, &offsets);

        let mut patterns = Patterns::default();
        let mut heads = Vec::with_capacity(cells.len());
        for chunk in cells.chunks(BUILD_CHUNK) {
            let lists: Vec<Vec<u32>> = chunk
                .par_iter()
                .map(|&key| {
                    let search = (&offsets[..], voxel_of_cell, cap, rho);
                    undominated_candidates(cell_of_key(key), search, half)
                })
                .collect();
            heads.extend(lists.iter().map(|list| patterns.head(list)));
        }
        let mut index = CellIndex::new(&cells, &heads, DENSE_FACTOR);
        drop(heads);
        let first = |cell: IVec3| {
            let head = index.get(cell)?;
            (head.first != u32::MAX).then_some(head.first)
        };
        let uniform: Vec<u64> = cells
            .par_iter()
            .copied()
            .filter(|&key| stencil_is_uniform(cell_of_key(key), &first, voxels))
            .collect();
        for key in uniform {
            index.set_uniform(key);
        }
        let reach = reach as f32;
        CandidateLists {
            heads: index,
            pattern_starts: patterns.starts,
            deltas: patterns.deltas,
            cell_size: grid.cell_size as f32,
            inv_cell_size: (1.0 / grid.cell_size) as f32,
            stop_slack: ((half - 0.5) * grid.cell_size) as f32,
            reach_squared: reach * reach,
        }
    }

    /// The voxel of `cell`'s centre when the 8-cell stencil from `cell` is uniform.
    pub(super) fn uniform_plane(&self, cell: IVec3) -> Option<u32> {
        let head = self.heads.get(cell)?;
        (head.pattern & UNIFORM_STENCIL != 0).then_some(head.first)
    }

    /// The voxel nearest to the centre of `cell` (a query cell: one within reach of a voxel),
    /// the first of its candidates: they come sorted by their distance from the centre. Equal
    /// distances go to the lower (z, y, x) offset, not the lower voxel index as in `nearest`;
    /// either is a fixed choice per cell.
    pub(super) fn nearest_to_centre(&self, cell: IVec3) -> Option<u32> {
        let head = self.heads.get(cell)?;
        (head.first != u32::MAX).then_some(head.first)
    }

    pub(super) fn nearest(&self, voxels: &[Voxel], p: Vec3A) -> Option<NearestVoxel> {
        if !p.is_finite() {
            return None;
        }
        let cell = (p * self.inv_cell_size).floor();
        // Cells beyond the packable range are farther than the reach from every voxel.
        let head = self.heads.get(cell.as_ivec3())?;
        let centre = (cell + 0.5) * self.cell_size;
        let mut best = NearestVoxel {
            voxel: u32::MAX,
            distance_squared: f32::INFINITY,
            candidates_scanned: 0,
        };
        // |r - p| >= |r - c| - |p - c|, and candidates come sorted by |r - c|: once that bound
        // exceeds the best distance, no later candidate can be nearer.
        let from_centre = p.distance(centre) + self.stop_slack;
        let mut stop_squared = f32::INFINITY;
        for &delta in self.pattern(head.pattern) {
            let v = head.first.wrapping_add_signed(delta);
            let r = voxels[v as usize].centre();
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

/// The distinct patterns of the lists built so far, in order of first use.
#[derive(Default)]
struct Patterns {
    index: FxHashMap<Vec<i32>, u32>,
    starts: Vec<u32>,
    deltas: Vec<i32>,
}

impl Patterns {
    /// The head of `list` (voxel indices), its pattern added if new.
    fn head(&mut self, list: &[u32]) -> ListHead {
        if self.starts.is_empty() {
            self.starts.push(0);
        }
        let first = list.first().copied().unwrap_or(u32::MAX);
        // wrapping differences of u32 indices read as i32 are exact: indices stay below 2^31
        let key: Vec<i32> = list.iter().map(|&v| v.wrapping_sub(first) as i32).collect();
        let next = self.index.len() as u32;
        let pattern = *self.index.entry(key).or_insert_with_key(|key| {
            self.deltas.extend_from_slice(key);
            self.starts.push(self.deltas.len() as u32);
            next
        });
        ListHead { first, pattern }
    }
}

/// What the candidate search scans: lattice offsets sorted by length, the voxel of each cell,
/// the search radius `cap` and the cell's circumradius `rho` (both in cells).
type Search<'a> = (&'a [(IVec3, i32)], &'a FxHashMap<u64, u32>, f64, f64);

/// The voxels that can be nearest to a point of `cell` (cube of half-size `half` cells), nearest
/// first: every voxel within `cap` cells (`offsets` sorted by length), and within the first
/// found's distance + 2 `rho`, less those a nearer one dominates over the whole cell.
fn undominated_candidates(cell: IVec3, search: Search, half: f64) -> Vec<u32> {
    let (offsets, voxel_of_cell, cap, rho) = search;
    let mut found: Vec<(IVec3, u32)> = Vec::new();
    let mut limit = cap * cap;
    for &(offset, r2) in offsets {
        if r2 as f64 > limit {
            break;
        }
        let Some(&v) = cell_key(cell + offset).and_then(|k| voxel_of_cell.get(&k)) else {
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
}

/// Whether the centres of the 8 query cells from `cell` to +1 on each axis have nearest voxels
/// (`first`) on one plane.
fn stencil_is_uniform(
    cell: IVec3,
    first: &impl Fn(IVec3) -> Option<u32>,
    voxels: &[Voxel],
) -> bool {
    let Some(own) = first(cell) else {
        return false;
    };
    (1..8).all(|c| {
        let corner = cell + IVec3::new(c & 1, (c >> 1) & 1, (c >> 2) & 1);
        first(corner).is_some_and(|v| coplanar(&voxels[v as usize], &voxels[own as usize]))
    })
}

/// Whether two voxels' planes are the same plane (up to f32 rounding of their offsets), with
/// the same sidedness.
fn coplanar(a: &Voxel, b: &Voxel) -> bool {
    let offset = |v: &Voxel| v.centre().dot(v.normal()) - v.d;
    let scale = 1e-6 * (1.0 + a.centre().abs().max_element() + b.centre().abs().max_element());
    a.two_sided() == b.two_sided()
        && a.normal().dot(b.normal()) > 1.0 - 1e-6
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

/// Keys of all cells within the offsets' radius of some voxel, sorted. Built one z layer of
/// query cells at a time from the voxels of the layers within reach (voxels come sorted by
/// cell, z major), so that the set-up holds one layer's duplicates at a time, not all of them.
fn query_cells(voxels: &[Voxel], grid: Grid, offsets: &[(IVec3, i32)]) -> Vec<u64> {
    let cells: Vec<IVec3> = voxels.iter().map(|v| v.cell(grid.cell_size)).collect();
    let (Some(first), Some(last)) = (cells.first(), cells.last()) else {
        return Vec::new();
    };
    let n = offsets.iter().map(|(o, _)| o.z.abs()).max().unwrap_or(0);
    // offsets by their z, from -n to n
    let mut by_z: Vec<Vec<IVec3>> = vec![Vec::new(); 2 * n as usize + 1];
    for &(o, _) in offsets {
        by_z[(o.z + n) as usize].push(o);
    }
    let layers: Vec<Vec<u64>> = (first.z - n..=last.z + n)
        .into_par_iter()
        .map(|z| {
            let from = cells.partition_point(|c| c.z < z - n);
            let to = cells.partition_point(|c| c.z <= z + n);
            let mut keys: Vec<u64> = cells[from..to]
                .iter()
                .flat_map(|&c| {
                    by_z[(z - c.z + n) as usize]
                        .iter()
                        .filter_map(move |&o| cell_key(c + o))
                })
                .collect();
            keys.sort_unstable();
            keys.dedup();
            keys.shrink_to_fit();
            keys
        })
        .collect();
    let mut keys = Vec::with_capacity(layers.iter().map(Vec::len).sum());
    for layer in layers {
        keys.extend_from_slice(&layer);
    }
    keys
}
