#!/usr/bin/env bash
# The whole test suite, from a fresh Debian machine with Rust: installs what is missing,
# checks formatting and lints, builds, and runs every test.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --tests
cargo fmt --all -- --check
cargo clippy --all-targets --quiet -- -D warnings
cargo test --all-targets
