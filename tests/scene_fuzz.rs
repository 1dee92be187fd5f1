//! Property test of the scene half of issue 16: the shipped example scenes, mutated (a line
//! dropped, a value replaced by NaN, a negative, huge, tiny or zero number, a string, an array
//! or a boolean, an unknown key added, the text truncated), go through `Scene::from_toml`,
//! `validate` and, where the size estimate is small, `Simulation::from_scene`: never a panic,
//! and every rejection is one line.

use std::path::PathBuf;

use polywall::scene::Scene;
use polywall::world::Simulation;
use proptest::prelude::*;

fn examples() -> Vec<(PathBuf, String)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples");
    let mut out: Vec<(PathBuf, String)> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| {
            let d = e.unwrap().path();
            let text = std::fs::read_to_string(d.join("scene.toml")).ok()?;
            Some((d, text))
        })
        .collect();
    out.sort();
    assert!(
        out.len() >= 5,
        "example scenes not found in {}",
        dir.display()
    );
    out
}

const VALUES: &[&str] = &[
    "nan",
    "-nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "0.0",
    "1e300",
    "-1e300",
    "1e-300",
    "1e-9",
    "1e9",
    "\"text\"",
    "\"auto\"",
    "[1, 2]",
    "[nan, 0, 0]",
    "[1e300, 1e300, 1e300]",
    "true",
    "{}",
    "18446744073709551616",
];

const UNKNOWN: &[&str] = &[
    "bogus_key = 1",
    "[bogus]",
    "[[bogus]]",
    "x = = 1",
    "particle_radus = 0.01",
];

#[derive(Clone, Debug)]
enum Mutation {
    DropLine(usize),
    ReplaceValue(usize, usize),
    InsertUnknown(usize, usize),
    Truncate(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::DropLine),
        (any::<usize>(), 0..VALUES.len()).prop_map(|(l, v)| Mutation::ReplaceValue(l, v)),
        (any::<usize>(), 0..UNKNOWN.len()).prop_map(|(l, u)| Mutation::InsertUnknown(l, u)),
        any::<usize>().prop_map(Mutation::Truncate),
    ]
}

fn apply(text: &str, m: &Mutation) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    if lines.is_empty() {
        return String::new();
    }
    match *m {
        Mutation::DropLine(l) => {
            lines.remove(l % lines.len());
        }
        Mutation::ReplaceValue(l, v) => {
            // the l-th `key = value` line (comments and headers skipped)
            let keyed: Vec<usize> = (0..lines.len())
                .filter(|&i| lines[i].contains('=') && !lines[i].trim_start().starts_with('#'))
                .collect();
            if !keyed.is_empty() {
                let i = keyed[l % keyed.len()];
                let key = lines[i].split('=').next().unwrap().to_string();
                lines[i] = format!("{key}= {}", VALUES[v]);
            }
        }
        Mutation::InsertUnknown(l, u) => lines.insert(l % (lines.len() + 1), UNKNOWN[u].into()),
        Mutation::Truncate(at) => {
            let mut cut = at % (text.len() + 1);
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            return text[..cut].to_string();
        }
    }
    lines.join("\n") + "\n"
}

fn one_line(stage: &str, e: &str, text: &str) {
    assert!(
        !e.contains('\n') && !e.trim().is_empty(),
        "{stage} error is not one line: {e:?}\nscene:\n{text}"
    );
}

/// Small enough to build in a test: a few thousand particles and voxels.
const BUILD_PARTICLES: f64 = 5e3;
const BUILD_VOXELS: f64 = 5e4;

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn mutated_example_scenes_never_panic_and_fail_in_one_line(
        which in any::<usize>(),
        mutations in prop::collection::vec(mutation(), 1..4),
    ) {
        let examples = examples();
        let (dir, original) = &examples[which % examples.len()];
        let text = mutations.iter().fold(original.clone(), |t, m| apply(&t, m));
        let mut scene = match Scene::from_toml(&text) {
            Ok(s) => s,
            Err(e) => {
                one_line("parse", &e, &text);
                return Ok(());
            }
        };
        scene.base_dir = dir.clone();
        if let Err(e) = scene.validate() {
            one_line("validate", &e, &text);
            return Ok(());
        }
        let estimate = match Simulation::estimate_size(&scene, scene.simulation.duration) {
            Ok(est) => est,
            Err(e) => {
                one_line("estimate", &format!("{e:#}"), &text);
                return Ok(());
            }
        };
        let small = estimate.particles() <= BUILD_PARTICLES
            && estimate.wall_voxels.iter().all(|&v| v <= BUILD_VOXELS);
        // big scenes: the size check alone, which must refuse or pass quickly
        let built = if small {
            Simulation::from_scene(&scene).map(|_| ())
        } else {
            Simulation::check_size(&scene, scene.simulation.duration)
        };
        if let Err(e) = built {
            one_line("set-up", &format!("{e:#}"), &text);
        }
    }
}

#[test]
fn every_example_scene_passes_the_set_up_checks() {
    for (dir, text) in examples() {
        let mut scene = Scene::from_toml(&text).unwrap();
        scene.base_dir = dir.clone();
        scene.validate().unwrap();
        Simulation::check_size(&scene, scene.simulation.duration)
            .unwrap_or_else(|e| panic!("{}: {e:#}", dir.display()));
    }
}
