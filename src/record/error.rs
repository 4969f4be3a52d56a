//! Errors of recording and replay.

use std::path::PathBuf;

/// Everything that can go wrong writing or reading a recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// A file could not be created, written, renamed or read.
    /// (`error` is shown in the message, so it is not also the error's `source`: printed with
    /// its chain, the reason appeared twice.)
    #[error("{}: {error}", path.display())]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    /// The Foxglove SDK's MCAP writer failed.
    #[error("MCAP writer: {0}")]
    Writer(#[from] foxglove::FoxgloveError),
    /// The file does not start like an MCAP file.
    #[error("{}: not an MCAP recording ({reason})", path.display())]
    NotMcap { path: PathBuf, reason: String },
    /// A simulation time that is negative, not finite or absurdly large.
    #[error("invalid simulation time {0} s (must be finite, 0 ≤ t ≤ 1e9)")]
    BadTime(f64),
    /// A message on a topic earlier than the previous one on that topic.
    #[error("{topic}: log time went back from {last_s} s to {time_s} s")]
    TimeWentBack {
        topic: &'static str,
        last_s: f64,
        time_s: f64,
    },
    /// Inconsistent input (e.g. joint arrays of different lengths).
    #[error("bad recording input: {0}")]
    Input(String),
    /// The interrupt flag was raised (Ctrl-C); the partial recording is kept.
    #[error("interrupted; partial recording kept at {}", partial.display())]
    Interrupted { partial: PathBuf },
    /// A JSON message could not be encoded.
    #[error("JSON encoding: {0}")]
    Json(#[from] serde_json::Error),
}
