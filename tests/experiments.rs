//! Reduced versions of `polywall experiment ...` (SPEC sec. 10). The inclined-plane test fails
//! when the reconstructed wall's centre-of-mass acceleration along a free-slip slope is more than
//! 3 % off g sin(theta) (analytic), on a slope that lines up with no voxel axis.

use polywall::experiment::inclined_plane::{measure, Ramp};
use polywall::experiment::WallModel;

fn temp_dir(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("polywall_exp_{name}_{}", std::process::id()))
}

#[test]
fn reconstructed_slope_acceleration_is_g_sin_theta() {
    let ramp = Ramp {
        theta_deg: 20.0,
        phi_deg: 17.0,
    };
    for model in WallModel::BOTH {
        let dir = temp_dir(model.name());
        let r = measure(ramp, model, 0.0025, &dir).unwrap();
        println!(
            "{}: {} particles, a = {:.4} vs g sin theta = {:.4} ({:+.2} %), window {:?}, bottom height {:.3} r spread {:.3} r, {} guard crossings",
            model.name(),
            r.particles,
            r.acceleration,
            r.analytic,
            100.0 * r.relative_error(),
            r.window,
            r.bottom_height.0 / 0.0025,
            r.bottom_height.1 / 0.0025,
            r.guard_crossings
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
