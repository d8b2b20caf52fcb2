#!/usr/bin/env bash
# Installs what facefit needs on a fresh Debian machine with Rust, and nothing that is
# already there. `--tests` adds what the test suite needs (Node.js for the Khronos glTF
# validator, and the validator itself from the npm registry; Debian's Chromium and
# playwright-core for the review page's browser tests; ffmpeg for the speech MP4 test).
set -euo pipefail
cd "$(dirname "$0")/.."

want_tests=0
for arg in "$@"; do
  case "$arg" in
    --tests) want_tests=1 ;;
    *) echo "setup.sh: unknown option '$arg' (expected --tests)" >&2; exit 2 ;;
  esac
done

# Build needs: OpenCV headers and libraries, the Haar cascades, and clang for the opencv
# crate's binding generator.
packages=(libopencv-dev opencv-data clang libclang-dev pkg-config)
if [ "$want_tests" = 1 ]; then
  command -v node >/dev/null 2>&1 || packages+=(nodejs)
  command -v npm >/dev/null 2>&1 || packages+=(npm)
  # The review page's end-to-end tests drive Debian's own Chromium (playwright-core
  # downloads no browser); chromium-driver is there for WebDriver clients.
  packages+=(chromium chromium-driver)
  # tests/speech_cli.rs muxes frames and a WAV into an MP4 and probes it.
  packages+=(ffmpeg)
fi

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup.sh: installing ${missing[*]}" >&2
  sudo_cmd=()
  [ "$(id -u)" = 0 ] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

if [ "$want_tests" = 1 ] && { [ ! -d tests/support/node_modules/gltf-validator ] ||
  [ ! -d tests/support/node_modules/playwright-core ]; }; then
  echo "setup.sh: installing the test tools (npm gltf-validator, playwright-core)" >&2
  npm ci --prefix tests/support --no-audit --no-fund --loglevel=error >/dev/null
fi
