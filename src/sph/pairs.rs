//! The neighbour pairs within h of one step, for a solver that visits them many times
//! (DFSPH's density pass, its Jacobi iterations and its viscosity pass).
//!
//! A pair is the neighbour's index j, r_ij = x_i - x_j and the density kernel's factor
//! ws = m |grad W(r_ij)| / r of the density kernel. The positions do not move while the pairs are used, so
//! r and ws are recomputed from them, bit for bit as they were found, and only which
//! particles are neighbours needs keeping. A particle's neighbours are found among the
//! particles of the 27 grid cells around its cell ([`Neighbourhood`]: about 216 candidates at
//! h = 4r, of which about 34 are within h). The particles are taken in blocks of [`BLOCK`]
//! consecutive (sorted) particles, and a block keeps its pairs in one of three forms:
//!
//! - [`Form::Pairs`]: each pair whole, 20 bytes (up to about 700 bytes a particle), read as
//!   they are;
//! - [`Form::Indices`]: each neighbour's index, 4 bytes a pair (about 140 bytes a particle);
//! - [`Form::Bits`]: one bit per candidate (about 27 bytes a particle); a pass over the pairs
//!   lists the cell's candidates again (shared by the cell's particles) and reads the bits,
//!   which spares the distance tests but not the listing.
//!
//! The cache takes at most a budget of bytes (`[simulation] pair_cache_mb`): the fastest form
//! the last step's pairs fit in it whole (pairs, then indices), else bits; the blocks beyond
//! the budget keep nothing,
//! and their pairs are found again with the distance tests each time they are visited, as the
//! first pass found them. Every form gives a particle's pairs in the same order with the same
//! values, so the budget changes the speed and the memory, never a result.
use std::sync::atomic::{AtomicUsize, Ordering};

use glam::{Vec3, Vec3A};
use rayon::prelude::*;

use super::kernels::{DensityKernel, Kernels};
use super::neighbours::{NeighbourGrid, Neighbourhood};
use super::pair_block::CachedBlock;
pub use super::pair_block::Form;

/// Particles per block (one parallel task each).
pub const BLOCK: usize = 512;

/// The automatic budget for `n` particles: 32 MiB or 32 bytes a particle, whichever is more.
/// Bits take about 28 bytes a particle (216 candidates at h = 4r, a few more where the fluid
/// is compressed), so every pair is cached: whole up to about 45,000 particles (the fastest
/// form, up to about 700 bytes a particle), as indices up to about 220,000 (about 140 bytes a
/// particle) and as bits beyond, where indices would about double a particle's memory
/// (docs/performance.md, "DFSPH").
pub fn auto_budget(n: usize) -> usize {
    (32 << 20).max(32 * n)
}

/// One neighbour j of particle i within h.
#[derive(Clone, Copy, Debug)]
pub struct Pair {
    pub j: u32,
    /// x_i - x_j.
    pub r: Vec3,
    /// m grad W(r_ij) = -ws r.
    pub ws: f32,
}

/// What the pairs are found and computed from: the sorted positions, their grid, h^2, the
/// density kernel and the particle mass.
#[derive(Clone, Copy)]
pub struct PairGeometry<'a> {
    pub pos: &'a [Vec3A],
    pub grid: &'a NeighbourGrid,
    pub h: f32,
    pub kernels: Kernels,
    pub kernel: DensityKernel,
    pub mass: f32,
}

impl PairGeometry<'_> {
    /// The pair of `i` (at `xi`) and `j`.
    #[inline(always)]
    fn pair(&self, xi: Vec3A, j: u32) -> Pair {
        let r = Vec3::from(xi - self.pos[j as usize]);
        let ws = self.mass
            * self
                .kernels
                .density_grad_over_r(self.kernel, r.length_squared());
        Pair { j, r, ws }
    }

    /// The neighbours of `i` within h (itself excluded) into `js`, in the order of the
    /// neighbourhood's search.
    fn find(&self, i: usize, nb: &mut Neighbourhood, js: &mut Vec<u32>) {
        nb.gather(self.grid, self.pos, i);
        nb.within(self.pos[i], self.h * self.h, i);
        js.extend(
            nb.hits()
                .iter()
                .map(|&slot| nb.index()[slot as usize])
                .filter(|&j| j as usize != i), // the padding
        );
    }
}

