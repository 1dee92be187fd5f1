//! Build cost and query speed of a discrete boundary at simulation scale. Ignored by default:
//! `cargo test --release --test wall_perf -- --ignored --nocapture`.

use std::time::Instant;

use glam::{DVec3, Vec3A};
use polywall::wall::{DiscreteBoundary, TriMesh, WallKind};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

#[test]
#[ignore]
fn box_container_4x3x1_5_at_4cm() {
    let mesh = TriMesh::from_box(DVec3::ZERO, DVec3::new(4.0, 3.0, 1.5));
    let start = Instant::now();
    let boundary =
        DiscreteBoundary::build(&mesh, WallKind::Container, 0.04, 0.5, 0.12, "box wall").unwrap();
    let build_seconds = start.elapsed().as_secs_f64();
    let voxels = boundary.voxel_count();
    println!(
        "build {build_seconds:.3} s: {voxels} voxels, {} query cells, {} candidate entries, \
         {} bytes ({:.0} bytes per voxel)",
        boundary.query_cell_count(),
        boundary.candidate_entries(),
        boundary.heap_bytes(),
        boundary.heap_bytes() as f64 / voxels as f64,
    );

    let mut rng = StdRng::seed_from_u64(1);
    for (name, lo, hi) in [
        ("whole tank", Vec3A::ZERO, Vec3A::new(4.0, 3.0, 1.5)),
        (
            "within reach of the floor",
            Vec3A::ZERO,
            Vec3A::new(4.0, 3.0, 0.12),
        ),
    ] {
        let points: Vec<Vec3A> = (0..1_000_000)
            .map(|_| {
                Vec3A::new(
                    rng.random_range(lo.x..hi.x),
                    rng.random_range(lo.y..hi.y),
                    rng.random_range(lo.z..hi.z),
                )
            })
            .collect();
        let start = Instant::now();
        let (mut found, mut scanned) = (0u64, 0u64);
        for &p in &points {
            if let Some(n) = boundary.nearest_voxel(p) {
                found += 1;
                scanned += n.candidates_scanned as u64;
            }
        }
        let nanoseconds = start.elapsed().as_secs_f64() * 1e9 / points.len() as f64;
        let start = Instant::now();
        let samples = points.iter().filter_map(|&p| boundary.query(p)).count();
        let query_ns = start.elapsed().as_secs_f64() * 1e9 / points.len() as f64;
        assert_eq!(samples as u64, found);
        println!(
            "{name}: {found} of {} within reach, {:.2} candidates scanned on average, \
             nearest_voxel {nanoseconds:.1} ns, query {query_ns:.1} ns per point",
            points.len(),
            scanned as f64 / found.max(1) as f64,
        );
    }

    let start = Instant::now();
    let mut crossings = 0;
    for _ in 0..100_000 {
        let a = Vec3A::new(
            rng.random_range(0.0..4.0),
            rng.random_range(0.0..3.0),
            rng.random_range(0.0..0.05),
        );
        let b = a + Vec3A::new(0.0, 0.0, -rng.random_range(0.0..0.1));
        crossings += boundary.first_crossing(a, b).is_some() as usize;
    }
    println!(
        "first_crossing: {:.0} ns per short segment near the floor ({crossings} crossings)",
        start.elapsed().as_secs_f64() * 1e9 / 1e5
    );
}

/// The faces-per-cell table of the exact wall density (docs/method.md (M15)) for the 157k dam
/// break's tank (r = 1.2 m / 108) and for the mountain example's catching tank (r = 0.002):
/// build time, cells, and bytes.
#[test]
#[ignore]
fn near_faces_of_the_dam_break_and_mountain_tanks() {
    use polywall::wall::near_faces::NearFaces;
    for (name, max, min, r) in [
        (
            "157k dam-break tank",
            DVec3::new(4.0, 1.5, 3.0),
            DVec3::ZERO,
            0.6 / 54.0,
        ),
        (
            "mountain catching tank",
            DVec3::new(0.30, 0.22, 0.20),
            DVec3::new(-0.30, -0.22, -0.05),
            0.002,
        ),
    ] {
        let mut mesh = TriMesh::from_box(min, max);
        mesh.invert();
        let start = Instant::now();
        let near = NearFaces::build(&mesh, 4.0 * r);
        let seconds = start.elapsed().as_secs_f64();
        let (cells, several) = near.cell_counts();
        println!(
            "{name}: near faces built in {seconds:.4} s, {cells} cells ({several} with several \
             planes), {} bytes",
            near.heap_bytes()
        );
    }
}

/// The per-step clipping of the wave tank's piston against its tank (docs/method.md (M17)):
/// examples/wave_tank's meshes, the piston at the poses of its stroke.
#[test]
#[ignore]
fn union_patch_of_the_wave_tank_piston() {
    use glam::DAffine3;
    use polywall::wall::solid_union::{unite, UnionPatch, UnionWall};
    let mut tank = TriMesh::from_box(DVec3::ZERO, DVec3::new(1.6, 0.12, 0.3));
    tank.invert(); // the discrete boundary's mesh of a container
    let piston = TriMesh::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/wave_tank/piston.obj"),
    )
    .unwrap();
    let walls = [
        Some(UnionWall {
            mesh: &tank,
            moving: false,
        }),
        Some(UnionWall {
            mesh: &piston,
            moving: true,
        }),
    ];
    let start = Instant::now();
    let solids = unite(&walls, 0.02);
    let setup = start.elapsed().as_secs_f64();
    let cut = solids[1].cut.as_ref().unwrap();
    let mut patch = UnionPatch::default();
    let n = 10_000;
    let start = Instant::now();
    let mut triangles = 0;
    for k in 0..n {
        let x = 0.04 * (2.0 * std::f64::consts::PI * k as f64 / n as f64).sin();
        cut.patch(
            &DAffine3::from_translation(DVec3::new(-x, 0.0, 0.0)),
            &mut patch,
        );
        triangles += patch.len();
    }
    let seconds = start.elapsed().as_secs_f64();
    println!(
        "wave tank piston: united in {:.1} us; patch {:.2} us per step, {:.1} triangles on average",
        setup * 1e6,
        seconds / n as f64 * 1e6,
        triangles as f64 / n as f64
    );
}
