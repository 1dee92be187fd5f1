//! The nearest voxel to a point (SPEC sec. 4.3): per query cell, a precomputed list of the
//! voxels that can be nearest to a point in it, sorted by distance, scanned with an exact
//! stopping bound.

use glam::{I64Vec3, IVec3, Vec3A};
use rayon::prelude::*;
use rustc_hash::FxHashMap;

use super::voxelizer::{cell_key, cell_of_key, Grid, Voxel};
use super::{map_bytes, vec_bytes};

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

/// One candidate list: `first` (u32::MAX for an empty list) and the pattern index, whose top
/// bit ([`UNIFORM_STENCIL`]) says that the 8 query cells from this one to +1 on each axis have
/// centres whose nearest voxels share one plane (so a particle amid those centres sees that
/// plane alone).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct ListHead {
    first: u32,
    pattern: u32,
}

const UNIFORM_STENCIL: u32 = 1 << 31;

/// Query cells whose candidates are searched at once during the build: bounds the set-up's
/// transient lists to this many.
const BUILD_CHUNK: usize = 1 << 16;

/// Query cells are indexed through bricks over their bounding box when that has at most this
/// many bricks per query cell (4 bytes each, against about 20-30 for a hash map entry).
const DENSE_FACTOR: usize = 8;

/// A brick of the dense cell index is 2^BRICK_SHIFT cells on a side.
const BRICK_SHIFT: u32 = 2;
const BRICK_CELLS: usize = 1 << (3 * BRICK_SHIFT);

/// Query cell -> the head of its candidate list. Box tanks and compact meshes fill much of
/// their bounding box with query cells, and an array over bricks of 4 x 4 x 4 cells is then
/// both smaller and faster (no hashing, neighbouring cells close in memory) than a hash map,
/// and leaves out the bricks without query cells (a tank's inside); sparse layouts (a long
/// diagonal mesh) keep the map.
///
/// In a brick a head takes 4 bytes ([`PackedHead`]): its first voxel as a 16-bit difference
/// from the brick's least first voxel (voxels are numbered in cell order, so the query cells
/// of a brick see nearby voxels) and a 15-bit pattern index with the uniform-stencil flag. A
/// head that does not fit (a brick whose cells see voxels far apart in the numbering, as
/// where a tank's floor meets its walls, or more than 2^15 patterns) sits in `wide`.
#[derive(Clone, Debug)]
enum CellIndex {
    /// `bricks` over the bricks from cell `min` ((z, y, x)-major, `dims` bricks): the brick's
    /// slot, `u32::MAX` for a brick without query cells. Slot s holds the packed heads of its
    /// cells ((z, y, x)-major) at `packed[s * BRICK_CELLS..]`, relative to `base[s]`.
    Dense {
        min: IVec3,
        dims: IVec3,
        bricks: Vec<u32>,
        base: Vec<u32>,
        packed: Vec<PackedHead>,
        wide: FxHashMap<u64, ListHead>,
    },
    Sparse(FxHashMap<u64, ListHead>),
}

/// A list head in 4 bytes: the first voxel's difference from its brick's base in the high 16
/// bits, the pattern index (15 bits) and the uniform-stencil flag (bit 15) in the low 16.
/// [`PackedHead::NONE`]: no query cell; [`PackedHead::WIDE`]: the head is in the wide map.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct PackedHead(u32);

impl PackedHead {
    const NONE: PackedHead = PackedHead(u32::MAX);
    const WIDE: PackedHead = PackedHead(u32::MAX - 1);
    /// Largest first-voxel difference and pattern index a packed head holds.
    const MAX_DELTA: u32 = 0xfffd;
    const MAX_PATTERN: u32 = 0x7fff;
    const UNIFORM: u32 = 1 << 15;

    /// `head` relative to `base`, if it fits.
    fn pack(head: ListHead, base: u32) -> Option<PackedHead> {
        let pattern = head.pattern & !UNIFORM_STENCIL;
        let delta = head.first.checked_sub(base)?;
        (head.first != u32::MAX && delta <= Self::MAX_DELTA && pattern <= Self::MAX_PATTERN).then(
            || {
                let uniform = if head.pattern & UNIFORM_STENCIL != 0 {
                    Self::UNIFORM
                } else {
                    0
                };
                PackedHead(delta << 16 | uniform | pattern)
            },
        )
    }

