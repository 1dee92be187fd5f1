//! `render` bookkeeping on a run directory made by hand: frames are ordered by the number in
//! their names (frame_100000 comes after frame_99999), PNGs are named by frame number, wall
//! poses are looked up by frame number, and a truncated frame is skipped with a warning; and
//! `--surface` draws the fluid as a closed, filled surface where the particles are.

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::DVec3;
use polywall::render::{render_run, render_run_as, FluidStyle, FrameSelection, View};
use polywall::wall::TriMesh;

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("polywall_render_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("frames")).unwrap();
    std::fs::create_dir_all(d.join("walls")).unwrap();
    d
}

/// A 4 x 4 lattice of spacing 0.1 in the plane z = 0, particle i moving at (1 + i) `speed` in x.
fn frame_bytes(time: f64, speed: f32) -> Vec<u8> {
    let particles: Vec<([f32; 3], f32)> = (0..16)
        .map(|i| {
            let (x, y) = (0.1 * (i % 4) as f32, 0.1 * (i / 4) as f32);
            ([x, y, 0.0], speed * (1 + i) as f32)
        })
        .collect();
    particle_frame_bytes(time, &particles)
}

/// A frame file as `polywall run` writes it: binary little-endian PLY, float32
/// x y z vx vy vz rho p and uint32 id; particles at the given positions moving in x at the
/// given speeds.
fn particle_frame_bytes(time: f64, particles: &[([f32; 3], f32)]) -> Vec<u8> {
    let n = particles.len();
    let mut b = format!(
        "ply\nformat binary_little_endian 1.0\ncomment polywall time {time}\nelement vertex {n}\n"
    );
    for p in ["x", "y", "z", "vx", "vy", "vz", "rho", "p"] {
        b += &format!("property float {p}\n");
    }
    b += "property uint id\nend_header\n";
    let mut bytes = b.into_bytes();
    for (i, &([x, y, z], vx)) in particles.iter().enumerate() {
        for f in [x, y, z, vx, 0.0, 0.0, 1000.0, 0.0] {
            bytes.extend(f.to_le_bytes());
        }
        bytes.extend((i as u32).to_le_bytes());
    }
    bytes
}

/// A small solid box wall, and walls.json with one pose per frame number: `shifts[k]` is the
/// x translation of the wall at frame `frames[k]`.
fn write_walls(dir: &Path, frames: &[usize], shifts: &[f64]) {
    let small = ([0.05, 0.05, -0.05], [0.15, 0.15, 0.05]);
    write_box_wall(dir, &[small], "solid", frames, shifts);
}

