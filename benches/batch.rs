//! Throughput of `facefit batch`: subjects per second over a small photo set with one and
//! with two jobs, everything a subject costs (hashing, detection, fit, texture at the CLI's
//! default 1024 texels, every export and the marker), redone each iteration (`--force`).
//! The set is 8 copies of the bundled sample's 800 x 1000 photos, made once in a temp dir:
//! real-sized photos on which detection is known to succeed, so no subject fails early and
//! skews the rate. Criterion's "thrpt" line is subjects per second; the ratio of the two
//! is the parallel speed-up (ideal: the number of cores).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use facefit::batch::{run_batch, BatchConfig, Progress, Redo};
use std::path::Path;

/// Subjects in the set: 4 per job at 2 jobs, so the last one's tail is a small share.
const SUBJECTS: usize = 8;

fn make_set(root: &Path) {
    let sample = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/samples/s001");
    for i in 0..SUBJECTS {
        let d = root.join("in").join(format!("b{i:02}"));
        if let Err(e) = std::fs::create_dir_all(&d) {
            panic!("{}: {e}", d.display());
        }
        for f in ["front.png", "side.png"] {
            if let Err(e) = std::fs::copy(sample.join(f), d.join(f)) {
                panic!("{f}: {e}");
            }
        }
    }
}

fn bench_batch(c: &mut Criterion) {
    let dir = match tempfile::tempdir() {
        Ok(d) => d,
        Err(e) => panic!("{e}"),
    };
    make_set(dir.path());
    let mut group = c.benchmark_group("batch of 8 sample subjects");
    group.throughput(Throughput::Elements(SUBJECTS as u64));
    group.sample_size(10);
    for jobs in [1, 2] {
        let config = BatchConfig {
            jobs,
            redo: Redo::All,
            progress: Progress::Hidden,
            ..BatchConfig::default()
        };
        let out = dir.path().join(format!("out{jobs}"));
        group.bench_function(format!("--jobs {jobs}"), |b| {
            b.iter(|| match run_batch(&dir.path().join("in"), &out, &config) {
                Ok(o) => assert_eq!(o.summary.counts.done, SUBJECTS),
                Err(e) => panic!("{e}"),
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_batch);
criterion_main!(benches);
