//! DFSPH's per-particle wall terms, sum over the walls of grad F_i, of grad F_i . v_wall
//! (docs/dfsph.md) and of the contact weight C_i with its gradient and flux (docs/method.md
//! (M18), (M20)), kept only for the particles that have any: a particle farther than h from
//! every wall has none, and in a tank most particles are (about 4 % have terms in the 1M
//! bench). A particle costs 2 bytes, and 36 more with terms, against 36 for all of them.

use glam::Vec3;
use rayon::prelude::*;

use crate::sph::pairs::BLOCK;

/// One particle's wall terms.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Terms {
    /// Sum over the walls of grad F_i (the contact weight's included).
    pub grad: Vec3,
    /// Sum over the walls of grad F_i . v_wall.
    pub flux: f32,
    /// Sum over the walls of the contact weight C_i, which the density constraint adds.
    pub contact: f32,
    /// Sum over the walls of grad C_i and of grad C_i . v_wall, for the contact limit (M20).
    pub contact_grad: Vec3,
    pub contact_flux: f32,
}

/// Marks a particle without wall terms.
const NONE: u16 = u16::MAX;
const _: () = assert!(BLOCK < NONE as usize);

/// The wall terms of the particles, in blocks of [`BLOCK`] particles.
#[derive(Default)]
pub struct WallTerms {
    /// Per particle, its index in its block's terms, or [`NONE`].
    slot: Vec<u16>,
    /// Per block, the terms of its particles with terms.
    blocks: Vec<Vec<Terms>>,
}

impl WallTerms {
    /// Clears the terms of `n` particles and hands out the blocks to set them, in order.
    pub fn blocks_mut(&mut self, n: usize) -> impl IndexedParallelIterator<Item = BlockTerms<'_>> {
        self.slot.resize(n, NONE);
        self.blocks.resize_with(n.div_ceil(BLOCK), Vec::new);
        self.slot
            .par_chunks_mut(BLOCK)
            .zip(self.blocks.par_iter_mut())
            .map(|(slot, terms)| {
                terms.clear();
                BlockTerms { slot, terms }
            })
    }

    /// Particle `i`'s terms (zero without).
    #[inline]
    pub fn get(&self, i: usize) -> Terms {
        match self.slot[i] {
            NONE => Terms::default(),
            k => self.blocks[i / BLOCK][k as usize],
        }
    }

    pub fn heap_bytes(&self) -> usize {
        self.slot.capacity() * std::mem::size_of::<u16>()
            + self
                .blocks
                .iter()
                .map(|b| b.capacity() * std::mem::size_of::<Terms>())
                .sum::<usize>()
            + self.blocks.capacity() * std::mem::size_of::<Vec<Terms>>()
    }
}

/// One block's terms, set particle by particle.
pub struct BlockTerms<'a> {
    slot: &'a mut [u16],
    terms: &'a mut Vec<Terms>,
}

impl BlockTerms<'_> {
    /// Sets the terms of the block's particle `k`; kept unless all are +0 (what
    /// [`WallTerms::get`] gives without terms, so reading them back is exact; C's gradient
    /// and flux vanish where C does).
    pub fn set(&mut self, k: usize, terms: Terms) {
        let Terms {
            grad,
            flux,
            contact,
            ..
        } = terms;
        let zero = grad.to_array().iter().all(|c| c.to_bits() == 0)
            && flux.to_bits() == 0
            && contact.to_bits() == 0;
        self.slot[k] = if zero {
            NONE
        } else {
            self.terms.push(terms);
            (self.terms.len() - 1) as u16
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Terms read back exactly as set, zeros (and -0) included, across blocks.
    #[test]
    fn terms_read_back_as_set() {
        let n = 3 * BLOCK + 7;
        let term = |i: usize| {
            let (grad, flux, contact) = match i % 6 {
                0 => (Vec3::new(i as f32, -1.0, 0.5), 0.25 * i as f32, 0.0),
                1 => (Vec3::new(-0.0, 0.0, 0.0), 0.0, 0.0),
                2 => (Vec3::ZERO, -0.0, 0.0),
                3 => (Vec3::ZERO, 0.0, 0.5 * i as f32),
                4 => (Vec3::ZERO, 0.0, -0.0),
                _ => (Vec3::ZERO, 0.0, 0.0),
            };
            Terms {
                grad,
                flux,
                contact,
                ..Terms::default()
            }
        };
        let bits = |t: Terms| {
            (
                t.grad.to_array().map(f32::to_bits),
                t.flux.to_bits(),
                t.contact.to_bits(),
            )
        };
        let mut terms = WallTerms::default();
        for round in 0..2 {
            terms.blocks_mut(n).enumerate().for_each(|(b, mut block)| {
                for k in 0..BLOCK.min(n - b * BLOCK) {
                    block.set(k, term(b * BLOCK + k + round));
                }
            });
            for i in 0..n {
                assert_eq!(bits(terms.get(i)), bits(term(i + round)));
            }
        }
    }
}
