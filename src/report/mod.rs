//! A verification run's report as one self-contained HTML page (`trussclimb replay --html`,
//! `verify --html`, the suite's `--html-dir`): the verdict and steps, a 3D replay of the
//! truss and the robot driven by the recorded `/tf`, the planned path and the contacts, and
//! plots of clearance, joint positions and tracking error against time. Everything comes
//! from the recording ([`crate::record::read_recording`]); docs/report.md describes the page.

mod clearance;
mod data;
mod decode;
mod index;
mod page;
mod series;

use std::path::Path;

pub use data::{Path3, ReportData, StepSpan, report_data};
pub use decode::{Body, Solid};
pub use index::{IndexRow, index_page};
pub use page::html_page;
pub use series::{
    CONTACT_RUN_GAP_S, ContactRun, MAX_CONTACT_RUNS, MAX_PLOT_POINTS, MAX_REPLAY_SAMPLES,
    REPLAY_RATE_HZ, Replay, Series, stride,
};

use crate::record::RecordError;

/// The report page of the recording at `path` (also of a cut one, as far as it goes).
pub fn report_html(path: &Path) -> Result<String, RecordError> {
    Ok(html_page(&report_data(path)?))
}
