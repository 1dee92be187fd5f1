//! A fluid block released on a free-slip ramp (SPEC sec. 10): the top face of a solid box tilted
//! by theta and turned by phi about the vertical. A free-slip wall pushes only along its normal,
//! so the centre of mass must accelerate along the slope at exactly g sin(theta), however the
//! block spreads, as long as every particle is on the face. The acceleration is the
//! least-squares slope of the centre-of-mass velocity along the slope over the frames from
//! `T_START` until the first frame in which a particle comes within h of the face's border.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use glam::{DMat3, DVec3};

use super::{fit_slope, set_boundary, shipped_scene, simulate, table};
use crate::boundary::BoundaryMethod;
use crate::boundary::Slip;
use crate::output::frames::Frame;
use crate::render::plot::{LinePlot, Series, PALETTE};
use crate::render::{render_run, FrameSelection, View};
use crate::scene::Scene;
use crate::sph::params::SolverKind;
use crate::sph::resolution::Resolution;

const SCENE: &str = include_str!("../../examples/inclined_plane/scene.toml");

/// Skips the first settling of the cut lattice onto the face.
pub const T_START: f64 = 0.03;
/// Distance of the block's centre uphill from the face's centre, along the slope.
const UPHILL: f64 = 0.3;
/// Block footprint (horizontal square side) and height above the face's highest point under it.
const BLOCK_SIDE: f64 = 0.06;
const BLOCK_HEIGHT: f64 = 0.04;

/// One ramp configuration.
#[derive(Clone, Copy, Debug)]
pub struct Ramp {
    pub theta_deg: f64,
    pub phi_deg: f64,
    /// Free slip (the experiment) or no slip (shown for comparison: no analytic answer).
    pub slip: Slip,
}

impl Ramp {
    fn rotation(self) -> DMat3 {
        // the scene's rotate_deg = [0, theta, phi]: about y, then about z
        DMat3::from_rotation_z(self.phi_deg.to_radians())
            * DMat3::from_rotation_y(self.theta_deg.to_radians())
    }

    /// Unit vector down the slope (the box's +x after rotation).
    pub fn downhill(self) -> DVec3 {
        self.rotation() * DVec3::X
    }

    pub fn across(self) -> DVec3 {
        self.rotation() * DVec3::Y
    }

    pub fn normal(self) -> DVec3 {
        self.rotation() * DVec3::Z
    }

    /// The shipped scene with this ramp, wall model and particle radius, the block placed
    /// `UPHILL` up the slope from the face's centre.
    pub fn scene(self, model: BoundaryMethod, radius: f64, base: &Path) -> Result<Scene> {
        let mut scene = shipped_scene(SCENE, base)?;
        scene.simulation.particle_radius = radius;
        let wall = &mut scene.wall[0];
        wall.rotate_deg = [0.0, self.theta_deg, self.phi_deg];
        wall.slip = self.slip;
        set_boundary(&mut scene, model);
        let (lo, hi) = self.block();
        let block = &mut scene.fluid_block[0];
        block.min = lo.to_array();
        block.max = hi.to_array();
        Ok(scene)
    }

    /// Axis-aligned block over the face: from below the face (the solid cuts it) to
    /// `BLOCK_HEIGHT` above the face's highest point under the footprint.
    pub fn block(self) -> (DVec3, DVec3) {
        let q = -UPHILL * self.downhill();
        let n = self.normal();
        let half = 0.5 * BLOCK_SIDE;
        // the face's height varies over the footprint by up to this much either way
        let dev = (n.x.abs() + n.y.abs()) * half / n.z;
        (
            DVec3::new(q.x - half, q.y - half, q.z - dev - 0.02),
            DVec3::new(q.x + half, q.y + half, q.z + dev + BLOCK_HEIGHT),
        )
    }
}

