//! Wall placement for renders and users: every wall's world-space mesh at t = 0 as an OBJ file
//! and `walls.json`, the rigid transform of every wall at every written frame.
//!
//! `DIR/walls/<index>_<label>.obj` holds the mesh after scale, rotate and translate (as written
//! in the scene, before a container is inverted). `DIR/walls.json` is
//! `{"walls": [{label, mesh, kind, boundary, moving}], "frames": [{frame, time, transforms}]}`,
//! one frame entry per PLY frame and one transform per wall, mapping the OBJ's vertices to the
//! wall's pose at that frame: x' = R x + T, R the unit quaternion `rotation` = [qx, qy, qz, qw].

use std::io::{BufWriter, Write};
use std::path::Path;

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};

use super::atomic::write_atomically;
use crate::boundary::Wall;
use crate::wall::TriMesh;

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct WallRecord {
    pub label: String,
    /// The OBJ file, relative to the output directory.
    pub mesh: String,
    /// "container", "solid" or "shell".
    pub kind: String,
    /// "reconstructed" or "particles".
    pub boundary: String,
    pub moving: bool,
}

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct Transform {
    pub translation: [f64; 3],
    /// Unit quaternion [qx, qy, qz, qw].
    pub rotation: [f64; 4],
}

impl Transform {
    /// The rigid transform from the wall's t = 0 world-space mesh to its pose at `time`.
    pub fn at(wall: &Wall, time: f64) -> Transform {
        let s = wall.motion.state(time);
        Transform {
            translation: s.translation().to_array(),
            rotation: s.rotation.to_array(),
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FrameTransforms {
    pub frame: usize,
    pub time: f64,
    pub transforms: Vec<Transform>,
}

/// The contents of `walls.json`, gathered while a run writes its frames.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct WallsJson {
    pub walls: Vec<WallRecord>,
    pub frames: Vec<FrameTransforms>,
}

impl WallsJson {
    /// Writes every wall's OBJ under `out_dir/walls/` and starts an empty frame list.
    pub fn export_meshes(out_dir: &Path, walls: &[Wall]) -> Result<WallsJson> {
        let dir = out_dir.join("walls");
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        let mut records = Vec::new();
        for (i, w) in walls.iter().enumerate() {
            let mesh = format!("walls/{i}_{}.obj", file_label(&w.label));
            write_obj(&out_dir.join(&mesh), &w.mesh)?;
            records.push(WallRecord {
                label: w.label.clone(),
                mesh,
                kind: format!("{:?}", w.kind).to_lowercase(),
                boundary: w.method.name().into(),
                moving: w.is_moving(),
            });
        }
        Ok(WallsJson {
            walls: records,
            frames: Vec::new(),
        })
    }

    /// Records the walls' poses at one written frame.
    pub fn record(&mut self, frame: usize, time: f64, walls: &[Wall]) {
        let transforms = walls.iter().map(|w| Transform::at(w, time)).collect();
        self.frames.push(FrameTransforms {
            frame,
            time,
            transforms,
        });
    }

    /// Writes `walls.json` atomically (after every frame: a run cut short stays placeable).
    pub fn write(&self, out_dir: &Path) -> Result<()> {
        let text = serde_json::to_string(self)? + "\n";
        write_atomically(&out_dir.join("walls.json"), |w| {
            w.write_all(text.as_bytes())
        })
    }
}

/// The part of a wall label usable in a file name: the mesh file's stem (or the label), with
/// anything but ASCII letters, digits, '-' and '_' replaced by '_'.
pub(crate) fn file_label(label: &str) -> String {
    let stem = Path::new(label)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or(label);
    stem.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Wavefront OBJ: `v x y z` lines and 1-based `f a b c` triangles, orientation kept.
pub fn write_obj(path: &Path, mesh: &TriMesh) -> Result<()> {
    let file =
        std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut w = BufWriter::new(file);
    for v in &mesh.vertices {
        writeln!(w, "v {} {} {}", v.x, v.y, v.z)?;
    }
    for t in &mesh.triangles {
        writeln!(w, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?;
    }
    w.flush()
        .with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_become_file_names() {
        assert_eq!(
            file_label("examples/paddle/paddle blade.obj"),
            "paddle_blade"
        );
        assert_eq!(file_label("wall[1] box"), "wall_1__box");
    }

    #[test]
    fn obj_round_trips_through_the_loader() {
        let mesh = TriMesh::from_box(glam::DVec3::ZERO, glam::DVec3::new(1.0, 2.0, 0.5));
        let path = std::env::temp_dir().join(format!("polywall_obj_{}.obj", std::process::id()));
        write_obj(&path, &mesh).unwrap();
        let back = TriMesh::load(&path).unwrap();
        std::fs::remove_file(&path).ok();
        // the loader welds and renumbers vertices and reads f32: compare triangles by their
        // corners (cyclic order kept), rounded
        let corner_sets = |m: &TriMesh| {
            let mut tris: Vec<String> = (0..m.triangles.len() as u32)
                .map(|t| {
                    let c = m.corners(t).map(|v| format!("{:.5?}", v.to_array()));
                    let first = (0..3).min_by_key(|&k| c[k].clone()).unwrap();
                    (0..3).map(|k| c[(first + k) % 3].clone()).collect()
                })
                .collect();
            tris.sort();
            tris
        };
        assert_eq!(corner_sets(&back), corner_sets(&mesh));
    }
}
