//! [`CaptureError`]: why a capture could not be read or written, with the
//! file and the place in it.
use thiserror::Error;

/// Why a capture could not be read or written.
#[derive(Debug, Error)]
pub enum CaptureError {
    /// The file could not be opened, read or written.
    #[error("{file}: {source}")]
    Io {
        /// File.
        file: String,
        /// What the OS said.
        source: std::io::Error,
    },
    /// No capture under that name.
    #[error("{0}: no such capture (tried .mcap, .accel.csv)")]
    NotFound(String),
    /// A named file (with an extension) that does not exist.
    #[error("no such file: {0}")]
    NoSuchFile(String),
    /// A file that exists but is neither an MCAP file nor a CSV pair.
    #[error("{0}: file exists but is not a capture (expected .mcap, NAME.accel.csv or a stem)")]
    NotACaptureFile(String),
    /// A CSV row or header line that does not follow the format.
    #[error("{file}: line {line}: {detail}")]
    Malformed {
        /// File.
        file: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        detail: String,
    },
    /// Logger time does not increase from one sample to the next.
    #[error("{file}: {position}: time goes backwards from t_s={prev_s} to t_s={t_s}")]
    TimeBackwards {
        /// File.
        file: String,
        /// `line N` or `byte N`.
        position: String,
        /// Previous stamp, s.
        prev_s: f64,
        /// This stamp, s.
        t_s: f64,
    },
    /// A required metadata key is missing or unreadable.
    #[error("{file}: metadata: {detail}")]
    Metadata {
        /// File.
        file: String,
        /// Which key and why.
        detail: String,
    },
    /// An MCAP file that is not a crossride capture.
    #[error(
        "{file}: not a crossride capture: it has topics [{}], lacks [{}]{}",
        has.join(", "),
        lacks.join(", "),
        note
    )]
    NotACapture {
        /// File.
        file: String,
        /// Topics found (with their schema names).
        has: Vec<String>,
        /// Topics or records a capture needs that are missing.
        lacks: Vec<String>,
        /// Extra context (e.g. where the file was cut), starting with `; `.
        note: String,
    },
    /// An MCAP file whose structure cannot be read at all.
    #[error("{file}: byte {offset}: {detail}")]
    BadMcap {
        /// File.
        file: String,
        /// Byte offset.
        offset: u64,
        /// What is wrong.
        detail: String,
    },
    /// A capture that cannot be written in the requested format.
    #[error("{file}: cannot write: {detail}")]
    Unwritable {
        /// File.
        file: String,
        /// Why.
        detail: String,
    },
}

/// Result of capture operations.
pub type CaptureResult<T> = Result<T, CaptureError>;

impl CaptureError {
    pub(crate) fn io(file: impl Into<String>, source: std::io::Error) -> Self {
        CaptureError::Io {
            file: file.into(),
            source,
        }
    }

    pub(crate) fn malformed(file: &str, line: usize, detail: impl Into<String>) -> Self {
        CaptureError::Malformed {
            file: file.to_string(),
            line,
            detail: detail.into(),
        }
    }
}
