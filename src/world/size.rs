//! Size estimates made before anything big is allocated (docs/scene.md, "Size limits"): fluid
//! particles, wall voxels, frames and bytes, from the scene's numbers and the walls' placed
//! meshes alone. A scene above a limit is refused with one line that names the numbers, the
//! limit and the key to change, instead of growing for minutes until the machine runs out of
//! memory.

use glam::DVec3;

use crate::scene::{Auto, Scene};
use crate::sph::params::SolverKind;
use crate::sph::resolution::Resolution;
use crate::wall::TriMesh;

/// Most fluid particles (lattice plus emitted over the run) a scene may ask for.
pub const MAX_PARTICLES: f64 = 2e8;
/// Most voxels one wall's discrete boundary may have.
pub const MAX_VOXELS: f64 = 2e8;
/// Most frames a run may write (`duration x frame_rate + 1`).
pub const MAX_FRAMES: f64 = 1e5;
/// Bytes per fluid particle with WCSPH: docs/performance.md measured 145 bytes of peak RSS per
/// particle at 1M particles, of which 38 were the tank's voxels; about 110 for the fluid.
pub const BYTES_PER_PARTICLE: f64 = 150.0;
/// Bytes per fluid particle with DFSPH and its automatic pair cache (at most 32 bytes a
/// particle beyond 1M particles): docs/performance.md measured 185 bytes of peak RSS per
/// particle at 1M particles, of which 38 were the tank's voxels.
pub const BYTES_PER_DFSPH_PARTICLE: f64 = 200.0;
/// Bytes per voxel at the default voxel size (reach (h + a) / a = 3): docs/performance.md,
/// 38 MB for 594,012 voxels (64 bytes); the candidate lists grow with the reach in voxels.
pub const BYTES_PER_VOXEL: f64 = 100.0;
/// Cells a surface of area A overlaps on a grid of size a, per A / a^2: 1 for a face on a grid
/// plane, up to about sqrt(3) plus the cells the surface grazes for a diagonal one.
const SHELL_FACTOR: f64 = 3.0;

/// What a wall's estimate needs: its index, label, placed mesh (world frame, t = 0), voxel
/// size and whether it is sampled with boundary particles.
pub struct WallSize<'a> {
    pub index: usize,
    pub label: &'a str,
    pub mesh: &'a TriMesh,
    pub voxel_size: f64,
    pub particles: bool,
}

/// The estimate of a scene's size.
#[derive(Clone, Debug, PartialEq)]
pub struct SizeEstimate {
    /// Lattice sites of each fluid block (before walls drop any).
    pub block_particles: Vec<f64>,
    /// Lattice sites inside each fluid mesh: its enclosed volume / (2r)^3.
    pub mesh_particles: Vec<f64>,
    /// Particles each emitter emits over the run.
    pub emitter_particles: Vec<f64>,
    /// Voxels of each wall (upper bound-ish: `3 A / a^2` plus the cells along the edges, at
    /// most the cells of the bounding box).
    pub wall_voxels: Vec<f64>,
    /// Bytes of each wall: its voxels and, for `boundary = "particles"`, its boundary
    /// particles (mesh area / r^2, charged as fluid particles).
    pub wall_bytes: Vec<f64>,
    /// Frames written, frame 0 included.
    pub frames: f64,
    /// Bytes of memory the run needs, about.
    pub bytes: f64,
    /// Bytes charged per fluid particle for the scene's pressure solver.
    pub bytes_per_particle: f64,
}

