//! Nothing lost, nothing mixed: a run killed with SIGKILL and resumed writes the same frames as
//! one never stopped; SIGINT ends a run after a complete frame with status interrupted and exit
//! 130; a second run into a directory with another run's output needs --overwrite, which leaves
//! none of the old files; an unstable run or a fixed step above the stable limit stops with a
//! clear line and the frames written so far readable.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output};
use std::time::{Duration, Instant};

mod common;

use common::summary_physics as physics;
use polywall::output::frames::read_frame;
use serde_json::Value;

const SCENE: &str = r#"
[simulation]
particle_radius = 0.02
duration = 0.5
frame_rate = 30
[[fluid_block]]
min = [0.0, 0.0, 0.0]
max = [0.24, 0.32, 0.4]
[[wall]]
box = { min = [0.0, 0.0, 0.0], max = [0.8, 0.32, 0.6] }
[[emitter]]
position = [0.6, 0.16, 0.45]
direction = [0.0, 0.0, -1.0]
radius = 0.04
speed = 1.0
[output]
checkpoint_every = 5
"#;

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("polywall-run-{}-{name}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn scene_in(dir: &Path, text: &str) -> PathBuf {
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn polywall(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_polywall"));
    c.args(args).args(["--threads", "1", "--quiet"]);
    c
}

fn run(scene: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "run",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    polywall(&args).output().unwrap()
}

fn spawn(scene: &Path, out: &Path) -> Child {
    let args = [
        "run",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    polywall(&args).spawn().unwrap()
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Waits until `run.json` in `out` satisfies `ready` (a minute at most).
fn wait_for(out: &Path, ready: impl Fn(&Value) -> bool) {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(60) {
        let record = std::fs::read_to_string(out.join("run.json")).ok();
        let parsed = record.and_then(|t| serde_json::from_str::<Value>(&t).ok());
        if parsed.as_ref().is_some_and(&ready) {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    panic!("{}: the run never got there", out.display());
}

fn frame_files(out: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(out.join("frames"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".ply"))
        .collect();
    names.sort();
    names
}

/// Kills a run of `text` after its checkpoint at frame 5, resumes it, and compares every frame
/// and the summary with a run never stopped.
fn killed_run_resumes_to_the_same_frames(name: &str, text: &str) {
    let dir = temp(name);
    let scene = scene_in(&dir, text);
    let (full, cut) = (dir.join("full"), dir.join("cut"));
    assert!(run(&scene, &full, &[]).status.success());
    let mut child = spawn(&scene, &cut);
    wait_for(&cut, |r| r["checkpoint_frame"].as_u64() >= Some(5));
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let record = json(&cut.join("run.json"));
    assert_eq!(record["status"], "running", "killed, so never finished");
    let resumed = run(&scene, &cut, &["--resume"]);
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    let names = frame_files(&full);
    assert_eq!(names.len(), 16);
    assert_eq!(frame_files(&cut), names);
    for name in &names {
        let (a, b) = (
            full.join("frames").join(name),
            cut.join("frames").join(name),
        );
        assert!(
            std::fs::read(&a).unwrap() == std::fs::read(&b).unwrap(),
            "{name} differs after the resume"
        );
    }
    for file in ["walls.json", "particles.pvd"] {
        assert_eq!(
            std::fs::read(full.join(file)).unwrap(),
            std::fs::read(cut.join(file)).unwrap(),
            "{file}"
        );
    }
    let (a, b) = (
        json(&full.join("summary.json")),
        json(&cut.join("summary.json")),
    );
    assert_eq!(physics(&a), physics(&b));
    assert_eq!(json(&cut.join("run.json"))["status"], "complete");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_killed_run_resumes_to_the_same_frames() {
    killed_run_resumes_to_the_same_frames("resume", SCENE);
}

/// DFSPH carries its warm starts and last step between steps: the checkpoint keeps them.
#[test]
fn a_killed_dfsph_run_resumes_to_the_same_frames() {
    let text = SCENE.replace("[simulation]\n", "[simulation]\nsolver = \"dfsph\"\n");
    assert!(text.contains("dfsph"));
    killed_run_resumes_to_the_same_frames("resume-dfsph", &text);
}

#[test]
fn sigint_ends_the_run_after_a_complete_frame() {
    let dir = temp("sigint");
    let scene = scene_in(&dir, SCENE);
    let out = dir.join("out");
    let child = spawn(&scene, &out);
    wait_for(&out, |r| r["last_frame"].as_u64() >= Some(2));
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let output = child.wait_with_output().unwrap();
    assert_eq!(output.status.code(), Some(130));
    let summary = json(&out.join("summary.json"));
    assert_eq!(summary["status"], "interrupted");
    assert_eq!(json(&out.join("run.json"))["status"], "interrupted");
    let names = frame_files(&out);
    assert!(names.len() < 16, "stopped early: {} frames", names.len());
    assert_eq!(summary["frames"].as_u64(), Some(names.len() as u64));
    for name in &names {
        read_frame(&out.join("frames").join(name)).expect("every frame is complete");
    }
    let walls = json(&out.join("walls.json"));
    assert_eq!(walls["frames"].as_array().unwrap().len(), names.len());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn another_runs_output_needs_overwrite_and_none_of_it_survives() {
    let dir = temp("overwrite");
    let scene = scene_in(&dir, SCENE);
    let out = dir.join("out");
    assert!(run(&scene, &out, &[]).status.success());
    assert_eq!(frame_files(&out).len(), 16);
    let again = run(&scene, &out, &["--duration", "0.1"]);
    assert!(!again.status.success());
    let message = String::from_utf8_lossy(&again.stderr);
    assert!(
        message.contains("--overwrite") && message.contains(out.to_str().unwrap()),
        "{message}"
    );
    assert_eq!(
        frame_files(&out).len(),
        16,
        "the refused run touched nothing"
    );
    let shorter = run(&scene, &out, &["--duration", "0.1", "--overwrite"]);
    assert!(shorter.status.success());
    assert_eq!(
        frame_files(&out).len(),
        4,
        "no frame of the longer run is left"
    );
    assert!(!out.join("checkpoint.bin").exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn unstable_runs_and_unstable_steps_are_refused() {
    let dir = temp("unstable");
    let tank = |extra: &str| {
        format!(
            "[simulation]\nparticle_radius = 0.01\nduration = 0.2\n{extra}\n\
             [[fluid_block]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.2, 0.2, 0.3]\n\
             [[wall]]\nbox = {{ min = [0.0, 0.0, 0.0], max = [0.4, 0.2, 0.5] }}\n"
        )
    };
    // a fixed step above the CFL limit at CFL number 1, refused before any frame
    let scene = scene_in(&dir, &tank("time_step = 1.0"));
    let out = run(&scene, &dir.join("a"), &[]);
    let message = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        message.contains("time_step") && message.contains("stable limit"),
        "{message}"
    );
    assert!(!dir.join("a/frames/frame_00000.ply").exists());
    // a run that blows up (the planes of a voxel far larger than the tank; the exact wall
    // density does not use voxels) stops with the time, the place and what to change: the
    // keys the solver's step depends on (DFSPH's pressure does not use the speed of sound)
    for (solver, advice) in [
        ("wcsph", "a larger speed_of_sound"),
        ("dfsph", "max_time_step"),
    ] {
        let scene = scene_in(
            &dir,
            &tank(&format!("wall_density = \"smooth\"\nsolver = \"{solver}\"")).replace(
                "max = [0.4, 0.2, 0.5] }",
                "max = [0.4, 0.2, 0.5] }\nvoxel_size = 100",
            ),
        );
        let out_dir = dir.join(format!("b_{solver}"));
        let out = run(&scene, &out_dir, &[]);
        let message = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success());
        assert!(
            message.contains("unstable at t =")
                && message.contains("particle")
                && message.contains(advice),
            "{solver}: {message}"
        );
        assert_eq!(
            solver == "dfsph",
            !message.contains("larger speed_of_sound"),
            "{solver}: {message}"
        );
        assert_eq!(json(&out_dir.join("summary.json"))["status"], "failed");
        read_frame(&out_dir.join("frames/frame_00000.ply")).expect("frame 0 is kept");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// DFSPH's pressure is implicit, so a fixed step is checked against its viscous bound (M22)
/// only: 4 ms runs in a water tank (WCSPH's h / c at the automatic sound speed, 2 ms, does not
/// bind it), and is refused for a fluid of 200 Pa s (the bound 0.59 ms).
#[test]
fn dfsph_fixed_steps_are_checked_against_the_viscous_bound() {
    let dir = temp("dfsph-fixed");
    let tank = |mu: f64| {
        format!(
            "[simulation]\nparticle_radius = 0.01\nduration = 0.02\nsolver = \"dfsph\"\n\
             time_step = 0.004\n[fluid]\nviscosity = {mu}\n\
             [[fluid_block]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.2, 0.2, 0.2]\n\
             [[wall]]\nbox = {{ min = [0.0, 0.0, 0.0], max = [0.2, 0.2, 0.3] }}\n"
        )
    };
    let out = run(&scene_in(&dir, &tank(0.001)), &dir.join("water"), &[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = run(&scene_in(&dir, &tank(200.0)), &dir.join("viscous"), &[]);
    let message = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        message.contains("time_step") && message.contains("(M22)"),
        "{message}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
