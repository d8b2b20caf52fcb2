//! The shared fitter (placeholder).
