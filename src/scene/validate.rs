//! The checks a scene's values get beyond their types: signs, ranges, finiteness, one shape
//! per wall, consistent motions; each error names the key.

use super::*;

/// Largest particle radius (m) a scene may ask for.
const MAX_PARTICLE_RADIUS: f64 = 1e6;

impl Scene {
    /// Checks values that the types alone do not: signs, ranges, finiteness, one shape per wall.
    pub fn validate(&self) -> Result<(), String> {
        let s = &self.simulation;
        positive("simulation.particle_radius", s.particle_radius)?;
        // positions are single precision: cells and voxel centres must stay far inside f32
        if s.particle_radius > MAX_PARTICLE_RADIUS {
            return Err(format!(
                "simulation.particle_radius must be at most {MAX_PARTICLE_RADIUS:e} m, got {:e}",
                s.particle_radius
            ));
        }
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
        positive("simulation.peak_density_error", s.peak_density_error)?;
        positive("simulation.max_divergence_error", s.max_divergence_error)?;
        positive("simulation.max_time_step", s.max_time_step)?;
        // at most 1 TiB: the bytes fit a usize on 64-bit machines
        if let Auto::Value(mb) = s.pair_cache_mb {
            if !(0.0..=1e6).contains(&mb) {
                return Err(format!(
                    "simulation.pair_cache_mb must be \"auto\" or in [0, 1e6] (MiB), got {mb}"
                ));
            }
        }
        if s.max_iterations == 0 || s.min_iterations > s.max_iterations {
            return Err(format!(
                "simulation.min_iterations ({}) must not exceed simulation.max_iterations ({}), which must be at least 1",
                s.min_iterations, s.max_iterations
            ));
        }
        if s.density_kernel == DensityKernel::CubicSpline && s.solver != SolverKind::Dfsph {
            return Err("simulation.density_kernel = \"cubic_spline\" needs simulation.solver = \"dfsph\" (WCSPH's pressure force and particle walls are built on poly6)".into());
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
        for (i, m) in self.fluid_mesh.iter().enumerate() {
            let key = format!("fluid_mesh[{i}]");
            check_placement(&key, m.scale, m.rotate_deg, m.translate)?;
            finite3(&format!("{key}.velocity"), m.velocity)?;
        }
        for (i, e) in self.emitter.iter().enumerate() {
            check_emitter(&format!("emitter[{i}]"), e)?;
        }
        if self.output.formats.is_empty() {
            return Err(
                "output.formats is empty: name at least one of \"ply\", \"vtk\", \"bgeo\"".into(),
            );
        }
        if self.fluid_block.is_empty() && self.fluid_mesh.is_empty() && self.emitter.is_empty() {
            return Err(
                "the scene has no fluid: add a [[fluid_block]], a [[fluid_mesh]] or an [[emitter]]"
                    .into(),
            );
        }
        for (i, w) in self.wall.iter().enumerate() {
            check_wall(&format!("wall[{i}]"), w)?;
        }
        Ok(())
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
    check_placement(key, w.scale, w.rotate_deg, w.translate)?;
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

/// The placement keys walls and fluid meshes share: a positive scale, finite angles and shift.
fn check_placement(
    key: &str,
    scale: f64,
    rotate_deg: [f64; 3],
    translate: [f64; 3],
) -> Result<(), String> {
    finite3(&format!("{key}.translate"), translate)?;
    finite3(&format!("{key}.rotate_deg"), rotate_deg)?;
    positive(&format!("{key}.scale"), scale)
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
