//! ParaView collection files (`.pvd`): one `<DataSet timestep=.. file=..>` per written frame,
//! so ParaView plays a `.vtu` series against simulated time (frames need not be evenly spaced).
//! A run writes one collection for the particles and one for each other series (posed walls,
//! surfaces).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

/// A `.pvd` collection being filled frame by frame. [`PvdCollection::push`] rewrites the file
/// each time (it is small), so a run that stops early still leaves a readable collection.
#[derive(Clone, Debug)]
pub struct PvdCollection {
    path: PathBuf,
    entries: Vec<(f64, String)>,
}

impl PvdCollection {
    /// A collection at `path` that already lists `entries` (a resumed run's), written now.
    pub fn resume(path: impl Into<PathBuf>, entries: Vec<(f64, String)>) -> Result<Self> {
        let pvd = Self {
            path: path.into(),
            entries,
        };
        pvd.write()?;
        Ok(pvd)
    }

    /// A collection to be written at `path`; file names pushed later are relative to its folder.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Self {
            path: path.into(),
            entries: Vec::new(),
        }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    /// Adds (time, file) and rewrites the collection. `file` is relative to the `.pvd`'s folder,
    /// written with '/' separators.
    pub fn push(&mut self, time: f64, file: &str) -> Result<()> {
        self.entries.push((time, file.replace('\\', "/")));
        self.write()
    }

    /// Writes the collection as it stands.
    pub fn write(&self) -> Result<()> {
        write_pvd(&self.path, &self.entries)
    }
}

/// Writes a `.pvd` listing `(time, file)` pairs in the order given.
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> Result<()> {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (time, file) in entries {
        // `{:?}` of an f64 is the shortest text that reads back to the same value
        writeln!(
            s,
            "    <DataSet timestep=\"{time:?}\" group=\"\" part=\"0\" file=\"{}\"/>",
            xml_escape(file)
        )
        .expect("writing to a String");
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    std::fs::write(path, s).with_context(|| format!("cannot write {}", path.display()))
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_every_frame_with_its_time() {
        let path = std::env::temp_dir().join(format!("polywall_pvd_{}.pvd", std::process::id()));
        let mut c = PvdCollection::new(&path);
        c.push(0.0, "frames/frame_00000.vtu").unwrap();
        c.push(1.0 / 60.0, "frames/frame_00001.vtu").unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::remove_file(&path).ok();
        assert!(text.contains("timestep=\"0.0\""));
        assert!(text.contains(&format!("timestep=\"{:?}\"", 1.0 / 60.0)));
        assert!(text.contains("file=\"frames/frame_00001.vtu\""));
        assert_eq!(text.matches("<DataSet").count(), 2);
    }
}
