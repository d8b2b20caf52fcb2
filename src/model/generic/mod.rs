//! facefit's generic face: a facemask in the spirit of Waters' SimpleFace (forehead to chin,
//! back to in front of the ears, no back of the head), built here from anthropometric
//! proportions rather than copied, with two eye openings, eyeball spheres, 35 landmark
//! vertices and SimpleFace's 18 muscles placed on the same anatomy.
//!
//! Construction, deterministic from the constants in [`anatomy`]:
//! 1. A parameter domain `(s, y)`, `s` the arc length round a mid-face cross-section at
//!    the angle `phi` of [`anatomy::Anatomy::point`], covering the subject's left half (s >= 0): the outline is
//!    the hairline on top, the mask's back edge in front of the ear, and the jaw line below.
//! 2. Points in it: the midline, the outline, the lid margins (with two rings around each
//!    eye), the vermilion borders and the lip line, the alar crease, the landmarks, and a
//!    jittered hexagonal grid, finer over eyes, nose and mouth.
//! 3. A Delaunay triangulation ([`delaunay`]) of those points together with their mirror
//!    images and a ring of ghost points outside the outline. Kept points stay clear of the
//!    midline, the outline and the lid margins by more than half the spacing along them, so
//!    those lines come out as chains of mesh edges; triangles that touch a mirror or ghost
//!    point, or lie inside the eye opening, are dropped.
//! 4. Every point is lifted to 3D by the analytic surface; the half is mirrored to the
//!    right (midline vertices shared), so the model is exactly symmetric.
//! 5. The rig (`rigging.rs`): the lips are split along the lip line (twins appended after
//!    every other vertex), and the jaw, lip and lid weights are filled in.
//!
//! The pupils are not on the mask: each `*.pupil` landmark is an isolated vertex (in no
//! triangle) at its eyeball's front pole, where the pupil projects with the eyes looking
//! straight ahead. The fitter moves it like any other feature vertex, and the eyeball's
//! centre follows it.
//!
//! The shipped `data/generic_model.json` is exactly this generator's output (a test checks
//! it byte for byte; `REGENERATE=1 cargo test --lib model::generic` rewrites it).

pub mod anatomy;
mod assembly;
mod bundled;
pub mod delaunay;
mod domain;
mod half_mesh;
pub mod muscles;
mod rigging;

/// The mesh generator's tunables.
#[derive(Clone, Debug, PartialEq)]
pub struct GenericConfig {
    /// Grid spacing over forehead, cheeks, jaw and sides, mm (default 9.0: with the finer
    /// areas this gives about 740 vertices per half face).
    pub coarse_spacing: f64,
    /// Grid spacing over the eyes, nose, mouth and chin, mm (default 3.8: several rows
    /// across each lip and across the nose's side wall).
    pub fine_spacing: f64,
    /// Spacing of the points along the midline, mm (default 3.0; all other points keep more
    /// than half of the largest midline gap away from it).
    pub midline_spacing: f64,
    /// Spacing of the points along the lid margins, mm (default 1.8: 18 per lid).
    pub lid_spacing: f64,
    /// Spacing of the points along the lip curves, mm (default 2.4).
    pub lip_spacing: f64,
}

impl Default for GenericConfig {
    fn default() -> Self {
        GenericConfig {
            coarse_spacing: 9.0,
            fine_spacing: 3.8,
            midline_spacing: 3.0,
            lid_spacing: 1.8,
            lip_spacing: 2.4,
        }
    }
}

pub use assembly::{generic_model, generic_model_with};
pub use bundled::{
    bundled_generic, generic_model_json, BUNDLED_GENERIC_JSON, BUNDLED_GENERIC_PATH,
};

#[cfg(test)]
mod tests;
