//! Speed of `facefit synth`: subject pairs per second at 800 x 1000 per view, the clean
//! and the hard preset, everything but the file writes (identity, texture, both renders,
//! flaws, encoding, truth; the set's texture plan is made once, outside). Criterion reports the time per pair; pairs per second is its
//! inverse. One subject at a time uses both cores through the renderer's bands; the CLI
//! additionally runs subjects in parallel.

use criterion::{criterion_group, criterion_main, Criterion};
use facefit::expression::ExpressionSet;
use facefit::model::generic::bundled_generic;
use facefit::synth::{Preset, SynthConfig, Synthesiser};

fn bench_pairs(c: &mut Criterion) {
    let generic = match bundled_generic() {
        Ok(g) => g,
        Err(e) => panic!("{e}"),
    };
    let library = match ExpressionSet::bundled() {
        Ok(l) => l,
        Err(e) => panic!("{e}"),
    };
    for preset in [Preset::Clean, Preset::Hard] {
        let config = SynthConfig::preset(preset);
        // The set's shared work (the texture plan) is made once per set, as the CLI does.
        let maker = match Synthesiser::new(&generic, &library, &config) {
            Ok(m) => m,
            Err(e) => panic!("{e}"),
        };
        let mut index = 0;
        c.bench_function(
            &format!("synth one {} pair, 800x1000 per view", preset.name()),
            |b| {
                b.iter(|| {
                    index += 1;
                    maker.subject(1, index)
                })
            },
        );
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench_pairs
}
criterion_main!(benches);
