//! Seconds spent in each stage of the step, accumulated over steps (rapier's named stages).

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct PhaseTimes {
    pub neighbour_search: f64,
    pub wall_query: f64,
    pub density: f64,
    pub forces: f64,
    pub integration: f64,
    /// DFSPH's stages within `forces` and its passes over the pairs (none for WCSPH).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dfsph: Option<DfsphStageTimes>,
}

/// DFSPH's stages within [`PhaseTimes::forces`], in seconds, and the passes over the step's
/// pairs within its two solves: each solve's source passes (the density's rate at the current
/// velocities, 2 + its iterations a step, one fewer started from zero) and correction passes
/// (a velocity change from beta, 1 + its iterations, none for the warm start from zero),
/// counted and timed, the profile issue 13 asks for.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct DfsphStageTimes {
    pub divergence_solve: f64,
    pub non_pressure: f64,
    pub close_pairs: f64,
    pub density_solve: f64,
    pub source_passes: f64,
    pub source_pass_seconds: f64,
    pub correction_passes: f64,
    pub correction_pass_seconds: f64,
}

impl DfsphStageTimes {
    /// Every field times `f` (per step: f = 1 / steps).
    fn scaled(&self, f: f64) -> DfsphStageTimes {
        DfsphStageTimes {
            divergence_solve: self.divergence_solve * f,
            non_pressure: self.non_pressure * f,
            close_pairs: self.close_pairs * f,
            density_solve: self.density_solve * f,
            source_passes: self.source_passes * f,
            source_pass_seconds: self.source_pass_seconds * f,
            correction_passes: self.correction_passes * f,
            correction_pass_seconds: self.correction_pass_seconds * f,
        }
    }

    /// Adds another step's (or run's) times.
    pub fn add(&mut self, o: &DfsphStageTimes) {
        self.divergence_solve += o.divergence_solve;
        self.non_pressure += o.non_pressure;
        self.close_pairs += o.close_pairs;
        self.density_solve += o.density_solve;
        self.source_passes += o.source_passes;
        self.source_pass_seconds += o.source_pass_seconds;
        self.correction_passes += o.correction_passes;
        self.correction_pass_seconds += o.correction_pass_seconds;
    }

    /// Terminal lines for the times of one step (`self` per step).
    pub fn report_lines(&self) -> [String; 2] {
        let ms = |s: f64| 1e3 * s;
        let (source, correction) = self.seconds_per_pass();
        [
            format!(
                "DFSPH's forces: divergence solve {:.3} ms, non-pressure {:.3} ms, close pairs {:.3} ms, density solve {:.3} ms",
                ms(self.divergence_solve),
                ms(self.non_pressure),
                ms(self.close_pairs),
                ms(self.density_solve)
            ),
            format!(
                "passes over the pairs in the solves: {:.2} source passes at {:.3} ms, {:.2} correction passes at {:.3} ms",
                self.source_passes,
                ms(source),
                self.correction_passes,
                ms(correction)
            ),
        ]
    }

    /// Seconds per source pass and per correction pass.
    fn seconds_per_pass(&self) -> (f64, f64) {
        (
            self.source_pass_seconds / self.source_passes.max(1.0),
            self.correction_pass_seconds / self.correction_passes.max(1.0),
        )
    }
}

impl PhaseTimes {
    pub fn total(&self) -> f64 {
        self.neighbour_search + self.wall_query + self.density + self.forces + self.integration
    }

    /// Every phase divided by `steps` (seconds per step; DFSPH's passes per step).
    pub fn per_step(&self, steps: usize) -> PhaseTimes {
        let n = steps.max(1) as f64;
        PhaseTimes {
            neighbour_search: self.neighbour_search / n,
            wall_query: self.wall_query / n,
            density: self.density / n,
            forces: self.forces / n,
            integration: self.integration / n,
            dfsph: self.dfsph.map(|d| d.scaled(1.0 / n)),
        }
    }
}