/// Neighbours per particle assumed before a step has counted them (h = 4r: about 34 at rest).
const ASSUMED_NEIGHBOURS: usize = 40;

/// The step's pairs, cached per block within a byte budget.
#[derive(Default)]
pub struct PairList {
    blocks: Vec<CachedBlock>,
    /// Bytes the blocks found so far claimed (the cached ones, and the first that did not fit).
    used: AtomicUsize,
    /// Pairs the last [`Self::find`] found.
    pairs: AtomicUsize,
}

/// A thread's scratch for finding and listing pairs.
#[derive(Default)]
pub struct PairScratch {
    nb: Neighbourhood,
    js: Vec<u32>,
    /// The candidates of the cell `cell` (sorted-index range), in the neighbourhood's order.
    candidates: Vec<u32>,
    cell: std::ops::Range<usize>,
    /// The next particle a block of bits expects, and where its bits begin.
    next: usize,
    bit: usize,
    /// The pairs computed from `js`.
    pairs: Vec<Pair>,
}

/// The pairs of the particle at `xi` and each of `js`, computed into `pairs`.
fn computed<'s>(pairs: &'s mut Vec<Pair>, js: &[u32], xi: Vec3A, g: &PairGeometry) -> &'s [Pair] {
    pairs.clear();
    pairs.extend(js.iter().map(|&j| g.pair(xi, j)));
    pairs
}

impl PairScratch {
    /// The pairs of the particle at `xi` and each of `self.js`.
    fn computed(&mut self, xi: Vec3A, g: &PairGeometry) -> &[Pair] {
        computed(&mut self.pairs, &self.js, xi, g)
    }

    /// Lists the candidates of the cell of sorted particle `i`, unless they are listed.
    fn list_candidates(&mut self, g: &PairGeometry, i: usize) {
        if self.cell.contains(&i) {
            return;
        }
        let p = g.pos[i];
        self.cell = g.grid.cell_range(p);
        self.candidates.clear();
        let candidates = &mut self.candidates;
        g.grid
            .for_each_neighbour_range(p, |s, e| candidates.extend(s as u32..e as u32));
    }
}

/// The neighbourhood's candidates without its padding.
fn candidate_count(nb: &Neighbourhood) -> usize {
    let index = nb.index();
    index.len() - index.iter().rev().take_while(|&&j| j == u32::MAX).count()
}

impl PairList {
    /// Heap bytes of the cache.
    pub fn heap_bytes(&self) -> usize {
        self.blocks.iter().map(CachedBlock::bytes).sum::<usize>()
            + self.blocks.capacity() * std::mem::size_of::<CachedBlock>()
    }

    /// Blocks of [`BLOCK`] particles whose pairs are cached in `form`.
    pub fn blocks_in(&self, form: Form) -> usize {
        self.blocks.iter().filter(|b| b.form == form).count()
    }

