//! `DIR/run.json`: which scene a run directory holds, when the run started and how it ended
//! (running, complete, interrupted, failed), so that a second run never mixes its files with
//! another run's and a reader knows whether the frames are all there.

use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use super::atomic::write_json;

/// How far a run got.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    Running,
    Complete,
    /// Stopped by SIGINT or SIGTERM after its last frame was written.
    Interrupted,
    /// Stopped by an error (instability, a full disk); the frames written so far are complete.
    Failed,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunRecord {
    pub polywall: String,
    /// The scene file, as given.
    pub scene: PathBuf,
    /// Start of the run (or of its last resume), seconds since 1970 (UTC).
    pub started: u64,
    pub status: RunStatus,
    /// Why a failed run failed.
    pub message: Option<String>,
    /// The last frame written completely.
    pub last_frame: usize,
    /// The frame of the last checkpoint, if any.
    pub checkpoint_frame: Option<usize>,
}

/// Entries a run writes into its directory; `--overwrite` removes exactly these.
const OUTPUTS: [&str; 8] = [
    "run.json",
    "summary.json",
    "walls.json",
    "checkpoint.bin",
    "frames",
    "walls",
    "surface",
    "render",
];

impl RunRecord {
    pub fn new(scene: &Path) -> RunRecord {
        RunRecord {
            polywall: env!("CARGO_PKG_VERSION").into(),
            scene: scene.to_path_buf(),
            started: SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map_or(0, |d| d.as_secs()),
            status: RunStatus::Running,
            message: None,
            last_frame: 0,
            checkpoint_frame: None,
        }
    }

    pub fn read(dir: &Path) -> Result<RunRecord> {
        let path = dir.join("run.json");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        serde_json::from_str(&text).with_context(|| format!("{}: not a run record", path.display()))
    }

    pub fn write(&self, dir: &Path) -> Result<()> {
        write_json(&dir.join("run.json"), self)
    }
}

/// Whether `dir` holds a run's output (any of the entries a run writes).
fn holds_output(dir: &Path) -> bool {
    OUTPUTS.iter().any(|e| dir.join(e).exists())
        || std::fs::read_dir(dir).is_ok_and(|entries| {
            entries
                .filter_map(|e| e.ok())
                .any(|e| e.file_name().to_string_lossy().ends_with(".pvd"))
        })
}

/// Makes `dir` ready for a new run: refuses one that holds another run's output unless
/// `overwrite`, which removes that output (and nothing else).
pub fn prepare_output_dir(dir: &Path, overwrite: bool) -> Result<()> {
    if holds_output(dir) {
        if !overwrite {
            let status = RunRecord::read(dir).map_or_else(
                |_| "of unknown status".to_string(),
                |r| format!("{:?}", r.status).to_lowercase(),
            );
            bail!(
                "{} holds another run's output ({status}); pass --overwrite to replace it, \
                 --resume to continue it, or choose another --out",
                dir.display()
            );
        }
        clear_output(dir)?;
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))
}

fn clear_output(dir: &Path) -> Result<()> {
    let remove = |path: &Path| -> Result<()> {
        let result = if path.is_dir() {
            std::fs::remove_dir_all(path)
        } else {
            std::fs::remove_file(path)
        };
        result.with_context(|| format!("cannot remove {}", path.display()))
    };
    for e in OUTPUTS {
        let path = dir.join(e);
        if path.exists() {
            remove(&path)?;
        }
    }
    for entry in std::fs::read_dir(dir).with_context(|| format!("cannot read {}", dir.display()))? {
        let path = entry?.path();
        if path.extension().is_some_and(|x| x == "pvd") {
            remove(&path)?;
        }
    }
    Ok(())
}
