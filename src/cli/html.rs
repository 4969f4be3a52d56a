//! The HTML report pages the commands write: one per recording (`replay --html`,
//! `verify --html`, a failing suite case under `--html-dir`) and the suite's `index.html`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::report::CaseRecord;
use super::write_atomic;
use trussclimb::report::{IndexRow, index_page, report_html};

/// Writes the report page of `recording` to `out` (atomically).
pub fn write_page(recording: &Path, out: &Path) -> Result<()> {
    let html = report_html(recording)
        .with_context(|| format!("cannot make the report page of {}", recording.display()))?;
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the folder {}", dir.display()))?;
    }
    write_atomic(out, html.as_bytes())
}

/// `target` as a link from a page in `dir`: relative below `dir`, else absolute.
fn link(dir: &Path, target: &Path) -> String {
    match target.strip_prefix(dir) {
        Ok(rel) => rel.to_string_lossy().replace('\\', "/"),
        Err(_) => std::path::absolute(target)
            .unwrap_or_else(|_| target.to_path_buf())
            .to_string_lossy()
            .into(),
    }
}

/// Writes `dir/index.html`: every case with its verdict, reasons and links to its page
/// (`page_of(id)`, where it exists) and its recording.
pub fn write_index(
    dir: &Path,
    records: &[CaseRecord],
    page_of: impl Fn(&str) -> PathBuf,
) -> Result<PathBuf> {
    let rows: Vec<IndexRow> = records
        .iter()
        .map(|r| {
            let page = page_of(&r.id);
            let recording = r
                .verdict
                .get("recording")
                .and_then(|v| v.as_str())
                .map(|p| link(dir, Path::new(p)));
            IndexRow {
                id: r.id.clone(),
                exit_code: r.exit_code,
                reasons: r.reasons.clone(),
                wall_time_s: r.wall_time_s,
                page: page.is_file().then(|| link(dir, &page)),
                recording,
            }
        })
        .collect();
    let out = dir.join("index.html");
    write_atomic(&out, index_page(&rows).as_bytes())?;
    Ok(out)
}