    /// Finds the pairs of `n` particles anew (the positions moved), block by block in
    /// parallel: each [`PairFinder`] finds the pairs of its particles and, when done, keeps
    /// them if the cache then holds at most `budget` bytes; as indices if the last step's
    /// pairs fit the budget so, else as bits. The blocks a thread reaches after the budget is
    /// spent keep nothing.
    pub fn find<'a>(
        &'a mut self,
        n: usize,
        geometry: PairGeometry<'a>,
        budget: usize,
    ) -> impl IndexedParallelIterator<Item = PairFinder<'a>> + 'a {
        let last = *self.pairs.get_mut();
        let pairs = if last > 0 {
            last
        } else {
            ASSUMED_NEIGHBOURS * n
        };
        // with the slack `CachedBlock::trim` may leave
        let slack = |bytes: usize| bytes * 17 / 16;
        let as_pairs = slack(pairs * std::mem::size_of::<Pair>() + n * 4);
        let as_indices = slack((pairs + n) * 4);
        let form = if as_pairs <= budget {
            Form::Pairs
        } else if as_indices <= budget {
            Form::Indices
        } else {
            Form::Bits
        };
        self.blocks
            .resize_with(n.div_ceil(BLOCK), CachedBlock::default);
        *self.used.get_mut() = 0;
        *self.pairs.get_mut() = 0;
        let (used, found) = (&self.used, &self.pairs);
        self.blocks
            .par_iter_mut()
            .enumerate()
            .map(move |(b, block)| {
                let form = if used.load(Ordering::Relaxed) < budget {
                    form
                } else {
                    Form::None
                };
                block.reset(form);
                PairFinder {
                    next: b * BLOCK,
                    end: n.min((b + 1) * BLOCK),
                    bit: 0,
                    pairs: 0,
                    block,
                    form,
                    geometry,
                    used,
                    found,
                    budget,
                }
            })
    }

    /// The blocks of the pairs found last, for a parallel loop over them (zipped with the
    /// per-particle arrays in chunks of [`BLOCK`]).
    pub fn blocks<'a>(
        &'a self,
        geometry: PairGeometry<'a>,
    ) -> impl IndexedParallelIterator<Item = BlockPairs<'a>> + 'a {
        self.blocks
            .par_iter()
            .enumerate()
            .map(move |(b, block)| BlockPairs {
                first: b * BLOCK,
                block,
                geometry,
            })
    }
}

/// Finds the pairs of one block's particles, which must be asked for in increasing order, all
/// of them; when it is dropped the block keeps them if the budget has room.
pub struct PairFinder<'a> {
    /// The particle expected next, the block's end, and where the next particle's bits begin.
    next: usize,
    end: usize,
    bit: usize,
    /// Pairs found in this block.
    pairs: usize,
    block: &'a mut CachedBlock,
    /// The form the pairs are recorded in (the budget had room when the block began).
    form: Form,
    geometry: PairGeometry<'a>,
    used: &'a AtomicUsize,
    found: &'a AtomicUsize,
    budget: usize,
}

impl PairFinder<'_> {
    /// The pairs of particle `i`.
    pub fn of<'s>(&'s mut self, i: usize, scratch: &'s mut PairScratch) -> PairIter<'s> {
        let g = self.geometry;
        scratch.js.clear();
        g.find(i, &mut scratch.nb, &mut scratch.js);
        self.pairs += scratch.js.len();
        if i != self.next {
            self.form = Form::None; // out of order: the block keeps nothing
        }
        self.next = i + 1;
        let xi = g.pos[i];
        let block = &mut *self.block;
        match self.form {
            Form::None => {}
            Form::Pairs => {
                let from = block.pairs.len();
                block
                    .pairs
                    .extend(scratch.js.iter().map(|&j| g.pair(xi, j)));
                block.start.push(block.pairs.len() as u32);
                return block.pairs[from..].iter().copied();
            }
            Form::Indices => {
                block.j.extend_from_slice(&scratch.js);
                block.start.push(block.j.len() as u32);
            }
            Form::Bits => {
                for &slot in scratch.nb.hits() {
                    if scratch.nb.index()[slot as usize] as usize != i {
                        block.set(self.bit + slot as usize);
                    }
                }
                self.bit += candidate_count(&scratch.nb);
            }
        }
        scratch.computed(xi, &g).iter().copied()
    }

    /// Sum of `w(r^2)` over the candidates of particle `i`, itself included, bit for bit
    /// [`Neighbourhood::sum`] (`w` vanishing from h on); right after [`Self::of`] of `i`,
    /// from the pairs it found ([`Neighbourhood::sum_within`]): no second gather, and a
    /// sixth of the kernel evaluations.
    #[inline]
    pub fn candidate_sum(&self, i: usize, scratch: &PairScratch, w: impl Fn(f32) -> f32) -> f32 {
        debug_assert_eq!(
            self.next,
            i + 1,
            "candidate_sum of the particle `of` found last"
        );
        scratch.nb.sum_within(self.geometry.pos[i], w)
    }
}