    #[inline(always)]
    fn unpack(self, base: u32) -> ListHead {
        let uniform = if self.0 & Self::UNIFORM != 0 {
            UNIFORM_STENCIL
        } else {
            0
        };
        ListHead {
            first: base + (self.0 >> 16),
            pattern: (self.0 & Self::MAX_PATTERN) | uniform,
        }
    }
}

/// Cell `q` (from the dense index's `min`) as its brick's index among `dims` bricks and its
/// index within the brick; `None` outside the bricks.
#[inline(always)]
fn brick_address(q: I64Vec3, dims: I64Vec3) -> Option<(usize, usize)> {
    let b = I64Vec3::new(q.x >> BRICK_SHIFT, q.y >> BRICK_SHIFT, q.z >> BRICK_SHIFT);
    if q.cmplt(I64Vec3::ZERO).any() || b.cmpge(dims).any() {
        return None;
    }
    let m = (1 << BRICK_SHIFT) - 1;
    let within = ((q.z & m) << (2 * BRICK_SHIFT)) | ((q.y & m) << BRICK_SHIFT) | (q.x & m);
    Some((
        ((b.z * dims.y + b.y) * dims.x + b.x) as usize,
        within as usize,
    ))
}

impl CellIndex {
    /// Index of `heads[i]` for the sorted, distinct cell `keys[i]`.
    fn new(keys: &[u64], heads: &[ListHead], dense_factor: usize) -> CellIndex {
        if keys.is_empty() {
            return CellIndex::Sparse(FxHashMap::default());
        }
        // cells decoded from the keys on the fly: a materialized copy would be a transient
        // 12 bytes per query cell
        let cells = || keys.iter().map(|&k| cell_of_key(k));
        let (min, max) = cells().fold((IVec3::MAX, IVec3::MIN), |(lo, hi), c| {
            (lo.min(c), hi.max(c))
        });
        let span = (max - min).as_i64vec3();
        let dims = I64Vec3::new(
            span.x >> BRICK_SHIFT,
            span.y >> BRICK_SHIFT,
            span.z >> BRICK_SHIFT,
        ) + 1;
        let volume = dims.element_product() as u64;
        if volume > (dense_factor * keys.len()) as u64 {
            return CellIndex::Sparse(keys.iter().copied().zip(heads.iter().copied()).collect());
        }
        let address = |c: IVec3| {
            brick_address((c - min).as_i64vec3(), dims).expect("cells lie in their bounds")
        };
        // slots in order of first use: the cells come sorted, so a slab's bricks fill together;
        // a slot's base is the least first voxel of its cells
        let mut bricks = vec![u32::MAX; volume as usize];
        let mut base: Vec<u32> = Vec::new();
        for (c, head) in cells().zip(heads) {
            let brick = &mut bricks[address(c).0];
            if *brick == u32::MAX {
                *brick = base.len() as u32;
                base.push(u32::MAX);
            }
            let b = &mut base[*brick as usize];
            *b = (*b).min(head.first);
        }
        let mut packed = vec![PackedHead::NONE; base.len() * BRICK_CELLS];
        let mut wide = FxHashMap::default();
        for ((c, &head), &key) in cells().zip(heads).zip(keys) {
            let (brick, within) = address(c);
            let slot = bricks[brick] as usize;
            packed[slot * BRICK_CELLS + within] = PackedHead::pack(head, base[slot])
                .unwrap_or_else(|| {
                    wide.insert(key, head);
                    PackedHead::WIDE
                });
        }
        CellIndex::Dense {
            min,
            dims: dims.as_ivec3(),
            bricks,
            base,
            packed,
            wide,
        }
    }

