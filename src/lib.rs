//! facefit: two photos of a person, front and side, to an animation-ready 3D face.
//!
//! The method is Zhang, Huang and Chua's "A Method for Animating a Customized Face": a
//! generic face with Waters' linear muscles is scaled, the two photos' projections are
//! recovered, feature points are lifted to 3D, and every other vertex and every muscle end is
//! refitted by Levenberg-Marquardt on the paper's vector displacement. The same muscle
//! contractions then give the same expressions on the new face.
//!
//! Modules follow the pipeline: [`landmarks`] (the 22-point scheme and the user-correctable
//! landmark file), [`model`] (the face model and the generic one), [`muscle`] and
//! [`expression`] (animation), [`fit`] (the shared fitter), [`texture`], [`render`] (the
//! software renderer) and [`export`] (model.json, glTF, OBJ).

pub mod batch;
pub mod cli;
pub mod detect;
pub mod error;
pub mod eval;
pub mod export;
pub mod expression;
pub mod fit;
pub mod geometry;
pub mod io;
pub mod landmarks;
pub mod model;
pub mod muscle;
pub mod photo;
pub mod pipeline;
pub mod render;
pub mod review;
pub mod sample;
pub mod subject;
pub mod synth;
pub mod texture;

pub use error::{Error, Result};
