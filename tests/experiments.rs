//! Reduced versions of `polywall experiment ...` (SPEC sec. 10), each checked against facts
//! that do not depend on the solver: the analytic slope acceleration g sin(theta), rest density
//! next to walls, the symmetry of a symmetric drop, and the winding-number inside test.

use std::path::PathBuf;

use polywall::boundary::BoundaryMethod;
use polywall::boundary::Slip;
use polywall::experiment::{hydrostatic, inclined_plane, mountain};

fn temp_dir(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("polywall_exp_{name}_{}", std::process::id()))
}

/// Fails when the reconstructed wall's centre-of-mass acceleration along a free-slip slope that
/// lines up with no voxel axis is more than 3 % off g sin(theta). The particle-wall baseline is
/// run and printed alongside for the record.
#[test]
fn reconstructed_slope_acceleration_is_g_sin_theta() {
    let ramp = inclined_plane::Ramp {
        theta_deg: 20.0,
        phi_deg: 17.0,
        slip: Slip::FreeSlip,
    };
    for model in BoundaryMethod::BOTH {
        let dir = temp_dir(&format!("slope_{}", model.name()));
        let r = inclined_plane::measure(ramp, model, 0.0025, &dir).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        println!(
            "{}: {} particles, a = {:.4} vs g sin theta = {:.4} ({:+.2} %), window {:.3}-{:.3} s, bottom height {:.2} r, spread {:.2} r, {} guard crossings",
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

/// Both wall models hold the settled tank within 1 % of rho0 at every distance from the wall.
#[test]
fn hydrostatic_density_profile_is_at_rest_density() {
    for model in BoundaryMethod::BOTH {
        let dir = temp_dir(&format!("tank_{}", model.name()));
        let p = hydrostatic::measure(model, 2.0, &dir).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        for &(d, e, n) in p.bins.iter().filter(|b| b.2 > 0) {
            println!(
                "{} d = {d:.1} r: {:+.3} % ({n} samples)",
                model.name(),
                100.0 * e
            );
            assert!(e.abs() < 0.01, "{} at {d} r: {e}", model.name());
        }
        assert!(p.bulk.abs() < 0.01, "{} bulk {}", model.name(), p.bulk);
    }
}

/// The mountain at r = 3 mm (1,000 particles): with the reconstructed wall nothing stalls on the
/// slopes by 0.83 s, and the water leaves the roof split between the faces as a vertical drop of
/// the block lands (its footprint divided by the ridges), which is symmetric in +-x and +-y:
/// each face within 15 % of its expected share (measured: +x 0.169, -x 0.162, +y 0.335,
/// -y 0.334 against 0.16, 0.16, 0.34, 0.34, at most 5.6 % off). No particle of either model
/// ends inside a wall.
#[test]
fn mountain_drop_runs_off_and_splits_symmetrically() {
    for model in BoundaryMethod::BOTH {
        let dir = temp_dir(&format!("mountain_{}", model.name()));
        let r = mountain::measure(model, 0.003, 0.9, &dir).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        println!(
            "{}: on the slopes at {:?} s: {:?}; left the roof {:.3}, split {:?} (expected {:?}); {} guard crossings",
            model.name(),
            mountain::TIMES,
            r.on_slopes,
            r.left_roof,
            r.split,
            r.landing,
            r.guard_crossings
        );
        assert_eq!(r.inside_walls, 0, "{}", model.name());
        if model == BoundaryMethod::Reconstructed {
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
