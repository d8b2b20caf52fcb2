//! The regressor's file: one line of JSON that names the points and the canonical frame the
//! maps were learnt in, then the stages' maps as little-endian f32. The header is checked
//! against the code's layout, so a model and a descriptor that disagree are refused rather
//! than silently misread.

use super::features::{BINS, CELLS, PATCH};
use super::{canonical_layout, stage_len, Regressor, POINTS};
use serde::{Deserialize, Serialize};

/// The file as the error messages name it.
pub const NAME: &str = "templates/detect/regressor.bin";
/// The header's format tag.
const FORMAT: &str = "facefit-front-regressor";
/// The header's version.
const VERSION: u32 = 1;

#[derive(Serialize, Deserialize, PartialEq, Debug)]
struct Header {
    format: String,
    version: u32,
    points: Vec<String>,
    canvas: (usize, usize),
    eyes: [(f64, f64); 2],
    patch: i64,
    cells: i64,
    bins: usize,
    stages: usize,
    mean: Vec<(f64, f64)>,
    /// How the model was made, for a reader of the file.
    trained_on: String,
}

fn header_for(model: &Regressor, trained_on: &str) -> Header {
    let (canvas, eyes) = canonical_layout();
    Header {
        format: FORMAT.into(),
        version: VERSION,
        points: POINTS.iter().map(|p| p.to_string()).collect(),
        canvas,
        eyes,
        patch: PATCH,
        cells: CELLS,
        bins: BINS,
        stages: model.stages.len(),
        mean: model.mean.clone(),
        trained_on: trained_on.into(),
    }
}

/// The model as file bytes; `trained_on` says what it was learnt from.
pub fn to_bytes(model: &Regressor, trained_on: &str) -> Vec<u8> {
    let header = header_for(model, trained_on);
    // A struct of strings and numbers always serialises.
    let mut out = serde_json::to_vec(&header).unwrap_or_default();
    out.push(b'\n');
    for v in model.stages.iter().flatten() {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// A model read from file bytes.
///
/// # Errors
/// What is wrong, when the header is missing, malformed or describes another layout, or
/// the maps are cut short.
pub fn parse(bytes: &[u8]) -> std::result::Result<Regressor, String> {
    let bad = |m: String| m;
    let cut = bytes
        .iter()
        .position(|&b| b == b'\n')
        .ok_or_else(|| bad("no header line".into()))?;
    let header: Header =
        serde_json::from_slice(&bytes[..cut]).map_err(|e| bad(format!("header: {e}")))?;
    let mut expected = header_for(
        &Regressor {
            mean: header.mean.clone(),
            stages: vec![Vec::new(); header.stages],
        },
        &header.trained_on,
    );
    expected.version = header.version;
    if header != expected || header.format != FORMAT || header.version != VERSION {
        return Err(bad(format!(
            "made for another layout ({} v{}, {} points, patch {}, {} cells, {} bins); this build expects {FORMAT} v{VERSION}, {} points, patch {PATCH}, {CELLS} cells, {BINS} bins",
            header.format, header.version, header.points.len(), header.patch, header.cells, header.bins, POINTS.len()
        )));
    }
    let data = &bytes[cut + 1..];
    let want = header.stages * stage_len() * 4;
    if data.len() != want {
        return Err(bad(format!(
            "{} bytes of maps, {want} expected for {} stages",
            data.len(),
            header.stages
        )));
    }
    let values: Vec<f32> = data
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    Ok(Regressor {
        mean: header.mean,
        stages: values
            .chunks_exact(stage_len())
            .map(<[f32]>::to_vec)
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> Regressor {
        Regressor {
            mean: (0..POINTS.len())
                .map(|i| (i as f64, 2.0 * i as f64))
                .collect(),
            stages: vec![(0..stage_len()).map(|i| (i % 7) as f32 - 3.0).collect()],
        }
    }

    #[test]
    fn a_model_reads_back_as_written() {
        let m = tiny();
        assert_eq!(parse(&to_bytes(&m, "test")).unwrap(), m);
    }

    #[test]
    fn a_cut_file_is_refused_with_its_size() {
        let bytes = to_bytes(&tiny(), "test");
        let e = parse(&bytes[..bytes.len() - 4]).unwrap_err();
        assert!(e.contains("bytes of maps") && e.contains("expected"), "{e}");
    }

    #[test]
    fn a_header_for_another_layout_is_refused() {
        let bytes = to_bytes(&tiny(), "test");
        let text = String::from_utf8_lossy(&bytes).replace("\"patch\":24", "\"patch\":32");
        let e = parse(text.as_bytes()).unwrap_err();
        assert!(e.contains("another layout"), "{e}");
    }

    #[test]
    fn the_bundled_model_loads() {
        let m = Regressor::bundled().unwrap();
        assert_eq!(m.mean.len(), POINTS.len());
        assert!(!m.stages.is_empty());
    }
}
