//! Fluid at rest in a box (SPEC sec. 10): the density error rho / rho0 - 1 against the distance
//! to the nearest wall face, averaged over the settled frames, with both wall models. Particles
//! within h of the free surface are left out (their missing neighbours above are not a wall
//! effect).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;

use super::{set_boundary, shipped_scene, simulate, table};
use crate::boundary::BoundaryMethod;
use crate::render::plot::{LinePlot, Series, PALETTE};
use crate::scene::Scene;
use crate::sph::params::SolverKind;
use crate::sph::resolution::Resolution;

const SCENE: &str = include_str!("../../examples/hydrostatic/scene.toml");

/// Frames from this time on count as settled.
const SETTLED_FROM: f64 = 1.5;

/// Density error per distance bin (bins of width r from the wall).
pub struct Profile {
    pub model: BoundaryMethod,
    pub particles: usize,
    /// (bin centre distance / r, mean rho/rho0 - 1, samples)
    pub bins: Vec<(f64, f64, usize)>,
    /// Mean error of the particles farther than h from every wall.
    pub bulk: f64,
    /// Motions the exact crossing test had to stop (the particle walls' safety net).
    pub guard_crossings: u64,
}

pub fn scene(model: BoundaryMethod, duration: f64, base: &Path) -> Result<Scene> {
    let mut scene = shipped_scene(SCENE, base)?;
    scene.simulation.duration = duration;
    set_boundary(&mut scene, model);
    Ok(scene)
}

/// Settles the shipped tank for `duration` (> `SETTLED_FROM`) with one wall model and pressure
/// solver and bins its density errors.
pub fn measure(
    model: BoundaryMethod,
    solver: SolverKind,
    duration: f64,
    dir: &Path,
) -> Result<Profile> {
    let mut scene = scene(model, duration, dir)?;
    scene.simulation.solver = solver;
    let res = simulate(&scene, dir)?;
    let rho0 = scene.fluid.density;
    let Resolution { radius: r, h, .. } = Resolution::new(scene.simulation.particle_radius);
    let b = scene.wall[0].box_.expect("the tank is a box");
    let n_bins = 6;
    let mut sum = vec![(0.0, 0usize); n_bins];
    let mut bulk = (0.0, 0usize);
    for f in res.frames.iter().filter(|f| f.time >= SETTLED_FROM - 1e-9) {
        let surface = f
            .particles
            .iter()
            .map(|p| p.pos[2] as f64)
            .fold(f64::MIN, f64::max);
        for p in &f.particles {
            let x = p.pos.map(f64::from);
            if x[2] > surface - h {
                continue;
            }
            // side walls and floor (the lid is far above the water)
            let d = (0..2)
                .flat_map(|k| [x[k] - b.min[k], b.max[k] - x[k]])
                .chain([x[2] - b.min[2]])
                .fold(f64::MAX, f64::min);
            let e = p.rho as f64 / rho0 - 1.0;
            let bin = (d / r).floor() as usize;
            if bin < n_bins {
                sum[bin].0 += e;
                sum[bin].1 += 1;
            }
            if d > h {
                bulk.0 += e;
                bulk.1 += 1;
            }
        }
    }
    Ok(Profile {
        model,
        particles: res.summary.particles,
        bins: sum
            .iter()
            .enumerate()
            .map(|(k, &(s, n))| (k as f64 + 0.5, s / n.max(1) as f64, n))
            .collect(),
        bulk: bulk.0 / bulk.1.max(1) as f64,
        guard_crossings: res.summary.guard_crossing_corrections,
    })
}

pub fn report(out: &Path) -> Result<String> {
    let mut profiles = Vec::new();
    for model in BoundaryMethod::BOTH {
        profiles.push(measure(
            model,
            SolverKind::default(),
            2.0,
            &out.join(model.name()),
        )?);
    }
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Hydrostatic tank: density error against distance from the wall\n"
    );
    let _ = writeln!(md, "The shipped tank (examples/hydrostatic, r = 0.01 m) settled for 2 s; frames from {SETTLED_FROM} s averaged. Distance: to the nearest side wall or the floor, in bins of width r. Particles within h of the free surface are left out.\n");
    let mut rows = Vec::new();
    for p in &profiles {
        for &(d, e, n) in p.bins.iter().filter(|b| b.2 > 0) {
            rows.push(vec![
                p.model.name().to_string(),
                format!("{:.1}-{:.1}", d - 0.5, d + 0.5),
                format!("{:+.3} %", 100.0 * e),
                n.to_string(),
            ]);
        }
        rows.push(vec![
            p.model.name().to_string(),
            "> h (bulk)".into(),
            format!("{:+.3} %", 100.0 * p.bulk),
            format!(
                "{} particles, {} guard crossings",
                p.particles, p.guard_crossings
            ),
        ]);
    }
    md += &table(&["wall", "distance / r", "rho/rho0 - 1", "samples"], &rows);
    let plot = LinePlot {
        title: "density error near the wall".into(),
        x_label: "distance from the wall / r".into(),
        y_label: "rho/rho0 - 1 (%)".into(),
        series: profiles
            .iter()
            .enumerate()
            .map(|(k, p)| Series {
                label: p.model.name().into(),
                points: p
                    .bins
                    .iter()
                    .filter(|b| b.2 > 0)
                    .map(|b| (b.0, 100.0 * b.1))
                    .collect(),
                colour: PALETTE[k],
                dashed: false,
            })
            .collect(),
    };
    plot.save(&out.join("density_profile.png"))?;
    let _ = writeln!(md, "\n![density error profile](density_profile.png)");
    Ok(md)
}
