//! Texture atlas from both photos (placeholder).
