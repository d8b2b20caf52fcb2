//! The landmarks.json layer (placeholder).
