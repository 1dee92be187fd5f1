//! The fluid particles as a structure of arrays (SPlisHSPlasH's `SimulationData`: data apart
//! from the algorithms that use it).

use glam::Vec3A;

/// Structure of arrays for the fluid particles; all arrays share one ordering, which changes
/// every step (see [`crate::sph::neighbours::NeighbourGrid`]). `id` keeps each particle's identity across reorders.
#[derive(Default, Clone)]
pub struct Particles {
    pub pos: Vec<Vec3A>,
    pub vel: Vec<Vec3A>,
    /// The accelerations of the step, from the pressure solver's until the velocities are
    /// updated (DFSPH: then its close pairs' velocity change); after the integration, the
    /// positions the step started from (the guard's).
    pub acc: Vec<Vec3A>,
    pub rho: Vec<f32>,
    pub pressure: Vec<f32>,
    pub id: Vec<u32>,
    /// The id the next particle gets: ids stay unique when particles were removed.
    pub next_id: u32,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Heap bytes of the per-particle arrays (their capacities).
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        (self.pos.capacity() + self.vel.capacity() + self.acc.capacity()) * size_of::<Vec3A>()
            + (self.rho.capacity() + self.pressure.capacity()) * size_of::<f32>()
            + self.id.capacity() * size_of::<u32>()
    }

    /// Frees the arrays' unused capacity (the growth slack of the pushes that filled them).
    pub fn shrink_to_fit(&mut self) {
        self.pos.shrink_to_fit();
        self.vel.shrink_to_fit();
        self.acc.shrink_to_fit();
        self.rho.shrink_to_fit();
        self.pressure.shrink_to_fit();
        self.id.shrink_to_fit();
    }

    /// The id the next [`Particles::push`] hands out.
    pub fn next_id(&self) -> u32 {
        self.next_id.max(self.id.len() as u32)
    }

    pub fn push(&mut self, pos: Vec3A, vel: Vec3A, rho0: f32) {
        let id = self.next_id;
        self.next_id += 1;
        self.pos.push(pos);
        self.vel.push(vel);
        self.acc.push(Vec3A::ZERO);
        self.rho.push(rho0);
        self.pressure.push(0.0);
        self.id.push(id);
    }

    /// Keeps the particles for which `keep(i)` is true.
    pub fn retain(&mut self, keep: impl Fn(usize) -> bool) {
        let idx: Vec<usize> = (0..self.len()).filter(|&i| keep(i)).collect();
        fn pick<T: Copy>(v: &mut Vec<T>, idx: &[usize]) {
            *v = idx.iter().map(|&i| v[i]).collect();
        }
        pick(&mut self.pos, &idx);
        pick(&mut self.vel, &idx);
        pick(&mut self.acc, &idx);
        pick(&mut self.rho, &idx);
        pick(&mut self.pressure, &idx);
        pick(&mut self.id, &idx);
    }
}