/// What one run measured.
#[derive(Clone, Debug)]
pub struct SlopeResult {
    pub ramp: Ramp,
    pub model: BoundaryMethod,
    pub particles: usize,
    /// Fitted centre-of-mass acceleration along the slope, m/s^2.
    pub acceleration: f64,
    pub analytic: f64,
    /// Fit window, s.
    pub window: (f64, f64),
    /// (time, centre-of-mass velocity along the slope) per frame up to the window's end.
    pub velocity: Vec<(f64, f64)>,
    /// Lowest particle's height above the face per patch of 2r x 2r: mean and standard
    /// deviation over the patches, averaged over the window's frames (m).
    pub bottom_height: (f64, f64),
    pub guard_crossings: u64,
    /// Most particles inside the ramp in any frame (winding number of the original mesh).
    pub inside_walls: usize,
}

impl SlopeResult {
    pub fn relative_error(&self) -> f64 {
        self.acceleration / self.analytic - 1.0
    }
}

/// Runs one ramp with one wall model and pressure solver into `dir` and measures it.
pub fn measure(
    ramp: Ramp,
    model: BoundaryMethod,
    solver: SolverKind,
    radius: f64,
    dir: &Path,
) -> Result<SlopeResult> {
    let mut scene = ramp.scene(model, radius, dir)?;
    scene.simulation.solver = solver;
    let res = simulate(&scene, dir)?;
    let g = DVec3::from_array(scene.simulation.gravity);
    let (s, u, n) = (ramp.downhill(), ramp.across(), ramp.normal());
    let b = scene.wall[0].box_.expect("the ramp is a box");
    let (half_len, half_width) = (0.5 * (b.max[0] - b.min[0]), 0.5 * (b.max[1] - b.min[1]));
    let h = Resolution::new(radius).h;
    let on_face = |f: &Frame| {
        f.particles.iter().all(|p| {
            let x = DVec3::from_array(p.pos.map(f64::from));
            x.dot(s).abs() < half_len - h && x.dot(u).abs() < half_width - h
        })
    };
    let end = res
        .frames
        .iter()
        .position(|f| !on_face(f))
        .unwrap_or(res.frames.len());
    let window: Vec<&Frame> = res.frames[..end]
        .iter()
        .filter(|f| f.time >= T_START - 1e-9)
        .collect();
    anyhow::ensure!(
        window.len() >= 3,
        "{}: the block left the face before {} s",
        dir.display(),
        T_START
    );
    let com_velocity = |f: &Frame| {
        let sum: DVec3 = f
            .particles
            .iter()
            .map(|p| DVec3::from_array(p.vel.map(f64::from)))
            .sum();
        (sum / f.particles.len() as f64).dot(s)
    };
    let fit: Vec<(f64, f64)> = window.iter().map(|f| (f.time, com_velocity(f))).collect();
    let heights: Vec<(f64, f64)> = window
        .iter()
        .map(|f| bottom_heights(f, s, u, n, 2.0 * radius))
        .collect();
    let k = heights.len() as f64;
    Ok(SlopeResult {
        ramp,
        model,
        particles: res.summary.particles,
        acceleration: fit_slope(&fit),
        analytic: g.dot(s),
        window: (fit[0].0, fit[fit.len() - 1].0),
        velocity: res.frames[..end]
            .iter()
            .map(|f| (f.time, com_velocity(f)))
            .collect(),
        bottom_height: (
            heights.iter().map(|h| h.0).sum::<f64>() / k,
            heights.iter().map(|h| h.1).sum::<f64>() / k,
        ),
        guard_crossings: res.summary.guard_crossing_corrections,
        inside_walls: res.summary.particles_inside_walls,
    })
}

/// Mean and standard deviation over patches (squares of side `cell` in the face's plane) of
/// the lowest particle's height above the face.
fn bottom_heights(f: &Frame, s: DVec3, u: DVec3, n: DVec3, cell: f64) -> (f64, f64) {
    let mut lowest = rustc_hash::FxHashMap::<(i64, i64), f64>::default();
    for p in &f.particles {
        let x = DVec3::from_array(p.pos.map(f64::from));
        let key = (
            (x.dot(s) / cell).floor() as i64,
            (x.dot(u) / cell).floor() as i64,
        );
        let e = lowest.entry(key).or_insert(f64::MAX);
        *e = e.min(x.dot(n));
    }
    let m = lowest.len() as f64;
    let mean = lowest.values().sum::<f64>() / m;
    let var = lowest.values().map(|v| (v - mean).powi(2)).sum::<f64>() / m;
    (mean, var.sqrt())
}

