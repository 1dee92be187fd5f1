//! Reduced versions of `polywall experiment ...` (SPEC sec. 10), each checked against facts
//! that do not depend on the solver: the analytic slope acceleration g sin(theta), rest density
//! next to walls, the symmetry of a symmetric drop, the winding-number inside test of the
//! catching tank and a segment-parity test of the mountain shell; each run for both pressure
//! solvers.

mod common;

use std::path::{Path, PathBuf};

use glam::DVec3;
use polywall::boundary::BoundaryMethod;
use polywall::boundary::Slip;
use polywall::experiment::{hydrostatic, inclined_plane, mountain};
use polywall::sph::params::SolverKind;

/// A run directory of its own for each test, wall model and solver (the two solvers' variants
/// run at the same time in one process).
fn temp_dir(name: &str, model: BoundaryMethod, solver: SolverKind) -> PathBuf {
    std::env::temp_dir().join(format!(
        "polywall_exp_{name}_{}_{}_{}",
        model.name(),
        solver.name(),
        std::process::id()
    ))
}

/// Fails when the reconstructed wall's centre-of-mass acceleration along a free-slip slope that
/// lines up with no voxel axis is more than 3 % off g sin(theta). The particle-wall baseline is
/// run and printed alongside for the record.
fn slope_acceleration(solver: SolverKind) {
    let ramp = inclined_plane::Ramp {
        theta_deg: 20.0,
        phi_deg: 17.0,
        slip: Slip::FreeSlip,
    };
    for model in BoundaryMethod::BOTH {
        let dir = temp_dir("slope", model, solver);
        let r = inclined_plane::measure(ramp, model, solver, 0.0025, &dir).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        println!(
            "{}, {}: {} particles, a = {:.4} vs g sin theta = {:.4} ({:+.2} %), window {:.3}-{:.3} s, bottom height {:.2} r, spread {:.2} r, {} guard crossings",
            solver.name(),
            model.name(),
            r.particles,
            r.acceleration,
            r.analytic,
            100.0 * r.relative_error(),
            r.window.0,
            r.window.1,
            r.bottom_height.0 / 0.0025,
            r.bottom_height.1 / 0.0025,
            r.guard_crossings
        );
        assert_eq!(r.inside_walls, 0, "{}", model.name());
        assert!(r.window.1 - r.window.0 > 0.1, "fit window {:?}", r.window);
        if model == BoundaryMethod::Reconstructed {
            assert!(
                r.relative_error().abs() < 0.03,
                "slope acceleration {} vs {}",
                r.acceleration,
                r.analytic
            );
        }
    }
}

both_solvers!(
    slope_acceleration,
    reconstructed_slope_acceleration_is_g_sin_theta,
    reconstructed_slope_acceleration_is_g_sin_theta_dfsph,
);

/// Both wall models hold the settled tank within 1 % of rho0 at every distance from the wall.
fn density_profile(solver: SolverKind) {
    for model in BoundaryMethod::BOTH {
        let dir = temp_dir("tank", model, solver);
        let p = hydrostatic::measure(model, solver, 2.0, &dir).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        for &(d, e, n) in p.bins.iter().filter(|b| b.2 > 0) {
            println!(
                "{}, {} d = {d:.1} r: {:+.3} % ({n} samples)",
                solver.name(),
                model.name(),
                100.0 * e
            );
            assert!(e.abs() < 0.01, "{} at {d} r: {e}", model.name());
        }
        assert!(p.bulk.abs() < 0.01, "{} bulk {}", model.name(), p.bulk);
    }
}

both_solvers!(
    density_profile,
    hydrostatic_density_profile_is_at_rest_density,
    hydrostatic_density_profile_is_at_rest_density_dfsph,
);

/// The mountain of examples/mountain/mountain.obj (4 roof triangles around the apex, base
/// corners at z = 0), closed by its base rectangle: the roof over its footprint. Water dropped
/// from above can get into it only through the roof (the tank's floor is 5 cm below the base
/// and its water a few mm deep), so a particle inside it passed through the shell.
fn closed_mountain() -> Vec<[DVec3; 3]> {
    let obj =
        std::fs::read_to_string(common::examples_dir().join("mountain/mountain.obj")).unwrap();
    let mut v = Vec::new();
    let mut tris = Vec::new();
    for line in obj.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.first() {
            Some(&"v") => v.push(DVec3::new(
                w[1].parse().unwrap(),
                w[2].parse().unwrap(),
                w[3].parse().unwrap(),
            )),
            Some(&"f") => tris.push([1, 2, 3].map(|k| w[k].parse::<usize>().unwrap() - 1)),
            _ => {}
        }
    }
    assert_eq!((v.len(), tris.len()), (5, 4), "the 4-triangle mountain");
    let base: Vec<usize> = (0..v.len()).filter(|&k| v[k].z == 0.0).collect();
    assert_eq!(base, [0, 1, 2, 3], "four base corners at z = 0, in order");
    tris.extend([[0, 2, 1], [0, 3, 2]]);
    tris.iter().map(|t| t.map(|k| v[k])).collect()
}

