//! Scene files (SPEC sec. 11): TOML (or JSON with the same structure), SI units, paths relative to
//! the scene file. Every key is documented in `docs/scene.md`; unknown keys are errors.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::de::{self, Deserializer, Visitor};
use serde::Deserialize;

use crate::boundary::{BoundaryMethod, Slip};
use crate::output::series::{FrameFormat, SeriesOptions};
use crate::output::up_axis::UpAxis;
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
    /// DFSPH: mean compression rate per step at which the divergence-free solve stops.
    pub max_divergence_error: f64,
    /// DFSPH: iterations the constant-density solve always makes.
    pub min_iterations: u32,
    /// DFSPH: most iterations of either solve.
    pub max_iterations: u32,
    /// DFSPH: upper bound of the CFL step (s).
    pub max_time_step: f64,
    /// Distance to a wall plane below which the guard pushes a particle back; auto = r.
    pub wall_gap: Auto,
    /// How a particle samples the walls' density: blended over the voxel grid, or SPEC's
    /// nearest voxel's plane alone.
    pub wall_density: WallDensity,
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
            max_divergence_error: 0.001,
            min_iterations: 2,
            max_iterations: 100,
            max_time_step: 0.005,
            wall_gap: Auto::Auto,
            wall_density: WallDensity::Smooth,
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

    /// Checks values that the types alone do not: signs, ranges, finiteness, one shape per wall.
    pub fn validate(&self) -> Result<(), String> {
        let s = &self.simulation;
        positive("simulation.particle_radius", s.particle_radius)?;
        non_negative("simulation.duration", s.duration)?;
        positive("simulation.frame_rate", s.frame_rate)?;
        finite3("simulation.gravity", s.gravity)?;
        if let Auto::Value(dt) = s.time_step {
            positive("simulation.time_step", dt)?;
        }
        if let Auto::Value(cfl) = s.cfl {
            if !(cfl > 0.0 && cfl <= 1.0) {
                return Err(format!("simulation.cfl must be in (0, 1], got {cfl}"));
            }
        }
        positive("simulation.max_density_error", s.max_density_error)?;
        positive("simulation.max_divergence_error", s.max_divergence_error)?;
        positive("simulation.max_time_step", s.max_time_step)?;
        if s.max_iterations == 0 || s.min_iterations > s.max_iterations {
            return Err(format!(
                "simulation.min_iterations ({}) must not exceed simulation.max_iterations ({}), which must be at least 1",
                s.min_iterations, s.max_iterations
            ));
        }
        if let Auto::Value(g) = s.wall_gap {
            positive("simulation.wall_gap", g)?;
            // the guard and the start lattice look for wall planes within the kernel support
            // only; a larger gap means nothing there and makes the mesh search around every
            // lattice site slow (10 m: 70 s for 800 sites)
            let h = 4.0 * s.particle_radius;
            if g >= h {
                return Err(format!(
                    "simulation.wall_gap must be below the kernel support h = 4 particle_radius = {h} m, got {g}"
                ));
            }
        }
        if let Some(d) = &s.domain {
            check_box("simulation.domain", d)?;
        }
        positive("fluid.density", self.fluid.density)?;
        non_negative("fluid.viscosity", self.fluid.viscosity)?;
        non_negative(
            "fluid.artificial_viscosity",
            self.fluid.artificial_viscosity,
        )?;
        if let Auto::Value(c) = self.fluid.speed_of_sound {
            positive("fluid.speed_of_sound", c)?;
        }
        for (i, b) in self.fluid_block.iter().enumerate() {
            let key = format!("fluid_block[{i}]");
            check_box(
                &key,
                &BoxSpec {
                    min: b.min,
                    max: b.max,
                },
            )?;
            finite3(&format!("{key}.velocity"), b.velocity)?;
        }
        for (i, e) in self.emitter.iter().enumerate() {
            check_emitter(&format!("emitter[{i}]"), e)?;
        }
        if self.output.formats.is_empty() {
            return Err(
                "output.formats is empty: name at least one of \"ply\", \"vtk\", \"bgeo\"".into(),
            );
        }
        if self.fluid_block.is_empty() && self.emitter.is_empty() {
            return Err("the scene has no fluid: add a [[fluid_block]] or an [[emitter]]".into());
        }
        for (i, w) in self.wall.iter().enumerate() {
            check_wall(&format!("wall[{i}]"), w)?;
        }
        Ok(())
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

fn positive(key: &str, v: f64) -> Result<(), String> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(format!("{key} must be a positive number, got {v}"))
    }
}

fn non_negative(key: &str, v: f64) -> Result<(), String> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(format!("{key} must be a finite number >= 0, got {v}"))
    }
}

fn finite3(key: &str, v: [f64; 3]) -> Result<(), String> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(format!("{key} must be finite, got {v:?}"))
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

fn check_emitter(key: &str, e: &EmitterSpec) -> Result<(), String> {
    finite3(&format!("{key}.position"), e.position)?;
    finite3(&format!("{key}.direction"), e.direction)?;
    if e.direction.iter().all(|&x| x == 0.0) {
        return Err(format!("{key}.direction must not be zero"));
    }
    positive(&format!("{key}.radius"), e.radius)?;
    positive(&format!("{key}.speed"), e.speed)?;
    non_negative(&format!("{key}.start"), e.start)?;
    if e.end.is_nan() || e.end < e.start {
        return Err(format!("{key}.end must be >= start, got {}", e.end));
    }
    Ok(())
}

