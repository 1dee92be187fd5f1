//! The command line: a scene runs and writes its files; bad scenes and bad meshes are rejected
//! with one message that names the problem and a non-zero exit status.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn polywall() -> Command {
    Command::new(env!("CARGO_BIN_EXE_polywall"))
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("polywall_cli_{name}_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

const SMALL: &str = r#"
[simulation]
particle_radius = 0.01
duration = 0.05
frame_rate = 40
[[fluid_block]]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, 0.1]
[[wall]]
box = { min = [0.0, 0.0, 0.0], max = [0.2, 0.1, 0.2] }
"#;

fn run_scene(dir: &Path, scene: &str) -> (bool, String) {
    let path = dir.join("scene.toml");
    std::fs::write(&path, scene).unwrap();
    let out = polywall()
        .args(["run", path.to_str().unwrap(), "--quiet", "--out"])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn runs_a_scene_and_writes_frames_and_summary() {
    let dir = temp_dir("ok");
    let (ok, err) = run_scene(&dir, SMALL);
    assert!(ok, "{err}");
    // frames at t = 0, 0.025, 0.05
    for f in 0..3 {
        let frame =
            polywall::output::frames::read_frame(&dir.join(format!("out/frames/frame_{f:05}.ply")))
                .unwrap();
        assert_eq!(frame.particles.len(), 125);
    }
    assert!(!dir.join("out/frames/frame_00003.ply").exists());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json")).unwrap())
            .unwrap();
    for key in [
        "particles",
        "steps",
        "simulated_time",
        "wall_seconds",
        "particle_steps_per_second",
        "max_density_error",
        "mean_density_error",
        "particles_inside_walls",
    ] {
        assert!(summary.get(key).is_some(), "summary lacks {key}");
    }
    assert_eq!(summary["particles"], 125);
    assert_eq!(summary["particles_inside_walls"], 0);
    assert!((summary["simulated_time"].as_f64().unwrap() - 0.05).abs() < 1e-6);

    // walls.json: one wall, its t = 0 mesh loadable, one identity transform per frame
    let walls: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/walls.json")).unwrap())
            .unwrap();
    let wall = &walls["walls"][0];
    assert_eq!(wall["kind"], "container");
    assert_eq!(wall["boundary"], "reconstructed");
    assert_eq!(wall["moving"], false);
    let mesh = polywall::wall::TriMesh::load(&dir.join("out").join(wall["mesh"].as_str().unwrap()))
        .unwrap();
    let (lo, hi) = mesh.bounds();
    assert!(lo.abs_diff_eq(glam::DVec3::ZERO, 1e-6), "{lo}");
    assert!(
        hi.abs_diff_eq(glam::DVec3::new(0.2, 0.1, 0.2), 1e-6),
        "{hi}"
    );
    let frames = walls["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 3);
    for (f, frame) in frames.iter().enumerate() {
        assert_eq!(frame["frame"], f);
        let t = &frame["transforms"][0];
        assert_eq!(t["rotation"], serde_json::json!([0.0, 0.0, 0.0, 1.0]));
        assert_eq!(t["translation"], serde_json::json!([0.0, 0.0, 0.0]));
    }
}

#[test]
fn rejects_an_unknown_key_naming_it() {
    let dir = temp_dir("key");
    let (ok, err) = run_scene(&dir, &SMALL.replace("frame_rate", "frame_rat"));
    assert!(!ok);
    assert!(
        err.contains("frame_rat") && err.contains("scene.toml"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
}

/// A value of the wrong type is reported at its file, line and value; a NaN by its key.
#[test]
fn rejects_a_wrong_type_and_a_nan() {
    let dir = temp_dir("type");
    let (ok, err) = run_scene(
        &dir,
        &SMALL.replace("duration = 0.05", "duration = \"long\""),
    );
    assert!(!ok && err.contains("scene.toml: line 4"), "{err}");
    let (ok, err) = run_scene(&dir, &SMALL.replace("frame_rate = 40", WRONG_CFL));
    assert!(
        !ok && err.contains("scene.toml: line 6") && err.contains("\"fast\""),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    let (ok, err) = run_scene(
        &dir,
        &SMALL.replace("particle_radius = 0.01", "particle_radius = nan"),
    );
    assert!(!ok && err.contains("particle_radius"), "{err}");
}

/// `cfl` given as a string, on line 6 of the scene.
const WRONG_CFL: &str = "frame_rate = 40\ncfl = \"fast\"";

/// The wrong-type message should also name the key, not only its line and value.
#[test]
fn a_wrong_type_error_names_the_key() {
    let dir = temp_dir("type_key");
    let (ok, err) = run_scene(&dir, &SMALL.replace("frame_rate = 40", WRONG_CFL));
    assert!(
        !ok && err.contains("simulation.cfl") && err.contains("line 6"),
        "{err}"
    );
}

/// A mesh file that is not there is reported as unreadable, naming the file; a mesh with an
/// edge shared by three triangles as non-manifold.
#[test]
fn rejects_a_missing_and_a_non_manifold_mesh() {
    let dir = temp_dir("mesh");
    let scene = format!("{SMALL}\n[[wall]]\nmesh = \"fin.obj\"\n");
    let (ok, err) = run_scene(&dir, &scene);
    assert!(!ok && err.contains("fin.obj: cannot read"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    // three triangles share the edge (1, 2)
    std::fs::write(
        dir.join("fin.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n",
    )
    .unwrap();
    let (ok, err) = run_scene(&dir, &scene);
    assert!(
        !ok && err.contains("fin.obj") && err.contains("non-manifold"),
        "{err}"
    );
}

/// `render` draws a frame: a PNG of the fixed width, with particle colour where the block is
/// (seen from the top, the block fills the tank's left half) and the background far from it;
/// a missing run directory is one clear error.
#[test]
fn renders_a_frame_and_rejects_a_missing_run() {
    let dir = temp_dir("render");
    let (ok, err) = run_scene(&dir, SMALL);
    assert!(ok, "{err}");
    let out = polywall()
        .args(["render", "--frame", "0", "--view", "top"])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let png = dir.join("out/render/top_00000.png");
    let img = tiny_skia::Pixmap::load_png(&png).unwrap();
    assert_eq!(img.width(), 960);
    // the tank spans x 0..0.2 over the drawing area; the block covers x 0..0.1, y 0..0.1 of the
    // tank's 0..0.1 in y: sample a point at x = 0.05 (a quarter across) and at x = 0.175
    let plot_left = 24.0;
    let plot_width = 960.0 - 130.0 - 48.0;
    let px = |x: f32| (plot_left + x / 0.2 * plot_width) as u32;
    let row = img.height() / 2 + 12;
    let colour = |x: u32| img.pixel(x, row).unwrap();
    let background = colour(px(0.175));
    let fluid = colour(px(0.05));
    assert!(
        (background.red(), background.green(), background.blue())
            != (fluid.red(), fluid.green(), fluid.blue()),
        "{background:?} vs {fluid:?}"
    );
    let out = polywall()
        .args(["render"])
        .arg(dir.join("nowhere"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("nowhere"), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
}

#[test]
fn moving_wall_transforms_are_recorded_per_frame() {
    let dir = temp_dir("moving");
    let scene = format!(
        "{SMALL}[wall.motion]\nangular_velocity_deg = [0.0, 0.0, 90.0]\npivot = [0.1, 0.05, 0.0]\n"
    );
    let (ok, err) = run_scene(&dir, &scene);
    assert!(ok, "{err}");
    let walls: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/walls.json")).unwrap())
            .unwrap();
    assert_eq!(walls["walls"][0]["moving"], true);
    for frame in walls["frames"].as_array().unwrap() {
        // a turn of 90 deg/s about +z through the pivot: q = (0, 0, sin(a/2), cos(a/2)),
        // T = pivot - R pivot
        let t = frame["time"].as_f64().unwrap();
        let a = (90.0 * t).to_radians();
        let q: Vec<f64> =
            serde_json::from_value(frame["transforms"][0]["rotation"].clone()).unwrap();
        let expected = [0.0, 0.0, (a / 2.0).sin(), (a / 2.0).cos()];
        assert!(
            q.iter().zip(expected).all(|(x, e)| (x - e).abs() < 1e-9),
            "{q:?}"
        );
        let tr: Vec<f64> =
            serde_json::from_value(frame["transforms"][0]["translation"].clone()).unwrap();
        let (px, py) = (0.1, 0.05);
        let rx = a.cos() * px - a.sin() * py;
        let ry = a.sin() * px + a.cos() * py;
        let expected = [px - rx, py - ry, 0.0];
        assert!(
            tr.iter().zip(expected).all(|(x, e)| (x - e).abs() < 1e-9),
            "{tr:?}"
        );
    }
}

/// `polywall bench` builds the peer's dam break: an n^3 lattice that starts 3r from every wall
/// it faces keeps all n^3 particles, r = 0.6 m / n, and the report is one JSON object with
/// every phase timed. A bad count is one error line and a non-zero exit.
#[test]
fn bench_reports_the_peer_dam_break_as_json() {
    let out = polywall()
        .args([
            "bench",
            "--particles",
            "1000",
            "--warmup",
            "1",
            "--steps",
            "2",
        ])
        .args(["--threads", "1", "--json"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["particles"], 1000);
    assert!((report["particle_radius"].as_f64().unwrap() - 0.06).abs() < 1e-12);
    assert_eq!(report["steps"], 2);
    // The phases are timed inside each step: every one is measured (non-zero) and together
    // they are most of the step's time, never more. The rate is particles over the median step.
    let phases = report["seconds_per_step_by_phase"].as_object().unwrap();
    assert_eq!(phases.len(), 5);
    assert!(
        phases.values().all(|s| s.as_f64().unwrap() > 0.0),
        "{phases:?}"
    );
    let phase_sum: f64 = phases.values().map(|s| s.as_f64().unwrap()).sum();
    let mean_step = report["mean_seconds_per_step"].as_f64().unwrap();
    assert!(
        phase_sum <= mean_step * (1.0 + 1e-9) && phase_sum > 0.5 * mean_step,
        "phases sum to {phase_sum} s of a {mean_step} s step"
    );
    let median_step = report["seconds_per_step"].as_f64().unwrap();
    let rate = report["particle_steps_per_second"].as_f64().unwrap();
    assert!(
        (rate * median_step / 1000.0 - 1.0).abs() < 1e-9,
        "{rate} particle-steps/s at {median_step} s per step"
    );

    // DFSPH in the same tank: its iterations and its pair cache (whole pairs at this size)
    let out = polywall()
        .args(["bench", "--solver", "dfsph", "--particles", "1000"])
        .args(["--warmup", "1", "--steps", "2", "--threads", "1", "--json"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["solver"], "dfsph");
    assert!(report["density_iterations_per_step"].as_f64().unwrap() >= 2.0);
    let split = &report["bytes_per_particle"];
    let cache = split["pair_cache"].as_f64().unwrap();
    assert!(
        cache > 100.0 && cache < split["solver_buffers"].as_f64().unwrap(),
        "{split}"
    );

    let bad = polywall()
        .args(["bench", "--particles", "0"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("--particles"), "{err}");
}

/// `polywall bench --time-to-solution` runs the dam break for `--duration` s with CFL steps: at
/// most `max_time_step` (5 ms) each, DFSPH's solves making at least their minimum iterations
/// (2 and 1), the mean compression no larger than the largest, its forces timed by stage and
/// its passes over the pairs counted; WCSPH reports no iterations and no stages. A bad
/// duration is one error line.
#[test]
fn bench_time_to_solution_reports_steps_iterations_and_accuracy() {
    let run = |solver: &str, extra: &[&str]| {
        let out = polywall()
            .args(["bench", "--time-to-solution", "--solver", solver])
            .args(extra)
            .args([
                "--particles",
                "1000",
                "--duration",
                "0.05",
                "--threads",
                "1",
                "--json",
            ])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{stderr}");
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let dfsph = run("dfsph", &[]);
    assert_eq!(dfsph["solver"], "dfsph");
    assert_eq!(dfsph["particles"], 1000);
    assert!(dfsph["steps"].as_u64().unwrap() >= 10, "{dfsph}");
    assert!(dfsph["mean_density_iterations"].as_f64().unwrap() >= 2.0);
    assert!(dfsph["mean_divergence_iterations"].as_f64().unwrap() >= 1.0);
    let (mean, max) = (
        dfsph["mean_compression"].as_f64().unwrap(),
        dfsph["max_density_error"].as_f64().unwrap(),
    );
    assert!((0.0..=max).contains(&mean), "{dfsph}");
    // DFSPH's stages split its forces phase, and its passes over the pairs follow from its
    // iterations: a warm-started solve makes 2 + its iterations source passes and 1 + its
    // iterations correction passes, one started from zero a pass of each fewer (a step cut to
    // a rounding sliver skips the density solve); the passes are timed within the solves
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    let cold = run("dfsph", &["--density-warm-start", "false"]);
    for (report, warm_solves) in [(&dfsph, 2.0), (&cold, 1.0)] {
        let stages = &report["seconds_per_step_by_phase"]["dfsph"];
        let iterations =
            f(&report["mean_density_iterations"]) + f(&report["mean_divergence_iterations"]);
        let slack = 3.0 / f(&report["steps"]);
        assert!(
            (f(&stages["source_passes"]) - (2.0 + warm_solves + iterations)).abs() <= slack
                && (f(&stages["correction_passes"]) - (warm_solves + iterations)).abs() <= slack,
            "{stages} after {iterations} iterations a step, {warm_solves} solves warm-started"
        );
        let solves = f(&stages["divergence_solve"]) + f(&stages["density_solve"]);
        let passes = f(&stages["source_pass_seconds"]) + f(&stages["correction_pass_seconds"]);
        assert!(passes > 0.0 && passes <= solves, "{stages}");
    }
    // the step rule and the tolerances are the ones given, or the defaults (docs/scene.md)
    let rule = |report: &serde_json::Value| {
        (
            f(&report["cfl"]),
            f(&report["density_tolerance"]),
            f(&report["peak_density_tolerance"]),
        )
    };
    assert_eq!(rule(&dfsph), (0.2, 0.0005, 0.01));
    let given = run(
        "dfsph",
        &[
            "--cfl",
            "0.4",
            "--max-density-error",
            "0.0001",
            "--peak-density-error",
            "0.02",
        ],
    );
    assert_eq!(rule(&given), (0.4, 0.0001, 0.02));
    let wcsph = run("wcsph", &[]);
    assert_eq!(wcsph["solver"], "wcsph");
    assert_eq!(f(&wcsph["cfl"]), 0.4);
    assert_eq!(wcsph["mean_density_iterations"], 0.0);
    assert!(wcsph["seconds_per_step_by_phase"].get("dfsph").is_none());

    // a start jitter draws another trajectory, the same one for the same seed
    let accuracy = |report: &serde_json::Value| {
        (
            f(&report["mean_compression"]),
            f(&report["max_density_error"]),
        )
    };
    let draw = |seed: &str| run("dfsph", &["--start-jitter-seed", seed]);
    let (one, again, two) = (draw("1"), draw("1"), draw("2"));
    assert_eq!(accuracy(&one), accuracy(&again));
    assert_eq!(one["start_jitter_seed"], 1);
    assert!(dfsph["start_jitter_seed"].is_null());
    for other in [&two, &dfsph] {
        assert_ne!(accuracy(&one), accuracy(other));
    }

    let bad = polywall()
        .args(["bench", "--time-to-solution", "--duration", "0"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("--duration"), "{err}");
}

/// A dam break of 10,000 particles (more than one chunk of the ordered sums), both solvers; 21
/// frames, each a sum of the summary's mean compression (rayon's sum of them differed at 2
/// threads).
const THREADS_SCENE: &str = r#"
[simulation]
particle_radius = 0.005
duration = 0.04
frame_rate = 500
solver = "SOLVER"
[[fluid_block]]
min = [0.0, 0.0, 0.0]
max = [0.2, 0.2, 0.25]
[[wall]]
box = { min = [0.0, 0.0, 0.0], max = [0.5, 0.2, 0.3] }
"#;

/// The thread count changes no bit of a run: frames and the summary's physics (all but its
/// timings) at 1 and 2 threads are identical (rayon's own sums are not, src/sph/ordered_sum.rs).
#[test]
fn a_run_is_the_same_at_one_and_two_threads() {
    for solver in ["dfsph", "wcsph"] {
        let dir = temp_dir(&format!("threads_{solver}"));
        let path = dir.join("scene.toml");
        std::fs::write(&path, THREADS_SCENE.replace("SOLVER", solver)).unwrap();
        let run = |threads: &str| {
            let out = dir.join(format!("out{threads}"));
            let status = polywall()
                .args([
                    "run",
                    path.to_str().unwrap(),
                    "--quiet",
                    "--threads",
                    threads,
                ])
                .arg("--out")
                .arg(&out)
                .status()
                .unwrap();
            assert!(status.success(), "{solver} at {threads} threads");
            out
        };
        let (one, two) = (run("1"), run("2"));
        for f in 0..=20 {
            let frame = format!("frames/frame_{f:05}.ply");
            let (a, b) = (
                std::fs::read(one.join(&frame)),
                std::fs::read(two.join(&frame)),
            );
            assert!(a.unwrap() == b.unwrap(), "{solver}: {frame} differs");
        }
        let physics = |out: &Path| {
            let s: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                    .unwrap();
            assert_eq!(s["particles"], 10_000);
            common::summary_physics(&s)
        };
        assert_eq!(physics(&one), physics(&two), "{solver}: summary");
    }
}
