//! Writing a study's and a sweep's results into a folder: the markdown
//! reports, the JSON and the SVG plots (the one place that calls both
//! [`crate::report`] and [`crate::plot`]).

use std::path::{Path, PathBuf};

use crate::error::{Result, StudyError};
use crate::report::StudyResults;
use crate::sweep::SweepResults;

impl StudyResults {
    /// Writes `report.md`, `results.json`, `simulation.json` (simulated
    /// trials) and the SVG plots into `dir` (created if needed); returns the
    /// paths written.
    ///
    /// # Errors
    /// [`StudyError::Io`], [`StudyError::Plot`].
    pub fn write_all(&self, dir: impl AsRef<Path>) -> Result<Vec<PathBuf>> {
        let dir = dir.as_ref();
        let io = |p: &Path, e: std::io::Error| StudyError::Io {
            path: p.display().to_string(),
            message: e.to_string(),
        };
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        let mut written = crate::plot::write_plots(self, dir)?;
        let names: Vec<String> = written
            .iter()
            .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
            .collect();
        let mut write = |name: &str, text: String| -> Result<()> {
            let p = dir.join(name);
            std::fs::write(&p, text).map_err(|e| io(&p, e))?;
            written.push(p);
            Ok(())
        };
        write("report.md", self.report_markdown(&names))?;
        write("results.json", self.to_json()?)?;
        if let Some(sim) = &self.simulation {
            let text = serde_json::to_string_pretty(sim).map_err(|e| StudyError::Json {
                line: 0,
                column: 0,
                message: e.to_string(),
            })?;
            write("simulation.json", text)?;
        }
        Ok(written)
    }
}

impl SweepResults {
    /// Writes `sweep.md`, `sweep.json` and `sweep.svg` (the heat map) into
    /// `dir` (created if missing); returns the paths.
    ///
    /// # Errors
    /// [`StudyError::Io`], [`StudyError::Plot`].
    pub fn write_all(&self, dir: &Path) -> Result<Vec<PathBuf>> {
        let io = |p: &Path, e: std::io::Error| StudyError::Io {
            path: p.display().to_string(),
            message: e.to_string(),
        };
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        let md = dir.join("sweep.md");
        std::fs::write(&md, self.markdown()).map_err(|e| io(&md, e))?;
        let json = dir.join("sweep.json");
        let text = serde_json::to_string_pretty(self).map_err(|e| StudyError::Io {
            path: json.display().to_string(),
            message: e.to_string(),
        })?;
        std::fs::write(&json, text).map_err(|e| io(&json, e))?;
        let svg = dir.join("sweep.svg");
        crate::plot::write_sweep_heatmap(self, &svg)?;
        Ok(vec![md, json, svg])
    }
}
