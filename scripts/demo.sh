#!/usr/bin/env bash
# The demo, from a fresh Debian machine with Rust: installs what is missing, builds, and runs
# `facefit demo` on the bundled sample. Arguments go to `facefit demo` (default: -o out/demo).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
if [ $# -eq 0 ]; then set -- -o out/demo; fi
cargo run --release --quiet -- demo "$@"