/// Whether `p` is inside the closed mountain: the segment from a point known to be outside
/// (1 m up, off the apex's vertical so that no segment runs through the apex) to `p` crosses
/// its triangles an odd number of times.
fn inside_mountain(mountain: &[[DVec3; 3]], p: DVec3) -> bool {
    let outside = DVec3::new(0.0131, 0.0077, 1.0);
    let crossings = mountain
        .iter()
        .filter(|&&t| common::segment_crosses_triangle(outside, p, t))
        .count();
    crossings % 2 == 1
}

/// The most particles inside the closed mountain in any frame of the run in `dir` that were
/// never below its rim (z < 0) in an earlier frame. The mountain is an open shell over the
/// catching tank's floor (5 cm below the rim): water that falls off the roof may splash back
/// under the rim into the space beneath the roof without passing through the shell, but water
/// that is in that space without having been below the rim has crossed the roof.
fn most_inside_mountain(dir: &Path, frames: usize) -> usize {
    let mountain = closed_mountain();
    let mut below_rim = std::collections::HashSet::new();
    (0..frames)
        .map(|f| {
            let path = dir.join(format!("frames/frame_{f:05}.ply"));
            let frame = polywall::output::frames::read_frame(&path).unwrap();
            let inside = frame
                .particles
                .iter()
                .filter(|p| !below_rim.contains(&p.id))
                .filter(|p| inside_mountain(&mountain, DVec3::from_array(p.pos.map(f64::from))))
                .count();
            below_rim.extend(
                frame
                    .particles
                    .iter()
                    .filter(|p| p.pos[2] < 0.0)
                    .map(|p| p.id),
            );
            inside
        })
        .max()
        .unwrap_or(0)
}

/// The segment test judges points whose side is known: under the roof, over it, below the base
/// (under the roof but outside the mountain), beside it.
#[test]
fn mountain_segment_test_knows_inside_from_outside() {
    let m = closed_mountain();
    for (p, inside) in [
        ([0.0, 0.0, 0.07], true),
        ([0.0, 0.0, 0.09], false),
        ([0.1, 0.05, 0.02], true),  // roof 0.044 m above there
        ([0.1, 0.05, 0.05], false), // over the roof
        ([0.2, 0.1, 0.004], true),  // roof 0.0073 m there
        ([0.2, 0.1, 0.01], false),
        ([0.1, 0.0, -0.02], false), // under the base
        ([0.25, 0.0, 0.01], false), // beside the footprint
    ] {
        assert_eq!(inside_mountain(&m, DVec3::from_array(p)), inside, "{p:?}");
    }
}

/// The mountain at r = 3 mm (1,000 particles): with the reconstructed wall nothing stalls on the
/// slopes by 0.83 s, and the water leaves the roof split between the faces as a vertical drop of
/// the block lands (its footprint divided by the ridges), which is symmetric in +-x and +-y:
/// each face within 15 % of its expected share (measured: +x 0.169, -x 0.162, +y 0.335,
/// -y 0.334 against 0.16, 0.16, 0.34, 0.34, at most 5.6 % off). No particle of either model
/// is inside the tank's walls (the summary's winding-number count) or inside the mountain
/// (the segment test above, every frame of 10 ms, for water that was never below the rim;
/// DFSPH splashes some back under the rim). The reconstructed wall's guard acted (measured:
/// 863,714 plane pushes, no crossing); the particle walls have no planes, and their crossing
/// test never had to act (0 crossings: their forces alone kept the water out).
fn mountain_drop(solver: SolverKind) {
    for model in BoundaryMethod::BOTH {
        let dir = temp_dir("mountain", model, solver);
        let r = mountain::measure(model, solver, 0.003, 0.9, &dir).unwrap();
        let summary: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
        let frames = summary["frames"].as_u64().unwrap() as usize;
        let in_mountain = most_inside_mountain(&dir, frames);
        let pushes = summary["guard_plane_corrections"].as_u64().unwrap();
        std::fs::remove_dir_all(&dir).ok();
        println!(
            "{}, {}: {frames} frames, at most {in_mountain} particles inside the mountain; guard {pushes} plane pushes, {} crossings",
            solver.name(),
            model.name(),
            r.guard_crossings
        );
        println!(
            "{}, {}: on the slopes at {:?} s: {:?}; left the roof {:.3}, split {:?} (expected {:?}); {} guard crossings",
            solver.name(),
            model.name(),
            mountain::TIMES,
            r.on_slopes,
            r.left_roof,
            r.split,
            r.landing,
            r.guard_crossings
        );
        assert_eq!(r.inside_walls, 0, "{}", model.name());
        assert_eq!(in_mountain, 0, "{}: inside the mountain", model.name());
        if model == BoundaryMethod::Reconstructed {
            // the check above tested the protection: the guard corrected particles
            assert!(pushes + r.guard_crossings > 0, "the guard never acted");
            assert!(r.on_slopes[1].0 < 0.01, "stalled: {:?}", r.on_slopes);
            assert!(r.left_roof > 0.9, "{}", r.left_roof);
            for k in 0..4 {
                assert!(
                    (r.split[k] - r.landing[k]).abs() < 0.15 * r.landing[k],
                    "{}: {:?} vs {:?}",
                    mountain::FACES[k],
                    r.split,
                    r.landing
                );
            }
        }
    }
}

both_solvers!(
    mountain_drop,
    mountain_drop_runs_off_and_splits_symmetrically,
    mountain_drop_runs_off_and_splits_symmetrically_dfsph,
);