/// The full experiment: theta 10, 20, 30 deg, each at phi 0 and 17 deg, both wall models.
pub fn report(out: &Path) -> Result<String> {
    let radius = 0.0025;
    let (results, no_slip) = run_all(out, radius)?;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Inclined plane: centre-of-mass acceleration on a free-slip ramp\n"
    );
    let _ = writeln!(
        md,
        "A 6 x 6 x 4 cm block (r = {radius} m) released on the top face of a solid box tilted by theta about y and turned by phi about the vertical (phi = 17 deg lines the slope up with no voxel axis). Acceleration: least-squares slope of the centre-of-mass velocity along the slope, from {T_START} s until the first frame with a particle within h of the face's border. Bottom height: the lowest particle above the face per 2r x 2r patch, mean and standard deviation over the patches (a staircase shows as a large deviation). Guard crossings: motions the exact mesh test had to stop. The last two rows repeat the 20 deg / 17 deg ramp with no slip, for comparison: there the wall's friction slows the block and g sin theta is only a reference.\n"
    );
    md += &results_table(&results, &no_slip, radius);
    velocity_plot(&results).save(&out.join("slope_velocity.png"))?;
    let _ = writeln!(md, "\n![velocity along the slope](slope_velocity.png)\n");
    md += &iso_pictures(out)?;
    Ok(md)
}

/// Runs every free-slip ramp (theta 10, 20, 30 deg at phi 0 and 17 deg) and the no-slip
/// 20 deg / 17 deg ramp, each with both wall models, into sub-directories of `out`.
fn run_all(out: &Path, radius: f64) -> Result<(Vec<SlopeResult>, Vec<SlopeResult>)> {
    let mut results = Vec::new();
    for theta in [10.0, 20.0, 30.0] {
        for phi in [0.0, 17.0] {
            for model in BoundaryMethod::BOTH {
                let ramp = Ramp {
                    theta_deg: theta,
                    phi_deg: phi,
                    slip: Slip::FreeSlip,
                };
                let dir = out.join(format!("theta{theta}_phi{phi}_{}", model.name()));
                results.push(measure(ramp, model, SolverKind::default(), radius, &dir)?);
            }
        }
    }
    let mut no_slip = Vec::new();
    for model in BoundaryMethod::BOTH {
        let ramp = Ramp {
            theta_deg: 20.0,
            phi_deg: 17.0,
            slip: Slip::NoSlip,
        };
        let dir = out.join(format!("theta20_phi17_no-slip_{}", model.name()));
        no_slip.push(measure(ramp, model, SolverKind::default(), radius, &dir)?);
    }
    Ok((results, no_slip))
}

/// One row per run: the ramp, the wall model, the measured against the analytic acceleration,
/// the fit window, the bottom layer's height and the guard crossings.
fn results_table(results: &[SlopeResult], no_slip: &[SlopeResult], radius: f64) -> String {
    let rows: Vec<Vec<String>> = results
        .iter()
        .chain(no_slip)
        .map(|r| {
            vec![
                match r.ramp.slip {
                    Slip::FreeSlip => "free".into(),
                    Slip::NoSlip => "no (no analytic value)".into(),
                },
                format!("{}", r.ramp.theta_deg),
                format!("{}", r.ramp.phi_deg),
                r.model.name().into(),
                r.particles.to_string(),
                format!("{:.4}", r.analytic),
                format!("{:.4}", r.acceleration),
                format!("{:+.2} %", 100.0 * r.relative_error()),
                format!("{:.3}-{:.3}", r.window.0, r.window.1),
                format!("{:.2}", r.bottom_height.0 / radius),
                format!("{:.3}", r.bottom_height.1 / radius),
                r.guard_crossings.to_string(),
            ]
        })
        .collect();
    table(
        &[
            "slip",
            "theta (deg)",
            "phi (deg)",
            "wall",
            "particles",
            "g sin theta",
            "measured (m/s^2)",
            "error",
            "window (s)",
            "bottom height / r",
            "height spread / r",
            "guard crossings",
        ],
        &rows,
    )
}

