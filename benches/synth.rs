//! Speed of `facefit synth`: subject pairs per second at 800 x 1000 per view, the clean
//! and the hard preset, everything but the file writes (identity, texture, both renders,
//! flaws, encoding, truth; the set's texture plan is made once, outside, and each finished
//! subject's frames are handed back for the next, as the CLI does).
//!
//! Two figures per preset, so "pairs per second" is never ambiguous:
//! - `one ... pair, 1 thread`: one subject at a time in a one-thread rayon pool; the
//!   time per pair is the CPU cost of a pair.
//! - `batch of 8 ... pairs, 2 threads`: eight subjects in parallel in a two-thread pool,
//!   as `facefit synth` runs them (its subjects go through rayon's `par_iter`); criterion's
//!   throughput line is the pairs per second on two cores.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use facefit::anim::expression::ExpressionSet;
use facefit::model::generic::bundled_generic;
use facefit::synth::{Preset, SynthConfig, Synthesiser};
use rayon::prelude::*;

/// Subjects per batch in the two-thread figure: enough that both threads stay busy to
/// the end (a batch's last subject runs alone for a moment).
const BATCH: u64 = 8;

fn pool(threads: usize) -> rayon::ThreadPool {
    match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(p) => p,
        Err(e) => panic!("{e}"),
    }
}

fn bench_pairs(c: &mut Criterion) {
    let generic = match bundled_generic() {
        Ok(g) => g,
        Err(e) => panic!("{e}"),
    };
    let library = match ExpressionSet::bundled() {
        Ok(l) => l,
        Err(e) => panic!("{e}"),
    };
    let (one, two) = (pool(1), pool(2));
    for preset in [Preset::Clean, Preset::Hard] {
        let config = SynthConfig::preset(preset);
        // The set's shared work (the texture plan) is made once per set, as the CLI does.
        let maker = match Synthesiser::new(&generic, &library, &config) {
            Ok(m) => m,
            Err(e) => panic!("{e}"),
        };
        let mut index = 0;
        c.bench_function(
            &format!(
                "synth one {} pair, 800x1000 per view, 1 thread",
                preset.name()
            ),
            |b| {
                b.iter(|| {
                    index += 1;
                    one.install(|| {
                        maker.subject(1, index).map(|s| {
                            let bytes = s.photos[0].bytes.len();
                            // As the CLI does: the next subject renders into its frames.
                            maker.recycle(s);
                            bytes
                        })
                    })
                })
            },
        );
        let mut group = c.benchmark_group(format!("synth {}", preset.name()));
        group.throughput(Throughput::Elements(BATCH));
        let mut first = 0;
        group.bench_function(
            format!("batch of {BATCH} pairs, 800x1000 per view, 2 threads"),
            |b| {
                b.iter(|| {
                    first += BATCH;
                    two.install(|| {
                        (first..first + BATCH)
                            .into_par_iter()
                            .map(|i| {
                                maker.subject(1, i).map(|s| {
                                    let bytes = s.photos[0].bytes.len();
                                    maker.recycle(s);
                                    bytes
                                })
                            })
                            .collect::<Vec<_>>()
                    })
                })
            },
        );
        group.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench_pairs
}
criterion_main!(benches);
