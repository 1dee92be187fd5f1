//! Query cell -> the head of its candidate list ([`super::nearest`]'s `CandidateLists`): a
//! dense index over bricks of cells with 4-byte packed heads where the cells fill their
//! bounding box, a hash map where they are sparse.

use glam::{I64Vec3, IVec3};
use rustc_hash::FxHashMap;

use super::voxelizer::{cell_key, cell_of_key};
use super::{map_bytes, vec_bytes};

/// One candidate list: `first` (u32::MAX for an empty list) and the pattern index, whose top
/// bit ([`UNIFORM_STENCIL`]) says that the 8 query cells from this one to +1 on each axis have
/// centres whose nearest voxels share one plane (so a particle amid those centres sees that
/// plane alone).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct ListHead {
    pub(super) first: u32,
    pub(super) pattern: u32,
}

pub(super) const UNIFORM_STENCIL: u32 = 1 << 31;

/// Query cells are indexed through bricks over their bounding box when that has at most this
/// many bricks per query cell (4 bytes each, against about 20-30 for a hash map entry).
pub(super) const DENSE_FACTOR: usize = 8;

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
pub(super) enum CellIndex {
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
pub(super) struct PackedHead(u32);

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
    pub(super) fn new(keys: &[u64], heads: &[ListHead], dense_factor: usize) -> CellIndex {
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

    pub(super) fn get(&self, cell: IVec3) -> Option<ListHead> {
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
    pub(super) fn set_uniform(&mut self, key: u64) {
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
    pub(super) fn heads(&self) -> Box<dyn Iterator<Item = ListHead> + '_> {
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

    pub(super) fn heap_bytes(&self) -> usize {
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
