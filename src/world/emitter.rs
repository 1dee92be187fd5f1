//! Round jets of fresh particles (`[[emitter]]`).

use glam::{DVec3, Vec3A};
use serde::{Deserialize, Serialize};

use crate::scene::EmitterSpec;
use crate::solver::Solver;
use crate::sph::resolution::Resolution;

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
    /// Distance the last emitted layer has travelled since it was emitted.
    travelled: f32,
}

/// What of an emitter changes during a run (kept in checkpoints).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EmitterState {
    pub travelled: f32,
}

impl Emitter {
    pub fn state(&self) -> EmitterState {
        EmitterState {
            travelled: self.travelled,
        }
    }

    pub fn restore(&mut self, state: &EmitterState) {
        self.travelled = state.travelled;
    }

    /// Emits the layers due after a step of `dt` ending at `time`.
    pub fn emit(&mut self, solver: &mut Solver, time: f64, dt: f32) -> usize {
        if time < self.start || time - dt as f64 >= self.end {
            return 0;
        }
        let spacing = self.spacing;
        self.travelled += self.speed * dt;
        let mut emitted = 0;
        while self.travelled >= spacing {
            self.travelled -= spacing;
            // the layer has already moved `travelled` since it should have been emitted
            let base = self.position + self.direction * self.travelled;
            for &q in &self.disk {
                solver.add_particle(base + q, self.direction * self.speed);
            }
            emitted += self.disk.len();
        }
        emitted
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
        }
    }
}
