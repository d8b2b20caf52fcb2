//! The shipped generic model: `data/generic_model.json`, compiled in, and the exact text
//! the generator writes it as.

use crate::error::{Error, Result};
use crate::model::FaceModel;
use std::path::Path;

/// The shipped generic model, compiled in.
pub const BUNDLED_GENERIC_JSON: &str = include_str!("../../../data/generic_model.json");
/// The name under which errors about the bundled model are reported.
pub const BUNDLED_GENERIC_PATH: &str = "data/generic_model.json";

/// The generic model as `model.json` text: pretty JSON with a trailing newline, exactly
/// the bytes of the shipped `data/generic_model.json`.
///
/// # Errors
/// [`Error::Invalid`] if serialisation fails (it cannot for a finite model).
pub fn generic_model_json(model: &FaceModel) -> Result<String> {
    let mut s = serde_json::to_string_pretty(model)
        .map_err(|e| Error::invalid(BUNDLED_GENERIC_PATH, format!("cannot serialise: {e}")))?;
    s.push('\n');
    Ok(s)
}

/// The shipped generic model, parsed from the compiled-in `data/generic_model.json` and
/// validated.
///
/// # Errors
/// [`Error::Json`] if the bundled text does not parse, [`Error::Invalid`] if it fails
/// [`FaceModel::validate`]; both name `data/generic_model.json`.
pub fn bundled_generic() -> Result<FaceModel> {
    let path = Path::new(BUNDLED_GENERIC_PATH);
    let model: FaceModel = serde_json::from_str(BUNDLED_GENERIC_JSON).map_err(|e| Error::Json {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    model.validate(path)?;
    Ok(model)
}
