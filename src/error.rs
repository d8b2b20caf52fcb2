//! The one error type of facefit. Every message names the offending file, point or value, so
//! that a command can print it as one line and exit.

use std::path::PathBuf;

/// Everything that can go wrong in facefit.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
    /// A JSON file could not be parsed.
    #[error("{path}: not valid JSON: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's message, with line and column.
        message: String,
    },
    /// A file parsed but says something facefit refuses (wrong format, bad value, ...).
    #[error("{path}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming the point or field.
        message: String,
    },
    /// An image could not be decoded or is unusable.
    #[error("{path}: {message}")]
    Image {
        /// The image file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// The landmarks do not allow a fit (too few points, contradictory views, ...).
    #[error("cannot fit: {0}")]
    Fit(String),
    /// A setting given on the command line or in a config is out of range.
    #[error("bad setting: {0}")]
    Setting(String),
    /// A photo shows no face the detector can find.
    #[error("no face found in {}", .0.display())]
    NoFace(PathBuf),
    /// One of the two photos shows no face; the other view's points were written.
    #[error("no face found in {}; the other photo's points were written to {}", .photo.display(), .written.display())]
    NoFaceInOne {
        /// The photo without a face.
        photo: PathBuf,
        /// The landmark file holding the other view's points.
        written: PathBuf,
    },
    /// OpenCV refused to blur a plane.
    #[error("OpenCV could not blur a {width}x{height} plane by sigma {sigma}: {message}")]
    Blur {
        /// The plane's width, pixels.
        width: usize,
        /// The plane's height, pixels.
        height: usize,
        /// The blur's standard deviation, pixels.
        sigma: f64,
        /// What OpenCV said.
        message: String,
    },
    /// An OpenCV call failed.
    #[error("OpenCV: {0}")]
    OpenCv(String),
}

impl From<opencv::Error> for Error {
    fn from(e: opencv::Error) -> Self {
        Error::OpenCv(e.to_string())
    }
}

impl Error {
    /// An [`Error::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    /// An [`Error::Invalid`] for `path`.
    pub fn invalid(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Error::Invalid {
            path: path.into(),
            message: message.into(),
        }
    }
}

/// facefit's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
