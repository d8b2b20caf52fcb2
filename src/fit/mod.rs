//! The shared fitter (placeholder, being written).

pub mod displacement;
pub mod projection;
pub mod warp;