impl SizeEstimate {
    /// The estimate of `scene` over `duration` with its walls `walls` and its fluid meshes
    /// `fluid_meshes` placed.
    pub fn new(
        scene: &Scene,
        res: &Resolution,
        duration: f64,
        walls: &[WallSize],
        fluid_meshes: &[&TriMesh],
    ) -> SizeEstimate {
        let s = res.spacing;
        let block_particles = scene
            .fluid_block
            .iter()
            .map(|b| {
                // as `fill_blocks` counts its lattice
                let n = (DVec3::from_array(b.max) - DVec3::from_array(b.min)) / s + 1e-6;
                n.x.floor() * n.y.floor() * n.z.floor()
            })
            .collect();
        // a lattice of spacing s holds one site per s^3 of a body larger than s
        let mesh_particles = fluid_meshes
            .iter()
            .map(|m| m.signed_volume().abs() / s.powi(3))
            .collect();
        let emitter_particles = scene
            .emitter
            .iter()
            .map(|e| {
                let per_side = (e.radius / s).floor();
                // lattice points within the disk: at most the square's, about pi R^2 / s^2
                let disk = (std::f64::consts::PI * (e.radius / s + 1.0).powi(2))
                    .min((2.0 * per_side + 1.0).powi(2));
                let active = (e.end.min(duration) - e.start).max(0.0);
                // the disk is built even when the jet never emits
                disk * (e.speed / s * active).ceil().max(1.0)
            })
            .collect();
        let bytes_per_particle = match scene.simulation.solver {
            SolverKind::Wcsph => BYTES_PER_PARTICLE,
            SolverKind::Dfsph => BYTES_PER_DFSPH_PARTICLE,
        };
        let reach = res.h;
        let (wall_voxels, wall_bytes): (Vec<f64>, Vec<f64>) = walls
            .iter()
            .map(|w| {
                let a = w.voxel_size;
                let voxels = voxel_estimate(w.mesh, a);
                let lists = ((2.0 * (reach + a) / a + 1.0) / 7.0).max(1.0);
                let mut bytes = voxels * BYTES_PER_VOXEL * lists;
                if w.particles {
                    bytes += area(w.mesh) / (res.radius * res.radius) * BYTES_PER_PARTICLE;
                }
                (voxels, bytes)
            })
            .unzip();
        let frames = (duration * scene.simulation.frame_rate).floor() + 1.0;
        let mut est = SizeEstimate {
            block_particles,
            mesh_particles,
            emitter_particles,
            wall_voxels,
            wall_bytes,
            frames,
            bytes: 0.0,
            bytes_per_particle,
        };
        est.bytes = est.particles() * bytes_per_particle + est.wall_bytes.iter().sum::<f64>();
        // a fixed pair cache may take all of its budget
        if let (SolverKind::Dfsph, Auto::Value(mb)) =
            (scene.simulation.solver, scene.simulation.pair_cache_mb)
        {
            est.bytes += mb * (1u64 << 20) as f64;
        }
        est
    }

    /// All fluid particles: the lattice and what the emitters add.
    pub fn particles(&self) -> f64 {
        self.lattice_particles() + self.emitter_particles.iter().sum::<f64>()
    }

    /// The start lattice's particles: the blocks' and the meshes'.
    fn lattice_particles(&self) -> f64 {
        self.block_particles.iter().sum::<f64>() + self.mesh_particles.iter().sum::<f64>()
    }

    /// Checks the estimate against the limits and against `available` bytes of memory (None:
    /// unknown, no memory check); the error is one line with the numbers, the limit and the
    /// key to change. `walls` gives the walls' indices and labels, as passed to [`Self::new`].
    pub fn check(
        &self,
        scene: &Scene,
        walls: &[WallSize],
        available: Option<f64>,
    ) -> Result<(), String> {
        let sim = &scene.simulation;
        if above(self.frames, MAX_FRAMES) {
            return Err(format!(
                "the run would write {} frames (duration {} s x frame_rate {} /s + 1), more than \
                 the limit of {MAX_FRAMES}: lower simulation.frame_rate or simulation.duration",
                sci(self.frames),
                sim.duration,
                sim.frame_rate
            ));
        }
        let particles = self.particles();
        if above(particles, MAX_PARTICLES) {
            return Err(format!(
                "the scene would have about {} fluid particles ({}) at particle_radius {} m, \
                 more than the limit of {}: raise simulation.particle_radius{}",
                sci(particles),
                self.largest_source(),
                sim.particle_radius,
                sci(MAX_PARTICLES),
                self.emitter_hint()
            ));
        }
        for (w, &voxels) in walls.iter().zip(&self.wall_voxels) {
            if above(voxels, MAX_VOXELS) {
                return Err(format!(
                    "wall[{}] ({}) would have about {} voxels of size {} m (surface {:.3e} m^2), \
                     more than the limit of {}: raise wall[{}].voxel_size",
                    w.index,
                    w.label,
                    sci(voxels),
                    w.voxel_size,
                    area(w.mesh),
                    sci(MAX_VOXELS),
                    w.index
                ));
            }
        }
        if let Some(avail) = available {
            if above(self.bytes, avail) {
                let fluid = particles * self.bytes_per_particle;
                let (walls_bytes, worst) = self.wall_bytes.iter().zip(walls).fold(
                    (0.0, None),
                    |(sum, worst): (f64, Option<(f64, usize)>), (&b, w)| {
                        let worst = match worst {
                            Some((wb, _)) if wb >= b => worst,
                            _ => Some((b, w.index)),
                        };
                        (sum + b, worst)
                    },
                );
                let key = match worst {
                    Some((_, i)) if walls_bytes > fluid => format!("wall[{i}].voxel_size"),
                    _ => format!(
                        "simulation.particle_radius (now {} m){}",
                        sim.particle_radius,
                        self.emitter_hint()
                    ),
                };
                return Err(format!(
                    "the scene would need about {} of memory ({} fluid particles x {} bytes, \
                     walls {}), more than the {} available (MemAvailable): raise {key}",
                    bytes(self.bytes),
                    sci(particles),
                    self.bytes_per_particle,
                    bytes(walls_bytes),
                    bytes(avail)
                ));
            }
        }
        Ok(())
    }

