//! Frame files: binary little-endian PLY point clouds that ParaView, Blender, Houdini and numpy
//! read (SPEC sec. 11), one vertex element with float32 x y z vx vy vz rho p and uint32 id.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use super::atomic::write_atomically;
use crate::sph::particles::Particles;

const PROPERTIES: [&str; 8] = ["x", "y", "z", "vx", "vy", "vz", "rho", "p"];

/// Writes one frame atomically; `time` goes into a header comment.
pub fn write_frame(path: &Path, particles: &Particles, time: f64) -> Result<()> {
    write_atomically(path, |w| {
        let n = particles.len();
        write!(
            w,
            "ply\nformat binary_little_endian 1.0\ncomment polywall time {time}\n"
        )?;
        writeln!(w, "element vertex {n}")?;
        for p in PROPERTIES {
            writeln!(w, "property float {p}")?;
        }
        writeln!(w, "property uint id\nend_header")?;
        for i in 0..n {
            let (x, v) = (particles.pos[i], particles.vel[i]);
            let values = [
                x.x,
                x.y,
                x.z,
                v.x,
                v.y,
                v.z,
                particles.rho[i],
                particles.pressure[i],
            ];
            for f in values {
                w.write_all(&f.to_le_bytes())?;
            }
            w.write_all(&particles.id[i].to_le_bytes())?;
        }
        Ok(())
    })
}

/// One particle of a frame as read back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameParticle {
    pub pos: [f32; 3],
    pub vel: [f32; 3],
    pub rho: f32,
    pub p: f32,
    pub id: u32,
}

/// A frame as read back: its time and particles.
pub struct Frame {
    pub time: f64,
    pub particles: Vec<FrameParticle>,
}

/// Reads a frame written by [`write_frame`] (used by `render`, experiments and tests).
pub fn read_frame(path: &Path) -> Result<Frame> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .with_context(|| format!("cannot read {}", path.display()))?;
    let end = b"end_header\n";
    let Some(hdr_len) = bytes.windows(end.len()).position(|w| w == end) else {
        bail!("{}: not a PLY file (no end_header)", path.display());
    };
    let header = std::str::from_utf8(&bytes[..hdr_len]).context("PLY header is not text")?;
    let mut n = None;
    let mut time = 0.0;
    for line in header.lines() {
        if let Some(c) = line.strip_prefix("element vertex ") {
            n = c.trim().parse::<usize>().ok();
        }
        if let Some(c) = line.strip_prefix("comment polywall time ") {
            time = c.trim().parse().unwrap_or(0.0);
        }
    }
    let n = n.with_context(|| format!("{}: no vertex element", path.display()))?;
    let body = &bytes[hdr_len + end.len()..];
    let stride = 4 * (PROPERTIES.len() + 1);
    if body.len() < n * stride {
        bail!("{}: truncated ({} particles announced)", path.display(), n);
    }
    let f = |b: &[u8], k: usize| f32::from_le_bytes(b[4 * k..4 * k + 4].try_into().unwrap());
    let particles = body
        .chunks_exact(stride)
        .take(n)
        .map(|b| FrameParticle {
            pos: [f(b, 0), f(b, 1), f(b, 2)],
            vel: [f(b, 3), f(b, 4), f(b, 5)],
            rho: f(b, 6),
            p: f(b, 7),
            id: u32::from_le_bytes(b[32..36].try_into().unwrap()),
        })
        .collect();
    Ok(Frame { time, particles })
}

/// The frame number in a frame file's name: the digits after the last `_` of the stem
/// (`frame_00042.ply` -> 42).
pub fn frame_number(path: &Path) -> Option<usize> {
    let stem = path.file_stem()?.to_str()?;
    let digits = stem.rsplit('_').next()?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// The PLY frames of `frames_dir` with their numbers, ordered by number.
pub fn numbered_frames(frames_dir: &Path) -> Result<Vec<(usize, PathBuf)>> {
    let mut frames: Vec<(usize, PathBuf)> = std::fs::read_dir(frames_dir)
        .with_context(|| format!("cannot read {}", frames_dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "ply"))
        .filter_map(|p| frame_number(&p).map(|n| (n, p)))
        .collect();
    frames.sort();
    Ok(frames)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;

    #[test]
    fn frame_round_trips() {
        let mut p = Particles::default();
        p.push(
            Vec3A::new(1.0, 2.0, 3.0),
            Vec3A::new(-1.0, 0.5, 0.25),
            1000.0,
        );
        p.push(Vec3A::new(-4.0, 5.5, 6.0), Vec3A::ZERO, 998.0);
        p.pressure[1] = 12.5;
        let path = std::env::temp_dir().join(format!("polywall_frame_{}.ply", std::process::id()));
        write_frame(&path, &p, 0.125).unwrap();
        let f = read_frame(&path).unwrap();
        std::fs::remove_file(&path).ok();
        assert_eq!(f.time, 0.125);
        assert_eq!(f.particles.len(), 2);
        assert_eq!(f.particles[1].pos, [-4.0, 5.5, 6.0]);
        assert_eq!(f.particles[1].p, 12.5);
        assert_eq!(f.particles[1].id, 1);
        assert_eq!(f.particles[0].vel, [-1.0, 0.5, 0.25]);
    }
}
