//! Animation (`docs/method.md` step 8): Waters' linear muscles as SimpleFace 2.0 codes them
//! ([`muscle`]) deform a fitted face, and named expressions and timed sequences of
//! contractions ([`expression`]) drive them. A [`pose`] adds the jaw, the lips' parting and
//! the eyelids to the contractions, for speech, and [`posed`] turns a pose into a face: the
//! facemask with its jaw ([`mouth`]) and lids ([`eyelids`]) moved in the face's own frame
//! ([`frame`]), and the inside of the mouth ([`interior`]); [`speech`] reads timed speech
//! tracks and turns them into poses. The customized model keeps the generic model's
//! muscles, so the same contractions give the same expression on every face.

pub mod expression;
pub mod eyelids;
pub mod frame;
pub mod interior;
pub mod mouth;
pub mod muscle;
pub mod pose;
pub mod posed;
pub mod speech;

pub use posed::{deform_pose, PosedFace};
