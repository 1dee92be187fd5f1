//! What a moving wall costs per step: the paddle example (about 10,000 particles, a static tank
//! and a blade) stepped with the blade turning and with the same blade at rest, in one run.
//! Same fixed time step for both; the blade turns slowly (20 deg/s) so that both runs keep
//! nearly the same particle arrangement over the samples and only the wall machinery differs
//! (pose per step, body-frame mapping in the query and the guard, wall velocity).
//!
//! `cargo bench --bench moving_wall`; compare the two medians. On a loaded machine wall-clock
//! medians are noisy; instruction counts are steadier: run one benchmark at a time under
//! `valgrind --tool=callgrind` with `--sample-count 5` and `25`, and difference the totals.

use std::path::Path;

use polywall::scene::{Auto, Scene};
use polywall::world::Simulation;

fn main() {
    divan::main();
}

fn paddle(moving: bool) -> Simulation {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/paddle/scene.toml");
    let mut scene = Scene::load(&path).expect("paddle example loads");
    scene.simulation.time_step = Auto::Value(2e-4);
    let blade = &mut scene.wall[1];
    match (&mut blade.motion, moving) {
        (Some(m), true) => m.angular_velocity_deg = [0.0, 0.0, 20.0],
        (m, _) => *m = None,
    }
    let mut sim = Simulation::from_scene(&scene).expect("paddle example builds");
    // past the first steps, where the start lattice settles
    for _ in 0..20 {
        sim.step(1.0);
    }
    sim
}

fn steps(bencher: divan::Bencher, moving: bool) {
    let mut sim = paddle(moving);
    bencher.bench_local(|| sim.step(1.0));
}

#[divan::bench(sample_count = 200, sample_size = 1)]
fn blade_at_rest(bencher: divan::Bencher) {
    steps(bencher, false);
}

#[divan::bench(sample_count = 200, sample_size = 1)]
fn blade_turning(bencher: divan::Bencher) {
    steps(bencher, true);
}
