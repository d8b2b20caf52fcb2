//! Remakes the detector's templates (`templates/detect/`) by the documented process in
//! [`process`]: renders the synthetic subjects, averages the
//! normalised patches around their truth landmarks and writes the PNGs and
//! `templates.json`.
//!
//! `cargo run --release --example make_templates [-- DIR]` (DIR defaults to the crate's
//! `templates/detect`). Rebuild afterwards: the templates are embedded in the binary.

mod process;

use facefit::anim::expression::ExpressionSet;
use facefit::model::generic::bundled_generic;
use process::{make_templates, shipped_dir, write_templates, MakeConfig};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args_os()
        .nth(1)
        .map_or_else(shipped_dir, PathBuf::from);
    let generic = bundled_generic()?;
    let library = ExpressionSet::bundled()?;
    let cfg = MakeConfig::default();
    let started = std::time::Instant::now();
    let made = make_templates(&generic, &library, &cfg)?;
    write_templates(&dir, &made)?;
    for t in &made.manifest.templates {
        println!("{}: {} patches", dir.join(&t.file).display(), t.patches);
    }
    println!(
        "{} renders of seed {} in {:.1} s",
        cfg.renders,
        cfg.seed,
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