/// Centre-of-mass velocity along the slope against time, the phi = 17 deg runs: one colour
/// per theta, the particle walls darker and dashed, g sin(theta) t dashed grey.
fn velocity_plot(results: &[SlopeResult]) -> LinePlot {
    LinePlot {
        title: "velocity along the slope, phi = 17 deg".into(),
        x_label: "t (s)".into(),
        y_label: "v (m/s)".into(),
        series: results
            .iter()
            .filter(|r| r.ramp.phi_deg == 17.0)
            .enumerate()
            .flat_map(|(k, r)| {
                let colour = PALETTE[(k / 2) % PALETTE.len()];
                let measured = Series {
                    label: format!("{} deg {}", r.ramp.theta_deg, r.model.name()),
                    points: r.velocity.clone(),
                    colour: if r.model == BoundaryMethod::Particles {
                        colour.map(|c| c / 2)
                    } else {
                        colour
                    },
                    dashed: r.model == BoundaryMethod::Particles,
                };
                let last = r.velocity.last().map_or(0.0, |v| v.0);
                let analytic = Series {
                    label: format!("{} deg g sin theta t", r.ramp.theta_deg),
                    points: vec![(0.0, 0.0), (last, r.analytic * last)],
                    colour: [160, 160, 160],
                    dashed: true,
                };
                if r.model == BoundaryMethod::Reconstructed {
                    vec![measured, analytic]
                } else {
                    vec![measured]
                }
            })
            .collect(),
    }
}

/// Each wall model's 20 deg / 17 deg free-slip run at 0.2 s, seen from the iso view: renders
/// it and returns the Markdown that shows it.
fn iso_pictures(out: &Path) -> Result<String> {
    let mut md = String::new();
    for model in BoundaryMethod::BOTH {
        let dir = out.join(format!("theta20_phi17_{}", model.name()));
        let img = render_run(
            &dir,
            FrameSelection::One(20),
            View::Iso,
            &dir.join("render"),
        )?;
        if let Some(p) = img.first().and_then(|p| p.strip_prefix(out).ok()) {
            let _ = writeln!(md, "![{} at 0.2 s]({})", model.name(), p.display());
        }
    }
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shipped scene is the experiment's 20 deg / 17 deg case: same block, same rotation;
    /// and the slope's directions are orthonormal with g . downhill = g sin(theta).
    #[test]
    fn shipped_scene_is_the_20_degree_ramp() {
        let ramp = Ramp {
            theta_deg: 20.0,
            phi_deg: 17.0,
            slip: Slip::FreeSlip,
        };
        let shipped = shipped_scene(SCENE, Path::new(".")).unwrap();
        let built = ramp
            .scene(BoundaryMethod::Reconstructed, 0.0025, Path::new("."))
            .unwrap();
        assert_eq!(shipped.wall[0].rotate_deg, built.wall[0].rotate_deg);
        for k in 0..3 {
            assert!((shipped.fluid_block[0].min[k] - built.fluid_block[0].min[k]).abs() < 1e-5);
            assert!((shipped.fluid_block[0].max[k] - built.fluid_block[0].max[k]).abs() < 1e-5);
        }
        let (s, u, n) = (ramp.downhill(), ramp.across(), ramp.normal());
        assert!(s.dot(u).abs() < 1e-12 && s.dot(n).abs() < 1e-12 && u.dot(n).abs() < 1e-12);
        let g = DVec3::new(0.0, 0.0, -9.81);
        assert!((g.dot(s) - 9.81 * 20f64.to_radians().sin()).abs() < 1e-12);
    }
}
