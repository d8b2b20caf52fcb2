#!/usr/bin/env bash
# Remakes the bundled sample data/samples/s001 (front.png, side.png, truth.json) with
# `facefit synth` (subject 4 of the clean seed-1 set, renamed s001) and the README's
# docs/demo.png from `facefit demo` on it. Run it after a deliberate change to the
# synthetic renderer; tests/sample.rs fails until you do.
#
# The folder is made beside the old one and swapped in by two renames, so data/samples
# never holds a half-written sample. Set CARGO_TARGET_DIR to reuse a release build.
set -euo pipefail
cd "$(dirname "$0")/.."

# The command line (tests/sample.rs parses this line: keep it one line, no variables).
SAMPLE_ARGS=(synth --seed 1 --index 4 --id s001 --preset clean --size 800x1000 --format png)

cargo build --release --quiet --bin facefit
bin="${CARGO_TARGET_DIR:-target}/release/facefit"
samples=data/samples
tmp=$(mktemp -d "$samples/.make_sample.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
"$bin" "${SAMPLE_ARGS[@]}" -o "$tmp/new"
if [ -d "$samples/s001" ]; then
    mv "$samples/s001" "$tmp/old"
fi
mv "$tmp/new/s001" "$samples/s001"
echo "remade $samples/s001 with: facefit ${SAMPLE_ARGS[*]} -o $samples"

# The README's picture of the demo (the sample's photos and the fitted face) depends on the
# sample's pixels: remake it from the demo on the new sample.
"$bin" demo -o "$tmp/demo" > /dev/null
cp "$tmp/demo/renders/overview.png" "$tmp/demo.png"
mv "$tmp/demo.png" docs/demo.png
echo "remade docs/demo.png from facefit demo"
