//! Software renderer (placeholder).