    fn get(&self, cell: IVec3) -> Option<ListHead> {
        match self {
            CellIndex::Dense {
                min,
                dims,
                bricks,
                base,
                packed,
                wide,
            } => {
                // in i64: a far point's cell may sit at the ends of the i32 range
                let q = cell.as_i64vec3() - min.as_i64vec3();
                let (brick, within) = brick_address(q, dims.as_i64vec3())?;
                let slot = bricks[brick];
                if slot == u32::MAX {
                    return None;
                }
                match packed[slot as usize * BRICK_CELLS + within] {
                    PackedHead::NONE => None,
                    PackedHead::WIDE => wide.get(&cell_key(cell)?).copied(),
                    head => Some(head.unpack(base[slot as usize])),
                }
            }
            CellIndex::Sparse(map) => map.get(&cell_key(cell)?).copied(),
        }
    }

    /// Sets the uniform-stencil flag of the head of `key`'s cell (a cell of the index).
    fn set_uniform(&mut self, key: u64) {
        let flag = |head: &mut ListHead| head.pattern |= UNIFORM_STENCIL;
        match self {
            CellIndex::Dense {
                min,
                dims,
                bricks,
                packed,
                wide,
                ..
            } => {
                let q = (cell_of_key(key) - *min).as_i64vec3();
                let (brick, within) =
                    brick_address(q, dims.as_i64vec3()).expect("a cell of the index");
                let head = &mut packed[bricks[brick] as usize * BRICK_CELLS + within];
                match *head {
                    PackedHead::WIDE => flag(wide.get_mut(&key).expect("a wide head")),
                    PackedHead::NONE => panic!("not a cell of the index"),
                    _ => head.0 |= PackedHead::UNIFORM,
                }
            }
            CellIndex::Sparse(map) => flag(map.get_mut(&key).expect("a cell of the index")),
        }
    }

    /// Every head, in no particular order.
    fn heads(&self) -> Box<dyn Iterator<Item = ListHead> + '_> {
        match self {
            CellIndex::Dense {
                base, packed, wide, ..
            } => Box::new(
                packed
                    .chunks_exact(BRICK_CELLS)
                    .zip(base)
                    .flat_map(|(cells, &b)| {
                        cells
                            .iter()
                            .filter(|&&h| h != PackedHead::NONE && h != PackedHead::WIDE)
                            .map(move |h| h.unpack(b))
                    })
                    .chain(wide.values().copied()),
            ),
            CellIndex::Sparse(map) => Box::new(map.values().copied()),
        }
    }

    fn heap_bytes(&self) -> usize {
        match self {
            CellIndex::Dense {
                bricks,
                base,
                packed,
                wide,
                ..
            } => vec_bytes(bricks) + vec_bytes(base) + vec_bytes(packed) + map_bytes(wide),
            CellIndex::Sparse(map) => map_bytes(map),
        }
    }
}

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
        // heads with firsts far apart and pattern indices beyond 15 bits, so that some are
        // wide; every 5th uniform
        let heads: Vec<ListHead> = (0..keys.len() as u32)
            .map(|i| ListHead {
                first: if i % 7 == 0 { i * 40_000 } else { 1000 + i },
                pattern: if i % 11 == 0 { 40_000 + i } else { i % 50 },
            })
            .collect();
        let mut dense = CellIndex::new(&keys, &heads, 8);
        let mut sparse = CellIndex::new(&keys, &heads, 0);
        for &key in keys.iter().step_by(5) {
            dense.set_uniform(key);
            sparse.set_uniform(key);
        }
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
        let CellIndex::Dense { wide, .. } = &dense else {
            unreachable!()
        };
        assert!(!wide.is_empty());
        for (i, (&key, head)) in keys.iter().zip(&heads).enumerate() {
            let mut want = *head;
            if i % 5 == 0 {
                want.pattern |= UNIFORM_STENCIL;
            }
            assert_eq!(dense.get(cell_of_key(key)), Some(want), "head {i}");
        }
        let mut all: Vec<(u32, u32)> = dense.heads().map(|h| (h.first, h.pattern)).collect();
        all.sort_unstable();
        let mut want: Vec<(u32, u32)> = sparse.heads().map(|h| (h.first, h.pattern)).collect();
        want.sort_unstable();
        assert_eq!(all, want);
        assert_eq!(all.len(), keys.len());
    }
}