/// One wall of `kind` made of the boxes `lo`..`hi` as walls/0_block.obj, and walls.json
/// posing it at each of `frames` shifted by `shifts` in x.
fn write_box_wall(
    dir: &Path,
    boxes: &[([f64; 3], [f64; 3])],
    kind: &str,
    frames: &[usize],
    shifts: &[f64],
) {
    let mut obj = String::new();
    for (n, (lo, hi)) in boxes.iter().enumerate() {
        let cuboid = TriMesh::from_box(DVec3::from_array(*lo), DVec3::from_array(*hi));
        for v in &cuboid.vertices {
            obj += &format!("v {} {} {}\n", v.x, v.y, v.z);
        }
        for t in &cuboid.triangles {
            let [a, b, c] = t.map(|k| 8 * n + k as usize + 1);
            obj += &format!("f {a} {b} {c}\n");
        }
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
        "walls": [{"label": "block", "mesh": "walls/0_block.obj", "kind": kind,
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

/// Whether an RGBA pixel is in the fluid's colours: the speed scale's colours are saturated
/// (viridis at rest, even lit or shaded, is purple), the background, the walls' translucent
/// grey and the ink are not.
fn fluid_coloured(px: &[u8]) -> bool {
    let (lo, hi) = (px[0].min(px[1]).min(px[2]), px[0].max(px[1]).max(px[2]));
    hi - lo >= 20
}

/// The fluid-coloured pixels of a PNG left of the colour bar, as (width, height, mask).
fn fluid_mask(path: &Path) -> (usize, usize, Vec<bool>) {
    let image = tiny_skia::Pixmap::load_png(path).unwrap();
    let (w, h) = (image.width() as usize, image.height() as usize);
    let bar = w - 130;
    let mask = image
        .data()
        .chunks_exact(4)
        .enumerate()
        .map(|(i, px)| i % w < bar && fluid_coloured(px))
        .collect();
    (w, h, mask)
}

/// Bounding box (x0, y0, x1, y1) of the set pixels.
fn mask_bounds((w, _, mask): &(usize, usize, Vec<bool>)) -> [usize; 4] {
    let set = mask.iter().enumerate().filter(|(_, &m)| m).map(|(i, _)| i);
    set.fold([usize::MAX, usize::MAX, 0, 0], |b, i| {
        let (x, y) = (i % w, i / w);
        [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)]
    })
}

/// Fraction of the set pixels in the rectangle [x0, x1] x [y0, y1].
fn coverage((w, _, mask): &(usize, usize, Vec<bool>), [x0, y0, x1, y1]: [usize; 4]) -> f64 {
    let set = (y0..=y1)
        .flat_map(|y| (x0..=x1).map(move |x| y * w + x))
        .filter(|&i| mask[i])
        .count();
    set as f64 / ((x1 - x0 + 1) * (y1 - y0 + 1)) as f64
}

/// A run of one frame: a block of `[nx, ny, nz]` particles at rest (r = 0.01, from `low` + r
/// on every axis) and one wall of `kind` made of `boxes`.
fn block_run(
    name: &str,
    low: f32,
    [nx, ny, nz]: [usize; 3],
    boxes: &[([f64; 3], [f64; 3])],
    kind: &str,
) -> PathBuf {
    let dir = temp_dir(name);
    let (r, spacing) = (0.01f32, 0.02f32);
    let block: Vec<([f32; 3], f32)> = (0..nx * ny * nz)
        .map(|i| {
            let at = |k: usize| low + r + spacing * k as f32;
            ([at(i % nx), at(i / nx % ny), at(i / (nx * ny))], 0.0)
        })
        .collect();
    std::fs::write(
        dir.join("frames/frame_00000.ply"),
        particle_frame_bytes(0.0, &block),
    )
    .unwrap();
    write_box_wall(&dir, boxes, kind, &[0], &[0.0]);
    std::fs::write(
        dir.join("summary.json"),
        r#"{"particle_radius": 0.01, "rest_density": 1000.0}"#,
    )
    .unwrap();
    dir
}

const TANK: ([f64; 3], [f64; 3]) = ([0.0, 0.0, 0.0], [0.4, 0.4, 0.4]);

/// A block at rest in a container tank: the particle picture, with gaps between its disks,
/// fixes where the fluid is; the surface picture fills that place, holes and all closed, and
/// stays within a particle radius of it.
#[test]
fn the_surface_render_fills_the_fluid_where_the_particle_render_has_gaps() {
    let dir = block_run("surface", 0.06, [12, 12, 12], &[TANK], "container");
    let draw = |style| {
        let out = dir.join("render");
        render_run_as(&dir, FrameSelection::Last, View::Side, style, &out).unwrap()
    };
    let (particles, surface) = (draw(FluidStyle::Particles), draw(FluidStyle::Surface));
    assert_eq!(file_name(&surface[0]), "side_surface_00000.png");
    assert_ne!(pixels(&particles[0]), pixels(&surface[0]));

    let (disks, skin) = (fluid_mask(&particles[0]), fluid_mask(&surface[0]));
    let b = mask_bounds(&disks);
    // the block spans 12 spacings + 2r = 26 r, so a particle radius is 1/26 of it in pixels
    let px_r = (b[2] - b[0]) as f64 / 26.0;
    let inset = (2.0 * px_r) as usize;
    let inner = [b[0] + inset, b[1] + inset, b[2] - inset, b[3] - inset];
    let (filled, gappy) = (coverage(&skin, inner), coverage(&disks, inner));
    let s = mask_bounds(&skin);
    println!(
        "particles' fluid box {b:?} (r = {px_r:.1} px), surface's {s:?}; inside, fluid-coloured: \
         surface {filled:.4}, particles {gappy:.4}"
    );
    assert!(filled > 0.99, "the surface leaves holes: {filled}");
    assert!(
        gappy < 0.95,
        "the particle picture has no gaps to compare with: {gappy}"
    );
    // the surface lies about 0.15 r outside the disks' rims (tests/readers.rs' iso 0.6)
    let slack = (0.5 * px_r).ceil() as usize + 1;
    for k in 0..2 {
        assert!(
            s[k] + slack >= b[k] && s[k] <= b[k] + slack,
            "{s:?} vs {b:?}"
        );
        assert!(
            s[k + 2] <= b[k + 2] + slack && s[k + 2] + slack >= b[k + 2],
            "{s:?} vs {b:?}"
        );
    }

    let out = Command::new(env!("CARGO_BIN_EXE_polywall"))
        .args(["render", "--surface", "--view", "side", "--out"])
        .arg(dir.join("cli"))
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // the same picture but for pixels where triangles of equal depth meet: splashsurf's
    // threads may hand out the triangles in another order
    let cli = fluid_mask(&dir.join("cli/side_surface_00000.png"));
    let same = cli.2.iter().zip(&skin.2).filter(|(a, b)| a == b).count();
    let agree = same as f64 / skin.2.len() as f64;
    println!("CLI picture's fluid pixels agree on {agree:.5} of the picture");
    assert!(agree > 0.999, "{agree}");
}

/// The tank's far faces lie behind the pool inside it: the opaque surface hides them wholly,
/// so the surface picture in the tank equals, on every fluid pixel, the picture of the same
/// pool framed alike by two small cubes at the tank's corners, which hide nothing. (Sorted by
/// their centres, the tank's large far faces would be drawn over the surface's far parts.)
#[test]
fn a_container_never_veils_the_fluid_inside_it() {
    let corners = [
        ([0.0, 0.0, 0.0], [0.01, 0.01, 0.01]),
        ([0.39, 0.39, 0.39], [0.4, 0.4, 0.4]),
    ];
    // a pool on the floor: the floor's two triangles have their centres half-way back
    let pool = [18, 18, 3];
    let tank = block_run("veil_tank", 0.02, pool, &[TANK], "container");
    let open = block_run("veil_open", 0.02, pool, &corners, "solid");
    let draw = |dir: &Path| {
        let out = dir.join("render");
        let style = FluidStyle::Surface;
        render_run_as(dir, FrameSelection::Last, View::Iso, style, &out).unwrap()
    };
    let (in_tank, in_open) = (draw(&tank), draw(&open));
    let (a, b) = (pixels(&in_tank[0]), pixels(&in_open[0]));
    assert_eq!(a.len(), b.len(), "not framed alike");
    let fluid: Vec<usize> = (0..b.len() / 4)
        .filter(|&i| fluid_coloured(&b[4 * i..4 * i + 4]))
        .collect();
    // a veil of the walls' translucent grey moves a channel by ~80; splashsurf's threads may
    // move the surface by rounding, and a pixel's shade by a few levels
    let veiled = fluid
        .iter()
        .filter(|&&i| (0..3).any(|c| a[4 * i + c].abs_diff(b[4 * i + c]) > 16))
        .count();
    println!(
        "{veiled} of {} fluid pixels differ in the tank",
        fluid.len()
    );
    assert!(fluid.len() > 10_000);
    assert_eq!(veiled, 0);
}