fn check_wall(key: &str, w: &WallSpec) -> Result<(), String> {
    match (&w.mesh, &w.box_) {
        (Some(_), Some(_)) => return Err(format!("{key}: give either mesh or box, not both")),
        (None, None) => {
            return Err(format!(
                "{key}: needs a mesh = \"file\" or a box = {{ min, max }}"
            ))
        }
        (None, Some(b)) => check_box(&format!("{key}.box"), b)?,
        (Some(_), None) => {}
    }
    finite3(&format!("{key}.translate"), w.translate)?;
    finite3(&format!("{key}.rotate_deg"), w.rotate_deg)?;
    positive(&format!("{key}.scale"), w.scale)?;
    if let Auto::Value(a) = w.voxel_size {
        positive(&format!("{key}.voxel_size"), a)?;
    }
    if !(w.k > 0.0 && w.k < 1.0) {
        return Err(format!("{key}.k must be in (0, 1), got {}", w.k));
    }
    if let Some(m) = &w.motion {
        check_motion(&format!("{key}.motion"), m)?;
    }
    Ok(())
}

fn check_motion(key: &str, m: &MotionSpec) -> Result<(), String> {
    finite3(&format!("{key}.linear_velocity"), m.linear_velocity)?;
    finite3(&format!("{key}.linear_acceleration"), m.linear_acceleration)?;
    finite3(
        &format!("{key}.angular_velocity_deg"),
        m.angular_velocity_deg,
    )?;
    finite3(&format!("{key}.pivot"), m.pivot)?;
    if let Some(o) = &m.oscillation {
        return check_oscillation(key, m, o);
    }
    if m.keyframes.is_empty() {
        let start = m.start.unwrap_or(0.0);
        non_negative(&format!("{key}.start"), start)?;
        if let Some(end) = m.end {
            if end.is_nan() || end < start {
                return Err(format!("{key}.end must be >= start, got {end}"));
            }
        }
        return Ok(());
    }
    let steady = [
        m.linear_velocity,
        m.linear_acceleration,
        m.angular_velocity_deg,
    ];
    if steady.iter().any(|v| v.iter().any(|&x| x != 0.0)) || m.start.is_some() || m.end.is_some() {
        return Err(format!(
            "{key}: give either keyframes or linear_velocity / linear_acceleration / angular_velocity_deg / start / end, not both (keyframes carry their own times)"
        ));
    }
    let mut last = f64::NEG_INFINITY;
    for (i, k) in m.keyframes.iter().enumerate() {
        let kk = format!("{key}.keyframes[{i}]");
        if !k.t.is_finite() || k.t <= last {
            return Err(format!(
                "{kk}.t must be finite and larger than the previous key's, got {}",
                k.t
            ));
        }
        last = k.t;
        finite3(&format!("{kk}.translate"), k.translate)?;
        finite3(&format!("{kk}.rotate_deg"), k.rotate_deg)?;
    }
    Ok(())
}

fn check_oscillation(key: &str, m: &MotionSpec, o: &OscillationSpec) -> Result<(), String> {
    let steady = [
        m.linear_velocity,
        m.linear_acceleration,
        m.angular_velocity_deg,
    ];
    let others = steady.iter().any(|v| v.iter().any(|&x| x != 0.0))
        || !m.keyframes.is_empty()
        || m.start.is_some()
        || m.end.is_some();
    if others {
        return Err(format!(
            "{key}: give oscillation alone, without keyframes, velocities, start or end"
        ));
    }
    let k = format!("{key}.oscillation");
    finite3(&format!("{k}.axis"), o.axis)?;
    if o.axis.iter().all(|&x| x == 0.0) {
        return Err(format!("{k}.axis must not be zero"));
    }
    if !o.amplitude.is_finite() {
        return Err(format!("{k}.amplitude must be finite, got {}", o.amplitude));
    }
    positive(&format!("{k}.frequency"), o.frequency)?;
    if !o.phase_deg.is_finite() {
        return Err(format!("{k}.phase_deg must be finite, got {}", o.phase_deg));
    }
    Ok(())
}

fn check_box(key: &str, b: &BoxSpec) -> Result<(), String> {
    finite3(&format!("{key}.min"), b.min)?;
    finite3(&format!("{key}.max"), b.max)?;
    if (0..3).any(|k| b.min[k] >= b.max[k]) {
        return Err(format!(
            "{key}: min {:?} must be below max {:?} on every axis",
            b.min, b.max
        ));
    }
    Ok(())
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
        assert_eq!(s.simulation.wall_density, WallDensity::Smooth);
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
        assert_eq!(SolverKind::Dfsph.default_cfl(), 0.2);
        let e =
            Scene::from_toml(&format!("{MINIMAL}[simulation]\nsolver = \"iisph\"\n")).unwrap_err();
        assert!(e.contains("dfsph"), "{e}");
        let s = Scene::from_toml(&format!(
            "{MINIMAL}[simulation]\nmin_iterations = 5\nmax_iterations = 3\n"
        ))
        .unwrap();
        assert!(s.validate().unwrap_err().contains("min_iterations"));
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
