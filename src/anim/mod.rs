//! Animation (`docs/method.md` step 8): Waters' linear muscles as SimpleFace 2.0 codes them
//! ([`muscle`]) deform a fitted face, and named expressions and timed sequences of
//! contractions ([`expression`]) drive them. The customized model keeps the generic model's
//! muscles, so the same contractions give the same expression on every face.

pub mod expression;
pub mod muscle;
