//! model.json, glTF and OBJ export (placeholder).
