//! facefit: two photos of a person, front and side, to an animation-ready 3D face.
//!
//! The method is Zhang, Huang and Chua's "A Method for Animating a Customized Face"
//! (`docs/method.md`): a generic face with Waters' linear muscles is scaled, the two photos'
//! projections are recovered, feature points are lifted to 3D, and every other vertex and
//! every muscle end is refitted; the same muscle contractions then give the same
//! expressions on the new face.
//!
//! The modules in pipeline order:
//! - Foundations: [`error`] (the one error enum), [`geometry`] (pixel and model space as
//!   newtypes), [`numeric`] (shared interpolation and medians), [`photo`] (reading photos),
//!   [`io`] (atomic writes).
//! - [`landmarks`]: the facefit-22 scheme (`docs/landmarks.md`) and the operator-correctable
//!   landmark file.
//! - [`model`]: the face model, and the generic face with its muscles (`model::generic`).
//! - [`detect`]: automatic landmarks, the front photo's in `detect::front`, the side
//!   silhouette's in `detect::side`, the cross-check of the two in `detect::agree`.
//! - [`fit`]: the paper's steps 1 to 7: scaling, projection recovery (`fit::projection`),
//!   feature points in 3D (`fit::lift`), every vertex and muscle end (`fit::warp`,
//!   `fit::displacement`), the eyes, the texture from both photos (`fit::texture`).
//! - [`anim`]: step 8, Waters' muscles deforming the fitted face, expressions and sequences.
//! - [`render`]: the software renderer behind previews, animations and synthetic photos.
//! - [`export`]: model.json, glTF 2.0 and OBJ.
//! - [`pipeline`]: one subject from its landmark file to its output folder.
//! - [`batch`]: whole photo sets, in parallel and resumable; [`review`]: the operator's
//!   review page.
//! - [`synth`]: synthetic photo pairs with exact truth; [`eval`]: accuracy against a truth;
//!   [`sample`]: the bundled sample and known test subjects.
//! - [`cli`]: the `facefit` commands, parsed into validated settings before any work.

pub mod budget;
pub mod error;
pub mod geometry;
pub mod io;
pub mod numeric;
pub mod photo;

pub mod landmarks;
pub mod model;

pub mod detect;
pub mod fit;

pub mod anim;
pub mod export;
pub mod render;

pub mod batch;
pub mod pipeline;
pub mod review;

pub mod eval;
pub mod sample;
pub mod synth;

pub mod cli;

pub use error::{Error, Result};
