//! Seconds spent in each stage of the step, accumulated over steps (rapier's named stages).

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct PhaseTimes {
    pub neighbour_search: f64,
    pub wall_query: f64,
    pub density: f64,
    pub forces: f64,
    pub integration: f64,
}

impl PhaseTimes {
    pub fn total(&self) -> f64 {
        self.neighbour_search + self.wall_query + self.density + self.forces + self.integration
    }

    /// Every phase divided by `steps` (seconds per step).
    pub fn per_step(&self, steps: usize) -> PhaseTimes {
        let n = steps.max(1) as f64;
        PhaseTimes {
            neighbour_search: self.neighbour_search / n,
            wall_query: self.wall_query / n,
            density: self.density / n,
            forces: self.forces / n,
            integration: self.integration / n,
        }
    }
}
