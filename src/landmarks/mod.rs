//! Landmarks: the facefit-22 scheme and the user-correctable landmark file.

pub mod file;
mod lenient;
pub mod scheme;
