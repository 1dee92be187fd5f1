//! Checkpoints (`DIR/checkpoint.bin`, `[output] checkpoint_every`): the whole evolving state of
//! a run after a written frame, so that `polywall run --resume` continues it and writes the
//! same frames, byte for byte, as a run that was never stopped.
//!
//! Layout: the line `polywall checkpoint 1`, the JSON header's length (u64 LE), the JSON header
//! ([`CheckpointHeader`]), then the particle arrays in their current order: n (u64 LE), then
//! positions and velocities (3 f32 each), densities, pressures (f32) and ids (u32), then the
//! pressure solver's `solver_arrays` per-particle arrays ([`CarriedState`], n f32 each), all
//! LE. Everything else a step needs is recomputed from these and the scene.
//! (A checkpoint written before the solver's arrays were kept has none: its DFSPH run resumes
//! with cold warm starts.)

use std::io::{Read, Write};
use std::path::Path;

use anyhow::{bail, ensure, Context, Result};
use glam::Vec3A;
use serde::{Deserialize, Serialize};

use super::summary::FrameStats;
use crate::boundary::guard::GuardHits;
use crate::output::atomic::write_atomically;
use crate::output::series::SeriesEntries;
use crate::output::walls::FrameTransforms;
use crate::pressure::CarriedState;
use crate::sph::particles::Particles;
use crate::sph::timings::PhaseTimes;
use crate::world::emitter::EmitterState;
use crate::world::Simulation;

const MAGIC: &[u8] = b"polywall checkpoint 1\n";

/// The state beside the particle arrays.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CheckpointHeader {
    /// The frame written just before the checkpoint.
    pub frame: usize,
    pub time: f64,
    pub steps: u64,
    pub particle_steps: u64,
    pub guard_hits: GuardHits,
    pub timings: PhaseTimes,
    pub removed_outside: usize,
    /// [`Particles::next_id`].
    pub next_id: u32,
    pub emitters: Vec<EmitterState>,
    pub stats: FrameStats,
    pub wall_frames: Vec<FrameTransforms>,
    pub series: SeriesEntries,
    /// What the pressure solver carries between steps (its arrays follow the particles').
    #[serde(default)]
    pub solver_state: Option<CarriedState>,
    /// How many per-particle arrays of the solver follow the particles'.
    #[serde(default)]
    pub solver_arrays: usize,
}

/// Writes `sim`'s state with `header` to `path`, atomically.
pub fn write_checkpoint(path: &Path, sim: &Simulation, header: &CheckpointHeader) -> Result<()> {
    let json = serde_json::to_vec(header)?;
    let p = &sim.solver.particles;
    write_atomically(path, |w| {
        w.write_all(MAGIC)?;
        w.write_all(&(json.len() as u64).to_le_bytes())?;
        w.write_all(&json)?;
        w.write_all(&(p.len() as u64).to_le_bytes())?;
        for v in p.pos.iter().chain(&p.vel) {
            for c in v.to_array() {
                w.write_all(&c.to_le_bytes())?;
            }
        }
        for &x in p.rho.iter().chain(&p.pressure) {
            w.write_all(&x.to_le_bytes())?;
        }
        for &id in &p.id {
            w.write_all(&id.to_le_bytes())?;
        }
        let arrays = header.solver_state.iter().flat_map(|s| &s.arrays);
        for &x in arrays.flatten() {
            w.write_all(&x.to_le_bytes())?;
        }
        Ok(())
    })
}

/// Reads a checkpoint: its header and particles.
pub fn read_checkpoint(path: &Path) -> Result<(CheckpointHeader, Particles)> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .with_context(|| format!("cannot read {}", path.display()))?;
    let bad =
        |what: &str| anyhow::anyhow!("{}: not a polywall checkpoint ({what})", path.display());
    let rest = bytes
        .strip_prefix(MAGIC)
        .ok_or_else(|| bad("no header line"))?;
    let mut cursor = Cursor { bytes: rest, at: 0 };
    let json_len = cursor.u64().ok_or_else(|| bad("truncated"))? as usize;
    let json = cursor
        .take(json_len)
        .ok_or_else(|| bad("truncated header"))?;
    let mut header: CheckpointHeader =
        serde_json::from_slice(json).map_err(|e| bad(&format!("header: {e}")))?;
    let n = cursor.u64().ok_or_else(|| bad("truncated"))? as usize;
    let k = header.solver_arrays;
    ensure!(
        header.solver_state.is_some() || k == 0,
        bad("solver arrays without a solver state")
    );
    ensure!(
        // checked: a corrupt header must not overflow the expected length
        (k.checked_mul(4).and_then(|b| b.checked_add(36))).and_then(|b| n.checked_mul(b))
            == Some(cursor.remaining()),
        bad(&format!(
            "{} bytes of particle data for {n} particles",
            cursor.remaining()
        ))
    );
    let vectors =
        |f: Vec<f32>| -> Vec<Vec3A> { f.chunks_exact(3).map(Vec3A::from_slice).collect() };
    let pos = vectors(cursor.words(3 * n, f32::from_le_bytes));
    let vel = vectors(cursor.words(3 * n, f32::from_le_bytes));
    let rho = cursor.words(n, f32::from_le_bytes);
    let pressure = cursor.words(n, f32::from_le_bytes);
    let id = cursor.words(n, u32::from_le_bytes);
    if let Some(state) = header.solver_state.as_mut() {
        state.arrays = (0..k)
            .map(|_| cursor.words(n, f32::from_le_bytes))
            .collect();
    }
    let particles = Particles {
        next_id: header.next_id,
        acc: vec![Vec3A::ZERO; n],
        pos,
        vel,
        rho,
        pressure,
        id,
    };
    if header.emitters.len() > 1 << 20 {
        bail!(bad("implausible emitter count"));
    }
    Ok((header, particles))
}

/// Little-endian reads from a byte slice.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let s = self.bytes.get(self.at..self.at.checked_add(n)?)?;
        self.at += n;
        Some(s)
    }

    fn array<const N: usize>(&mut self) -> Option<[u8; N]> {
        self.take(N)?.try_into().ok()
    }

    fn u64(&mut self) -> Option<u64> {
        self.array().map(u64::from_le_bytes)
    }

    /// `count` 4-byte words read by `from`, where the length was checked.
    fn words<T>(&mut self, count: usize, from: fn([u8; 4]) -> T) -> Vec<T> {
        (0..count)
            .map(|_| from(self.array().expect("length checked")))
            .collect()
    }

    fn remaining(&self) -> usize {
        self.bytes.len() - self.at
    }
}