impl Drop for PairFinder<'_> {
    fn drop(&mut self) {
        self.found.fetch_add(self.pairs, Ordering::Relaxed);
        let block = &mut *self.block;
        if self.form == Form::None || self.next != self.end {
            block.reset(Form::None); // not recorded, or not every particle was asked for
            return;
        }
        if self.form == Form::Bits {
            block.bits.resize(self.bit.div_ceil(64), 0);
        }
        block.trim();
        let bytes = block.bytes();
        // a block that does not fit stays counted: the budget is spent, and the blocks begun
        // after it keep nothing
        if self.used.fetch_add(bytes, Ordering::Relaxed) + bytes <= self.budget {
            block.form = self.form;
        } else {
            block.reset(Form::None);
        }
    }
}

/// The pairs of one particle, as a block stores them or as computed into the scratch (one
/// iterator type for every form, so the solver's loops over them have no branch on it).
pub type PairIter<'a> = std::iter::Copied<std::slice::Iter<'a, Pair>>;

/// The pairs of one block of particles, as cached or found anew.
pub struct BlockPairs<'a> {
    first: usize,
    block: &'a CachedBlock,
    geometry: PairGeometry<'a>,
}

impl BlockPairs<'_> {
    /// The pairs of particle `i` of this block, as [`PairFinder::of`] found them; with bits,
    /// fastest when the block's particles are asked for in increasing order.
    #[inline]
    pub fn of<'s>(&'s self, i: usize, scratch: &'s mut PairScratch) -> PairIter<'s> {
        self.pairs_of(i, scratch).iter().copied()
    }

    /// [`Self::of`] as a slice, for a loop that takes the pairs a few lanes at a time.
    #[inline(always)]
    pub fn pairs_of<'s>(&'s self, i: usize, scratch: &'s mut PairScratch) -> &'s [Pair] {
        let block = self.block;
        // the common form inline in the passes' loops, the others behind a call
        if block.form == Form::Pairs {
            let k = i - self.first;
            return &block.pairs[block.start[k] as usize..block.start[k + 1] as usize];
        }
        self.computed_pairs(i, scratch)
    }

    /// [`Self::pairs_of`] of a block whose form keeps no whole pairs.
    #[inline(never)]
    fn computed_pairs<'s>(&'s self, i: usize, scratch: &'s mut PairScratch) -> &'s [Pair] {
        let g = self.geometry;
        let block = self.block;
        let xi = g.pos[i];
        match block.form {
            Form::Indices => {
                let k = i - self.first;
                let js = &block.j[block.start[k] as usize..block.start[k + 1] as usize];
                return computed(&mut scratch.pairs, js, xi, &g);
            }
            Form::Bits => self.read_bits(i, scratch),
            Form::Pairs => unreachable!("whole pairs are read in `pairs_of`"),
            Form::None => {
                scratch.js.clear();
                g.find(i, &mut scratch.nb, &mut scratch.js);
            }
        }
        scratch.computed(xi, &g)
    }

    /// The neighbours of `i` from the block's bits into `scratch.js`.
    fn read_bits(&self, i: usize, scratch: &mut PairScratch) {
        let g = &self.geometry;
        if i != scratch.next || i == self.first {
            // where the bits of particle i begin: after those of the block's earlier
            // particles, one per candidate of each one's cell
            scratch.bit = 0;
            for k in self.first..i {
                scratch.list_candidates(g, k);
                scratch.bit += scratch.candidates.len();
            }
        }
        scratch.list_candidates(g, i);
        let PairScratch {
            js,
            candidates,
            bit,
            next,
            ..
        } = scratch;
        let (count, start) = (candidates.len(), *bit);
        // into a slice with a local count: pushes would reload the length each time
        js.resize(count, 0);
        let mut found = 0;
        for base in (0..count).step_by(64) {
            let mut word = self.block.word_at(start + base);
            if count - base < 64 {
                word &= (1 << (count - base)) - 1;
            }
            while word != 0 {
                let slot = base + word.trailing_zeros() as usize;
                js[found] = candidates[slot];
                found += 1;
                word &= word - 1;
            }
        }
        js.truncate(found);
        *bit += count;
        *next = i + 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::neighbours::tests::random_points_in_grid;

    /// Each particle's pairs, each as the bits of j, r and ws.
    type Listing = Vec<Vec<[u32; 5]>>;

    /// Every particle's pairs as (j, r, ws) bits, from a pass over the blocks after `find`
    /// with `budget`, and from `find` itself; with the forms the blocks took.
    fn pairs_with_budget(
        pos: &[Vec3A],
        grid: &NeighbourGrid,
        budget: usize,
    ) -> (Listing, Listing, Vec<(Form, usize)>) {
        let g = PairGeometry {
            pos,
            grid,
            h: 0.1,
            kernels: Kernels::new(0.1),
            kernel: DensityKernel::Poly6,
            mass: 0.5,
        };
        let bits = |p: Pair| {
            [
                p.j,
                p.r.x.to_bits(),
                p.r.y.to_bits(),
                p.r.z.to_bits(),
                p.ws.to_bits(),
            ]
        };
        let mut list = PairList::default();
        let mut found = Vec::new();
        for (b, mut finder) in list
            .find(pos.len(), g, budget)
            .collect::<Vec<_>>()
            .into_iter()
            .enumerate()
        {
            let mut scratch = PairScratch::default();
            for i in b * BLOCK..pos.len().min((b + 1) * BLOCK) {
                found.push(finder.of(i, &mut scratch).map(bits).collect());
            }
        }
        let blocks: Vec<BlockPairs> = list.blocks(g).collect();
        let mut listed: Listing = Vec::new();
        for (b, block) in blocks.iter().enumerate() {
            let mut scratch = PairScratch::default();
            for i in b * BLOCK..pos.len().min((b + 1) * BLOCK) {
                listed.push(block.of(i, &mut scratch).map(bits).collect());
            }
        }
        // out of order, a block of bits finds where each particle's bits begin
        for (b, block) in blocks.iter().enumerate() {
            let mut scratch = PairScratch::default();
            let first = b * BLOCK;
            for (k, want) in listed[first..pos.len().min(first + BLOCK)]
                .iter()
                .enumerate()
                .rev()
            {
                let again: Vec<[u32; 5]> = block.of(first + k, &mut scratch).map(bits).collect();
                assert_eq!(&again, want, "particle {} out of order", first + k);
            }
        }
        drop(blocks);
        let forms = list.blocks.iter().map(|b| (b.form, b.bytes())).collect();
        (found, listed, forms)
    }

    /// Each form, and a budget that holds only some blocks, lists every particle's pairs
    /// exactly as the first pass found them (same order, same bits), and those are the
    /// neighbours within h.
    #[test]
    fn every_form_lists_the_pairs_found() {
        let (grid, pos) = random_points_in_grid(5, 0.1);
        let (reference, listed, forms) = pairs_with_budget(&pos, &grid, 0);
        assert_eq!(reference, listed);
        assert!(forms
            .iter()
            .all(|&(f, bytes)| f == Form::None && bytes == 0));
        for (i, pairs) in reference.iter().enumerate() {
            let mut js: Vec<u32> = pairs.iter().map(|p| p[0]).collect();
            js.sort_unstable();
            let brute: Vec<u32> = (0..pos.len() as u32)
                .filter(|&j| j as usize != i && (pos[j as usize] - pos[i]).length_squared() < 0.01)
                .collect();
            assert_eq!(js, brute, "particle {i}");
        }
        let pairs: usize = reference.iter().map(Vec::len).sum();
        // all as indices; all as bits (the first step assumes 40 neighbours a particle, more
        // than this sparse cloud has); the first block as bits only
        let as_bits = (pairs + pos.len()) * 4;
        let (_, _, all_bits) = pairs_with_budget(&pos, &grid, as_bits);
        let first_block = all_bits[0].1;
        for (budget, want) in [
            (usize::MAX, [Form::Pairs; 3]),
            (as_bits * 2, [Form::Indices; 3]),
            (as_bits, [Form::Bits; 3]),
            (first_block, [Form::Bits, Form::None, Form::None]),
        ] {
            let (found, listed, forms) = pairs_with_budget(&pos, &grid, budget);
            let forms: Vec<Form> = forms.iter().map(|f| f.0).collect();
            assert_eq!(forms, want, "budget {budget}");
            assert_eq!(found, reference, "budget {budget}");
            assert_eq!(listed, reference, "budget {budget}");
        }
    }
}
