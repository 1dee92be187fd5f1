//! Scene files (SPEC sec. 11): TOML (or JSON with the same structure), SI units, paths relative to
//! the scene file. Every key is documented in `docs/scene.md`; unknown keys are errors.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::de::{self, Deserializer, Visitor};
use serde::Deserialize;

mod validate;

use crate::boundary::{BoundaryMethod, Slip};
use crate::output::series::{FrameFormat, SeriesOptions};
use crate::output::up_axis::UpAxis;
use crate::sph::kernels::DensityKernel;
use crate::sph::params::{PressureTerms, SolverKind, WallDensity};

/// A number, or the string "auto" (the default) meaning "derive it from the scene".
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Auto {
    #[default]
    Auto,
    Value(f64),
}

impl<'de> Deserialize<'de> for Auto {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Auto;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("\"auto\" or a number")
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<Auto, E> {
                if s == "auto" {
                    Ok(Auto::Auto)
                } else {
                    Err(E::invalid_value(de::Unexpected::Str(s), &self))
                }
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Auto, E> {
                Ok(Auto::Value(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Auto, E> {
                Ok(Auto::Value(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Auto, E> {
                Ok(Auto::Value(v as f64))
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationSpec {
    pub particle_radius: f64,
    pub duration: f64,
    pub frame_rate: f64,
    pub gravity: [f64; 3],
    pub time_step: Auto,
    /// CFL number; auto = the solver's default (WCSPH 0.4, DFSPH 0.2).
    pub cfl: Auto,
    pub threads: usize,
    /// The pressure solver: WCSPH or DFSPH.
    pub solver: SolverKind,
    /// DFSPH: mean predicted compression at which the constant-density solve stops (fraction).
    pub max_density_error: f64,
    /// DFSPH: the constant-density solve also goes on while any particle's predicted
    /// compression is above this fraction (the largest error, as PCISPH stops).
    pub peak_density_error: f64,
    /// DFSPH: mean compression rate per step at which the divergence-free solve stops.
    pub max_divergence_error: f64,
    /// DFSPH: iterations the constant-density solve always makes.
    pub min_iterations: u32,
    /// DFSPH: whether the constant-density solve starts from half the last step's pressure
    /// where the fluid compresses (SPlisHSPlasH's warm start) or from zero.
    pub density_warm_start: bool,
    /// DFSPH: whether the start lattice is moved, before the first step, until it meets the
    /// density constraint at rest (docs/method.md (M24)).
    pub settle_start: bool,
    /// DFSPH: most iterations of either solve.
    pub max_iterations: u32,
    /// DFSPH: upper bound of the CFL step (s).
    pub max_time_step: f64,
    /// DFSPH: most memory (MiB) its cache of neighbour pairs takes; the pairs beyond it are
    /// found again from the grid in each pass (same results, more time). Auto: 32 MiB or 32
    /// bytes per particle, whichever is more.
    pub pair_cache_mb: Auto,
    /// Distance to a wall plane below which the guard pushes a particle back; auto = r.
    pub wall_gap: Auto,
    /// How a particle samples the walls' density: blended over the voxel grid, or SPEC's
    /// nearest voxel's plane alone.
    pub wall_density: WallDensity,
    /// The kernel of the density sums and the walls' density weights: poly6, or (DFSPH only)
    /// the cubic spline (docs/method.md (M19)).
    pub density_kernel: DensityKernel,
    /// Particles leaving this box are removed; auto = everything in the scene, grown by half
    /// its size on every side.
    pub domain: Option<BoxSpec>,
}

impl Default for SimulationSpec {
    fn default() -> Self {
        Self {
            particle_radius: 0.0025,
            duration: 1.0,
            frame_rate: 60.0,
            gravity: [0.0, 0.0, -9.81],
            time_step: Auto::Auto,
            cfl: Auto::Auto,
            threads: 0,
            solver: SolverKind::Wcsph,
            max_density_error: 0.0005,
            peak_density_error: 0.01,
            max_divergence_error: 0.001,
            min_iterations: 2,
            density_warm_start: true,
            settle_start: false,
            max_iterations: 100,
            max_time_step: 0.005,
            pair_cache_mb: Auto::Auto,
            wall_gap: Auto::Auto,
            wall_density: WallDensity::Exact,
            density_kernel: DensityKernel::Poly6,
            domain: None,
        }
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FluidSpec {
    pub density: f64,
    pub viscosity: f64,
    pub speed_of_sound: Auto,
    /// Monaghan's artificial viscosity alpha; damps particle-scale noise of weakly
    /// compressible SPH.
    pub artificial_viscosity: f64,
    pub pressure_terms: PressureTerms,
}

impl Default for FluidSpec {
    fn default() -> Self {
        Self {
            density: 1000.0,
            viscosity: 0.01,
            speed_of_sound: Auto::Auto,
            artificial_viscosity: 0.02,
            pressure_terms: PressureTerms::Consistent,
        }
    }
}

#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidBlockSpec {
    pub min: [f64; 3],
    pub max: [f64; 3],
    #[serde(default)]
    pub velocity: [f64; 3],
}

/// `[[fluid_mesh]]`: a closed triangle mesh filled with the fluid lattice, placed like a wall.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidMeshSpec {
    pub mesh: PathBuf,
    #[serde(default = "one")]
    pub scale: f64,
    #[serde(default)]
    pub rotate_deg: [f64; 3],
    #[serde(default)]
    pub translate: [f64; 3],
    #[serde(default)]
    pub velocity: [f64; 3],
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmitterSpec {
    pub position: [f64; 3],
    pub direction: [f64; 3],
    pub radius: f64,
    pub speed: f64,
    #[serde(default)]
    pub start: f64,
    #[serde(default = "forever")]
    pub end: f64,
}

fn forever() -> f64 {
    f64::INFINITY
}

#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum KindSpec {
    #[default]
    Auto,
    Solid,
    Container,
    Shell,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    pub mesh: Option<PathBuf>,
    #[serde(rename = "box")]
    pub box_: Option<BoxSpec>,
    #[serde(default)]
    pub kind: KindSpec,
    #[serde(default)]
    pub boundary: BoundaryMethod,
    #[serde(default)]
    pub slip: Slip,
    #[serde(default)]
    pub translate: [f64; 3],
    #[serde(default)]
    pub rotate_deg: [f64; 3],
    #[serde(default = "one")]
    pub scale: f64,
    #[serde(default)]
    pub voxel_size: Auto,
    #[serde(default = "half")]
    pub k: f64,
    /// Rigid motion (SPEC sec. 7); none = static.
    pub motion: Option<MotionSpec>,
}

/// `[wall.motion]`: steady motion (velocities about a pivot) or keyframes, not both.
#[derive(Clone, Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct MotionSpec {
    #[serde(default)]
    pub linear_velocity: [f64; 3],
    #[serde(default)]
    pub linear_acceleration: [f64; 3],
    /// Axis times rate, degrees per second.
    #[serde(default)]
    pub angular_velocity_deg: [f64; 3],
    /// Centre of rotation, world coordinates at t = 0.
    #[serde(default)]
    pub pivot: [f64; 3],
    #[serde(default)]
    pub keyframes: Vec<KeyframeSpec>,
    /// A sine motion about the placed pose.
    pub oscillation: Option<OscillationSpec>,
    pub start: Option<f64>,
    pub end: Option<f64>,
}

/// `oscillation = { axis, amplitude, frequency, phase_deg, rotation }` of `[wall.motion]`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OscillationSpec {
    pub axis: [f64; 3],
    /// Metres, or degrees with `rotation`.
    pub amplitude: f64,
    /// Hz.
    pub frequency: f64,
    #[serde(default)]
    pub phase_deg: f64,
    #[serde(default)]
    pub rotation: bool,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyframeSpec {
    pub t: f64,
    #[serde(default)]
    pub translate: [f64; 3],
    #[serde(default)]
    pub rotate_deg: [f64; 3],
}

fn one() -> f64 {
    1.0
}

fn half() -> f64 {
    0.5
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    pub dir: PathBuf,
    /// Per-frame file formats.
    pub formats: Vec<FrameFormat>,
    /// Also reconstruct the fluid's surface at every frame.
    pub surface: bool,
    /// Up axis of the VTK, bgeo, surface and posed-wall files (PLY frames stay Z-up).
    pub up: UpAxis,
    /// A checkpoint every this many frames (0: none), for `polywall run --resume`.
    pub checkpoint_every: usize,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self {
            dir: "out".into(),
            formats: vec![FrameFormat::Ply, FrameFormat::Vtk],
            surface: false,
            up: UpAxis::Z,
            checkpoint_every: 10,
        }
    }
}

impl OutputSpec {
    /// The series options of the formats beyond PLY.
    pub fn series(&self) -> SeriesOptions {
        SeriesOptions {
            formats: self.formats.clone(),
            surface: self.surface,
            up: self.up,
        }
    }
}

#[derive(Clone, Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    #[serde(default)]
    pub simulation: SimulationSpec,
    #[serde(default)]
    pub fluid: FluidSpec,
    #[serde(default)]
    pub fluid_block: Vec<FluidBlockSpec>,
    #[serde(default)]
    pub fluid_mesh: Vec<FluidMeshSpec>,
    #[serde(default)]
    pub emitter: Vec<EmitterSpec>,
    #[serde(default)]
    pub wall: Vec<WallSpec>,
    #[serde(default)]
    pub output: OutputSpec,
    /// Directory of the scene file: mesh paths and `output.dir` are relative to it.
    #[serde(skip)]
    pub base_dir: PathBuf,
    /// The scene file itself (empty for a scene made in code).
    #[serde(skip)]
    pub path: PathBuf,
}

/// A scene that cannot be used, with the file name and the problem in one line.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {message}")]
pub struct SceneError {
    pub file: String,
    pub message: String,
}

impl Scene {
    /// Reads and checks a scene file (`.toml`, or `.json` with the same structure).
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let file = path.display().to_string();
        let err = |message: String| SceneError {
            file: file.clone(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(format!("cannot read: {e}")))?;
        let is_json = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
        let mut scene = if is_json {
            Self::from_json(&text).map_err(err)?
        } else {
            Self::from_toml(&text).map_err(err)?
        };
        scene.base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        scene.path = path.to_path_buf();
        scene.validate().map_err(err)?;
        Ok(scene)
    }

    /// Parses TOML text; the error is one line, with line:column when known.
    pub fn from_toml(text: &str) -> Result<Scene, String> {
        toml::from_str(text).map_err(|e: toml::de::Error| {
            let msg = e.message().trim().to_string();
            match e.span() {
                Some(span) => {
                    let before = &text[..span.start.min(text.len())];
                    let line = before.matches('\n').count() + 1;
                    let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
                    match key_at(before) {
                        Some(key) => format!("line {line}, column {col}: {key}: {msg}"),
                        None => format!("line {line}, column {col}: {msg}"),
                    }
                }
                None => msg,
            }
        })
    }

    pub fn from_json(text: &str) -> Result<Scene, String> {
        serde_json::from_str(text).map_err(|e| e.to_string())
    }

    /// Path of a file named in the scene (relative to the scene's directory).
    pub fn resolve(&self, p: &Path) -> PathBuf {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.base_dir.join(p)
        }
    }
}

/// The dotted key whose value starts at the end of `before` (the text of a TOML file up to an
/// error's position): `key = ` on that line, under the last `[table]` or `[[table]]` header.
fn key_at(before: &str) -> Option<String> {
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let (key, _) = before[line_start..].split_once('=')?;
    let key = key.trim();
    if key.is_empty() || key.contains(['{', '[', ',']) {
        return None;
    }
    let table = before[..line_start].lines().rev().find_map(|l| {
        let l = l.trim();
        l.starts_with('[')
            .then(|| l.trim_matches(|c| c == '[' || c == ']').trim().to_string())
    });
    Some(table.map_or_else(|| key.to_string(), |t| format!("{t}.{key}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = "[[fluid_block]]\nmin = [0, 0, 0]\nmax = [0.1, 0.1, 0.1]\n";

    #[test]
    fn defaults_follow_the_spec() {
        let s = Scene::from_toml(MINIMAL).unwrap();
        s.validate().unwrap();
        assert_eq!(s.simulation.cfl, Auto::Auto);
        assert_eq!(s.simulation.solver, SolverKind::Wcsph);
        assert_eq!(s.simulation.gravity, [0.0, 0.0, -9.81]);
        assert_eq!(s.fluid.density, 1000.0);
        assert_eq!(s.output.dir, PathBuf::from("out"));
        assert_eq!(s.simulation.wall_density, WallDensity::Exact);
    }

    #[test]
    fn solver_choice_and_its_keys_are_read_and_checked() {
        let s = Scene::from_toml(&format!(
            "{MINIMAL}[simulation]\nsolver = \"dfsph\"\nmax_density_error = 0.001\n"
        ))
        .unwrap();
        s.validate().unwrap();
        assert_eq!(s.simulation.solver, SolverKind::Dfsph);
        assert_eq!(s.simulation.max_density_error, 0.001);
        assert_eq!(s.simulation.peak_density_error, 0.01);
        assert_eq!(SolverKind::Dfsph.default_cfl(), 0.2);
        let s = Scene::from_toml(&format!(
            "{MINIMAL}[simulation]\nsolver = \"dfsph\"\npeak_density_error = 0\n"
        ))
        .unwrap();
        assert!(s.validate().unwrap_err().contains("peak_density_error"));
        let e =
            Scene::from_toml(&format!("{MINIMAL}[simulation]\nsolver = \"iisph\"\n")).unwrap_err();
        assert!(e.contains("dfsph"), "{e}");
        let s = Scene::from_toml(&format!(
            "{MINIMAL}[simulation]\nmin_iterations = 5\nmax_iterations = 3\n"
        ))
        .unwrap();
        assert!(s.validate().unwrap_err().contains("min_iterations"));
        // the pair cache's budget: auto by default, a size in MiB, never negative
        assert_eq!(s.simulation.pair_cache_mb, Auto::Auto);
        let read = |v: &str| {
            Scene::from_toml(&format!("{MINIMAL}[simulation]\npair_cache_mb = {v}\n")).unwrap()
        };
        assert_eq!(read("64").simulation.pair_cache_mb, Auto::Value(64.0));
        read("0").validate().unwrap();
        let e = read("-1").validate().unwrap_err();
        assert!(e.contains("pair_cache_mb"), "{e}");
    }

    #[test]
    fn wall_density_choice_is_read_and_a_bad_one_named() {
        let s = Scene::from_toml(&format!(
            "{MINIMAL}[simulation]\nwall_density = \"nearest\"\n"
        ))
        .unwrap();
        assert_eq!(s.simulation.wall_density, WallDensity::Nearest);
        let e = Scene::from_toml(&format!(
            "{MINIMAL}[simulation]\nwall_density = \"blend\"\n"
        ))
        .unwrap_err();
        assert!(e.contains("blend") && e.contains("line 5"), "{e}");
    }

    #[test]
    fn density_kernel_is_read_and_refused_without_dfsph() {
        let text = |solver: &str| {
            format!(
                "{MINIMAL}[simulation]\nsolver = \"{solver}\"\ndensity_kernel = \"cubic_spline\"\n"
            )
        };
        let s = Scene::from_toml(&text("dfsph")).unwrap();
        assert_eq!(s.simulation.density_kernel, DensityKernel::CubicSpline);
        s.validate().unwrap();
        let e = Scene::from_toml(&text("wcsph"))
            .unwrap()
            .validate()
            .unwrap_err();
        assert!(e.contains("density_kernel") && e.contains("dfsph"), "{e}");
        let e = Scene::from_toml(&format!(
            "{MINIMAL}[simulation]\ndensity_kernel = \"cubic\"\n"
        ))
        .unwrap_err();
        assert!(e.contains("cubic") && e.contains("line 5"), "{e}");
    }

    #[test]
    fn unknown_key_is_named_with_its_line() {
        let e = Scene::from_toml(&format!("{MINIMAL}[simulation]\nparticle_radus = 0.01\n"))
            .unwrap_err();
        assert!(e.contains("particle_radus") && e.contains("line 5"), "{e}");
    }

    #[test]
    fn wrong_type_and_bad_values_are_named() {
        let e = Scene::from_toml(&format!("{MINIMAL}[simulation]\ncfl = \"fast\"\n")).unwrap_err();
        assert!(e.contains("line 5"), "{e}");
        let s =
            Scene::from_toml(&format!("{MINIMAL}[simulation]\nparticle_radius = nan\n")).unwrap();
        assert!(s
            .validate()
            .unwrap_err()
            .contains("simulation.particle_radius"));
        // a radius beyond single precision's cells (the fuzz found 1e300 exhausting memory)
        let s =
            Scene::from_toml(&format!("{MINIMAL}[simulation]\nparticle_radius = 1e300\n")).unwrap();
        let e = s.validate().unwrap_err();
        assert!(
            e.contains("simulation.particle_radius") && e.contains("at most"),
            "{e}"
        );
        let s = Scene::from_toml(&format!("{MINIMAL}[[wall]]\nk = 0.5\n")).unwrap();
        assert!(s.validate().unwrap_err().contains("wall[0]"));
        let e = Scene::from_toml(&format!("{MINIMAL}[fluid]\nspeed_of_sound = \"fast\"\n"))
            .unwrap_err();
        assert!(e.contains("auto"), "{e}");
    }

    #[test]
    fn wall_motion_is_read_and_checked() {
        let wall = format!("{MINIMAL}[[wall]]\nbox = {{ min = [0, 0, 0], max = [1, 1, 1] }}\n");
        let s = Scene::from_toml(&format!(
            "{wall}[wall.motion]\nangular_velocity_deg = [0, 0, 90]\npivot = [0.5, 0.5, 0]\nend = 2\n"
        ))
        .unwrap();
        s.validate().unwrap();
        let m = s.wall[0].motion.as_ref().unwrap();
        assert_eq!(m.angular_velocity_deg, [0.0, 0.0, 90.0]);
        assert_eq!(m.end, Some(2.0));
        let keys = "keyframes = [{ t = 0 }, { t = 1, translate = [0.1, 0, 0] }]";
        let s = Scene::from_toml(&format!("{wall}[wall.motion]\n{keys}\n")).unwrap();
        s.validate().unwrap();
        for (bad, named) in [
            (format!("{keys}\nlinear_velocity = [1, 0, 0]"), "not both"),
            (
                "keyframes = [{ t = 1 }, { t = 1 }]".into(),
                "keyframes[1].t",
            ),
            ("start = 2\nend = 1".into(), "motion.end"),
        ] {
            let s = Scene::from_toml(&format!("{wall}[wall.motion]\n{bad}\n")).unwrap();
            let e = s.validate().unwrap_err();
            assert!(e.contains(named) && e.contains("wall[0]"), "{e}");
        }
        let e = Scene::from_toml(&format!(
            "{wall}[wall.motion]\nangular_velocity = [0, 0, 1]\n"
        ))
        .unwrap_err();
        assert!(e.contains("angular_velocity") && e.contains("line"), "{e}");
    }

    #[test]
    fn json_scenes_share_the_structure() {
        let s = Scene::from_json(
            r#"{"fluid_block":[{"min":[0,0,0],"max":[1,1,1]}],"fluid":{"speed_of_sound":30}}"#,
        )
        .unwrap();
        assert_eq!(s.fluid.speed_of_sound, Auto::Value(30.0));
    }
}
