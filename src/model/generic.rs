//! The generic face model (placeholder: authored by the generic-model work).
