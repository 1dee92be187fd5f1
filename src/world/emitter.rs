//! Round jets of fresh particles (`[[emitter]]`).

use glam::{DVec3, Vec3A};
use serde::{Deserialize, Serialize};

use crate::boundary::Wall;
use crate::scene::EmitterSpec;
use crate::solver::Solver;
use crate::sph::particles::Particles;
use crate::sph::resolution::Resolution;

/// Fraction of the spacing 2r that a new layer keeps from every particle (a lattice
/// neighbour is at 1).
const CLEARANCE: f32 = 0.95;

/// A round jet of fresh particles (SPEC sec. 11 `[[emitter]]`).
#[derive(Clone, Debug)]
pub struct Emitter {
    pub position: Vec3A,
    pub direction: Vec3A,
    pub speed: f32,
    pub start: f64,
    pub end: f64,
    /// Lattice points of the jet's disk (spacing 2r), relative to `position`.
    disk: Vec<Vec3A>,
    /// The particle spacing 2r: a layer is emitted each time the last one has moved this far.
    spacing: f32,
    /// How far the last emitted layer is ahead of the disk along `direction`, as last measured
    /// (or, before the first layer and while none of the last layer is left, as it would be at
    /// jet speed).
    travelled: f32,
    /// Ids of the last emitted layer: `first .. first + count` (ids are handed out in order and
    /// survive the solver's reorders). None before the first layer.
    last_layer: Option<(u32, u32)>,
}

/// What of an emitter changes during a run (kept in checkpoints).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EmitterState {
    pub travelled: f32,
    pub last_layer: Option<(u32, u32)>,
}

impl Emitter {
    pub fn state(&self) -> EmitterState {
        EmitterState {
            travelled: self.travelled,
            last_layer: self.last_layer,
        }
    }

    pub fn restore(&mut self, state: &EmitterState) {
        self.travelled = state.travelled;
        self.last_layer = state.last_layer;
    }

    /// Emits the layers due after a step of `dt` ending at `time`: a new layer each time the
    /// last one has actually moved 2r along the jet (its particles' mean displacement), so a
    /// jet onto a wall stalls with its fluid instead of piling layers onto it.
    pub fn emit(&mut self, solver: &mut Solver, time: f64, dt: f32) -> usize {
        if time < self.start || time - dt as f64 >= self.end {
            return 0;
        }
        let spacing = self.spacing;
        self.travelled = match self.layer_advance(&solver.particles) {
            Some(d) => d,
            // nothing to measure: the jet's own speed
            None => self.travelled + self.speed * dt,
        };
        // after a stall the last layer may be far downstream: the gap is not back-filled (its
        // layers would land wherever the jet's fluid has gone, a wall's inside included), the
        // next layer leaves the disk as if issued at this step's start
        let reach = self.speed * dt;
        if self.travelled > reach + 2.0 * spacing {
            self.travelled = reach + spacing;
        }
        let mut emitted = 0;
        while self.travelled >= spacing {
            // the new layer sits 2r behind the last one
            let base = self.position + self.direction * (self.travelled - spacing);
            if !self.is_clear(&solver.particles, base) {
                // fluid thrown back into the nozzle: wait until it has gone
                break;
            }
            self.travelled -= spacing;
            let first = solver.particles.next_id();
            for &q in &self.disk {
                solver.add_particle(base + q, self.direction * self.speed);
            }
            debug_assert_eq!(
                solver.particles.id.last().copied(),
                Some(first + self.disk.len() as u32 - 1)
            );
            self.last_layer = Some((first, self.disk.len() as u32));
            emitted += self.disk.len();
        }
        emitted
    }

    /// Mean distance of the last layer's remaining particles ahead of the disk along the jet;
    /// None before the first layer or when all of it has gone (left the domain).
    fn layer_advance(&self, particles: &Particles) -> Option<f32> {
        let (first, count) = self.last_layer?;
        let (mut sum, mut n) = (0.0f64, 0u32);
        for (p, &id) in particles.pos.iter().zip(&particles.id) {
            if id.wrapping_sub(first) < count {
                sum += (*p - self.position).dot(self.direction) as f64;
                n += 1;
            }
        }
        (n > 0).then(|| (sum / n as f64) as f32)
    }

    /// Whether a layer at `base` keeps [`CLEARANCE`] times the spacing from every particle:
    /// a layer placed onto fluid (splashed back against the jet) would start compressed and
    /// blow it apart.
    fn is_clear(&self, particles: &Particles, base: Vec3A) -> bool {
        let c = CLEARANCE * self.spacing;
        let radius = self.disk.iter().map(|q| q.length()).fold(0.0, f32::max) + c;
        particles.pos.iter().all(|&p| {
            let d = p - base;
            let along = d.dot(self.direction);
            if along.abs() >= c || (d - self.direction * along).length() > radius {
                return true;
            }
            self.disk.iter().all(|&q| d.distance_squared(q) >= c * c)
        })
    }

    /// The disk's lattice points in the world (the centre among them).
    pub fn disk_points(&self) -> impl Iterator<Item = Vec3A> + '_ {
        self.disk.iter().map(|&q| self.position + q)
    }

    /// Checks that the disk starts in the fluid: no point of it inside a wall's material at
    /// t = 0 (the walls' independent inside test) or outside `domain`. `key` names the
    /// emitter (`emitter[i]`) in the one-line error.
    pub fn check_placement(
        &self,
        key: &str,
        walls: &[Wall],
        domain: (Vec3A, Vec3A),
    ) -> Result<(), String> {
        let (lo, hi) = domain;
        for p in self.disk_points() {
            if p.cmplt(lo).any() || p.cmpgt(hi).any() {
                return Err(format!(
                    "{key}: its disk point {:?} lies outside simulation.domain ({:?} .. {:?}): \
                     move {key}.position or widen the domain",
                    p.to_array(),
                    lo.to_array(),
                    hi.to_array()
                ));
            }
            for (j, w) in walls.iter().enumerate() {
                if w.contains_at(0.0)(p) {
                    return Err(format!(
                        "{key}: its disk point {:?} starts inside the material of {}: move \
                         {key}.position (or shrink {key}.radius) into the fluid's side of the wall",
                        p.to_array(),
                        super::wall_name(j, &w.label)
                    ));
                }
            }
        }
        Ok(())
    }

    /// The jet of `e`: its disk filled with a square lattice of the particle spacing.
    pub fn new(e: &EmitterSpec, res: &Resolution) -> Emitter {
        let dir = DVec3::from_array(e.direction).normalize();
        let u = dir.any_orthonormal_vector();
        let w = dir.cross(u);
        let spacing = res.spacing;
        let n = (e.radius / spacing).floor() as i64;
        let mut disk = Vec::new();
        for i in -n..=n {
            for j in -n..=n {
                let q = u * (i as f64 * spacing) + w * (j as f64 * spacing);
                if q.length() <= e.radius {
                    disk.push(q.as_vec3a());
                }
            }
        }
        Emitter {
            position: DVec3::from_array(e.position).as_vec3a(),
            direction: dir.as_vec3a(),
            speed: e.speed as f32,
            start: e.start,
            end: e.end,
            disk,
            spacing: spacing as f32,
            travelled: 0.0,
            last_layer: None,
        }
    }
}
