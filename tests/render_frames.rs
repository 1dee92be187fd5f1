//! `render` bookkeeping on a run directory made by hand: frames are ordered by the number in
//! their names (frame_100000 comes after frame_99999), PNGs are named by frame number, wall
//! poses are looked up by frame number, and a truncated frame is skipped with a warning.

use std::path::{Path, PathBuf};
use std::process::Command;

use polywall::render::{render_run, FrameSelection, View};

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("polywall_render_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("frames")).unwrap();
    std::fs::create_dir_all(d.join("walls")).unwrap();
    d
}

/// A frame file as `polywall run` writes it: binary little-endian PLY, float32
/// x y z vx vy vz rho p and uint32 id; a 4 x 4 lattice of spacing 0.1 moving at `speed` in x.
fn frame_bytes(time: f64, speed: f32) -> Vec<u8> {
    let n = 16;
    let mut b = format!(
        "ply\nformat binary_little_endian 1.0\ncomment polywall time {time}\nelement vertex {n}\n"
    );
    for p in ["x", "y", "z", "vx", "vy", "vz", "rho", "p"] {
        b += &format!("property float {p}\n");
    }
    b += "property uint id\nend_header\n";
    let mut bytes = b.into_bytes();
    for i in 0..n {
        let (x, y) = (0.1 * (i % 4) as f32, 0.1 * (i / 4) as f32);
        for f in [x, y, 0.0, speed * (1 + i) as f32, 0.0, 0.0, 1000.0, 0.0] {
            bytes.extend(f.to_le_bytes());
        }
        bytes.extend((i as u32).to_le_bytes());
    }
    bytes
}

/// A small box wall, and walls.json with one pose per frame number: `shifts[k]` is the x
/// translation of the wall at frame `frames[k]`.
fn write_walls(dir: &Path, frames: &[usize], shifts: &[f64]) {
    let mut obj = String::new();
    for i in 0..8 {
        let c = |bit: usize, lo: f64, hi: f64| if i & bit == 0 { lo } else { hi };
        obj += &format!(
            "v {} {} {}\n",
            c(1, 0.05, 0.15),
            c(2, 0.05, 0.15),
            c(4, -0.05, 0.05)
        );
    }
    for [a, b, c, d] in [
        [0, 4, 6, 2],
        [1, 3, 7, 5],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 2, 3, 1],
        [4, 5, 7, 6],
    ] {
        obj += &format!("f {} {} {} {}\n", a + 1, b + 1, c + 1, d + 1);
    }
    std::fs::write(dir.join("walls/0_block.obj"), obj).unwrap();
    let records: Vec<serde_json::Value> = frames
        .iter()
        .zip(shifts)
        .map(|(&f, &x)| {
            serde_json::json!({
                "frame": f,
                "time": f as f64 / 60.0,
                "transforms": [{"translation": [x, 0.0, 0.0], "rotation": [0.0, 0.0, 0.0, 1.0]}],
            })
        })
        .collect();
    let walls = serde_json::json!({
        "walls": [{"label": "block", "mesh": "walls/0_block.obj", "kind": "solid",
                   "boundary": "reconstructed", "moving": true}],
        "frames": records,
    });
    std::fs::write(dir.join("walls.json"), walls.to_string()).unwrap();
}

/// frame_99999 and frame_100000, different speeds (so different colours) and times.
fn two_frame_run(name: &str, shifts: &[f64]) -> PathBuf {
    let dir = temp_dir(name);
    std::fs::write(dir.join("frames/frame_99999.ply"), frame_bytes(1.0, 0.1)).unwrap();
    std::fs::write(dir.join("frames/frame_100000.ply"), frame_bytes(1.5, 1.0)).unwrap();
    write_walls(&dir, &[99999, 100000], shifts);
    dir
}

fn pixels(path: &Path) -> Vec<u8> {
    tiny_skia::Pixmap::load_png(path).unwrap().data().to_vec()
}

fn file_name(path: &Path) -> String {
    path.file_name().unwrap().to_string_lossy().into_owned()
}

#[test]
fn last_is_the_highest_frame_number_and_pngs_and_poses_follow_the_number() {
    let dir = two_frame_run("last", &[0.0, 0.2]);
    let last = render_run(&dir, FrameSelection::Last, View::Top, &dir.join("last")).unwrap();
    assert_eq!(last.len(), 1);
    assert_eq!(file_name(&last[0]), "top_100000.png");

    // It is frame 100000's picture, not frame 99999's.
    let one = |n: usize, out: &str| {
        let written = render_run(&dir, FrameSelection::One(n), View::Top, &dir.join(out));
        let written = written.unwrap();
        assert_eq!(written.len(), 1);
        assert_eq!(file_name(&written[0]), format!("top_{n:05}.png"));
        pixels(&written[0])
    };
    assert_eq!(pixels(&last[0]), one(100000, "n100000"));
    assert_ne!(pixels(&last[0]), one(99999, "n99999"));

    let all = render_run(&dir, FrameSelection::All, View::Top, &dir.join("all")).unwrap();
    let names: Vec<String> = all.iter().map(|p| file_name(p)).collect();
    assert_eq!(names, ["top_99999.png", "top_100000.png"]);

    // The wall is drawn at frame 100000's pose (moved 0.2 in x): the same frame with the wall
    // unmoved gives another picture.
    let still = two_frame_run("still", &[0.0, 0.0]);
    let unmoved = render_run(&still, FrameSelection::Last, View::Top, &still.join("r")).unwrap();
    assert_ne!(pixels(&last[0]), pixels(&unmoved[0]));
    // and at frame 99999 both walls are at rest: the pictures agree
    let rest = render_run(
        &still,
        FrameSelection::One(99999),
        View::Top,
        &still.join("s"),
    );
    assert_eq!(pixels(&rest.unwrap()[0]), one(99999, "n99999b"));

    // A frame the run does not have is an error naming it.
    let error = render_run(&dir, FrameSelection::One(5), View::Top, &dir.join("x"))
        .unwrap_err()
        .to_string();
    assert!(error.contains("no frame 5"), "{error}");
}

#[test]
fn a_truncated_frame_is_skipped_with_a_warning() {
    let dir = two_frame_run("truncated", &[0.0, 0.0]);
    let mut bad = frame_bytes(0.5, 0.5);
    bad.truncate(bad.len() - 30);
    std::fs::write(dir.join("frames/frame_99998.ply"), bad).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_polywall"))
        .args(["render", "--all", "--view", "top"])
        .arg(&dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("warning") && stderr.contains("frame_99998.ply"),
        "{stderr}"
    );
    assert_eq!(
        stderr.trim().lines().count(),
        1,
        "one warning line: {stderr}"
    );
    let mut written: Vec<String> = std::fs::read_dir(dir.join("render"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    written.sort();
    assert_eq!(written, ["top_100000.png", "top_99999.png"]);
}
