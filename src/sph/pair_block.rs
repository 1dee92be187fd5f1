//! How one block of [`super::pairs::BLOCK`] particles keeps its pairs: the forms, their
//! buffers and the bits' packing.

use super::pairs::Pair;

/// How a block keeps its pairs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Form {
    /// Nothing: the pairs are found again with the distance tests.
    #[default]
    None,
    /// Particle k of the block has the pairs `pairs[start[k]..start[k + 1]]`.
    Pairs,
    /// Particle k of the block has neighbours `j[start[k]..start[k + 1]]`.
    Indices,
    /// One bit per candidate of each particle's cell, one run per particle in order, packed
    /// into words.
    Bits,
}

/// One block's cached pairs.
#[derive(Default)]
pub(super) struct CachedBlock {
    pub(super) form: Form,
    pub(super) start: Vec<u32>,
    pub(super) pairs: Vec<Pair>,
    pub(super) j: Vec<u32>,
    pub(super) bits: Vec<u64>,
}

impl CachedBlock {
    pub(super) fn bytes(&self) -> usize {
        (self.start.capacity() + self.j.capacity()) * std::mem::size_of::<u32>()
            + self.pairs.capacity() * std::mem::size_of::<Pair>()
            + self.bits.capacity() * std::mem::size_of::<u64>()
    }

    /// Empties the block for `form`, keeping that form's buffers.
    pub(super) fn reset(&mut self, form: Form) {
        let keep = std::mem::take(self);
        if form == Form::Pairs || form == Form::Indices {
            self.start = keep.start;
            self.start.clear();
            self.start.push(0);
        }
        if form == Form::Pairs {
            self.pairs = keep.pairs;
            self.pairs.clear();
        } else if form == Form::Indices {
            self.j = keep.j;
            self.j.clear();
        } else if form == Form::Bits {
            self.bits = keep.bits;
            self.bits.clear();
        }
    }

    /// Sets bit `at`, growing the words as needed.
    pub(super) fn set(&mut self, at: usize) {
        let word = at / 64;
        if word >= self.bits.len() {
            self.bits.resize(word + 1, 0);
        }
        self.bits[word] |= 1 << (at % 64);
    }

    /// The 64 bits from bit `at` on (zeros past the end).
    #[inline(always)]
    pub(super) fn word_at(&self, at: usize) -> u64 {
        let (word, shift) = (at / 64, at % 64);
        let lo = self.bits.get(word).map_or(0, |w| w >> shift);
        if shift == 0 {
            return lo;
        }
        lo | self.bits.get(word + 1).map_or(0, |w| w << (64 - shift))
    }

    /// Frees the slack of the pushes' doubling, leaving a little room to grow.
    pub(super) fn trim(&mut self) {
        fn trim<T>(v: &mut Vec<T>) {
            let len = v.len();
            if v.capacity() > len + len / 8 {
                v.shrink_to(len + len / 16);
            }
        }
        trim(&mut self.start);
        trim(&mut self.pairs);
        trim(&mut self.j);
        trim(&mut self.bits);
    }
}