    /// The largest contributor to the particle count, for the message.
    fn largest_source(&self) -> String {
        let blocks = self
            .block_particles
            .iter()
            .enumerate()
            .map(|(i, &n)| (n, format!("fluid_block[{i}]")));
        let meshes = self
            .mesh_particles
            .iter()
            .enumerate()
            .map(|(i, &n)| (n, format!("fluid_mesh[{i}]")));
        let jets = self
            .emitter_particles
            .iter()
            .enumerate()
            .map(|(i, &n)| (n, format!("emitter[{i}]")));
        blocks
            .chain(meshes)
            .chain(jets)
            .fold(None, |best: Option<(f64, String)>, (n, name)| match best {
                Some((b, _)) if !above(n, b) => best,
                _ => Some((n, name)),
            })
            .map_or_else(String::new, |(n, name)| format!("{name}: {}", sci(n)))
    }

    fn emitter_hint(&self) -> &'static str {
        let jets: f64 = self.emitter_particles.iter().sum();
        if jets > self.lattice_particles() {
            " or shorten the emitters (end, radius, speed)"
        } else {
            ""
        }
    }
}

/// Whether `x` exceeds `limit`; a NaN (never valid) does.
fn above(x: f64, limit: f64) -> bool {
    x.is_nan() || x > limit
}

/// The machine's available memory (`MemAvailable` of /proc/meminfo), where known.
pub fn available_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// The voxel size of a wall as the set-up takes it (auto = the particle spacing).
pub fn voxel_size(spec: Auto, res: &Resolution) -> f64 {
    match spec {
        Auto::Auto => res.spacing,
        Auto::Value(a) => a,
    }
}

/// Surface area of the mesh.
fn area(mesh: &TriMesh) -> f64 {
    (0..mesh.triangles.len() as u32)
        .map(|t| {
            let [a, b, c] = mesh.corners(t);
            0.5 * (b - a).cross(c - a).length()
        })
        .sum()
}

/// Voxels of a mesh on a grid of size `a`: `SHELL_FACTOR A / a^2` plus two cells per edge
/// length a and eight per triangle (the cells small triangles touch), at most the cells of the
/// bounding box.
fn voxel_estimate(mesh: &TriMesh, a: f64) -> f64 {
    let edges: f64 = (0..mesh.triangles.len() as u32)
        .map(|t| {
            let [p, q, r] = mesh.corners(t);
            (q - p).length() + (r - q).length() + (p - r).length()
        })
        .sum();
    let surface =
        SHELL_FACTOR * area(mesh) / (a * a) + 2.0 * edges / a + 8.0 * mesh.triangles.len() as f64;
    let (lo, hi) = mesh.bounds();
    let cells = ((hi - lo) / a + 2.0).floor();
    surface.min(cells.x * cells.y * cells.z)
}

/// `1.2e12`-style, or the integer where small.
fn sci(x: f64) -> String {
    if x.is_finite() && x.abs() < 1e6 {
        format!("{x:.0}")
    } else {
        format!("{x:.2e}")
    }
}

fn bytes(b: f64) -> String {
    if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else {
        format!("{:.1} MB", b / 1e6)
    }
}
