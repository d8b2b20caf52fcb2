#!/usr/bin/env bash
# Whole-command speed of a facefit binary, start-up included, as the README's table gives
# it: `facefit detect` per photo (synthetic fronts and sides, real fronts), `facefit fit`
# per subject (fit, texture, every export), `facefit synth` pairs per second. Medians.
#
#   bash scripts/speed.sh target/release/facefit SET [REAL_IMAGES_DIR]
#
# SET is a `facefit synth` set (at least 20 subjects); REAL_IMAGES_DIR a folder of real
# front photos (default ../shared/realdev/images: its first 20 front photos).
set -euo pipefail
[ $# -ge 2 ] || { sed -n '6p' "$0" | sed 's/^#  *//' >&2; exit 2; }
bin=$(realpath "$1"); set=$2; real=${3:-../shared/realdev/images}
out=$(mktemp -d); trap 'rm -rf "$out"' EXIT
median() { sort -n | awk '{a[NR]=$1} END {print (NR % 2 ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2)}'; }
seconds() { local s e; s=$(date +%s.%N); "$@" >/dev/null 2>&1 || true; e=$(date +%s.%N); echo "$e - $s" | bc; }
subjects=$(ls -d "$set"/s0* | head -20)
for s in $subjects; do seconds "$bin" detect --front "$s/front.png" -o "$out/l.json"; done |
  median | sed 's/^/detect, synthetic front, s: /'
for s in $subjects; do seconds "$bin" detect --side "$s/side.png" -o "$out/l.json"; done |
  median | sed 's/^/detect, synthetic side, s: /'
ls "$real"/S0*-t10_01.jpg | head -20 | while read -r f; do seconds "$bin" detect --front "$f" -o "$out/l.json"; done |
  median | sed 's/^/detect, real front, s: /'
for s in $(echo "$subjects" | head -10); do seconds "$bin" fit "$s/truth.json" -o "$out/fit"; rm -rf "$out/fit"; done |
  median | sed 's/^/fit with texture and exports, s: /'
for r in 1 2 3; do seconds "$bin" synth --count 40 --seed 424242 -o "$out/synth$r"; done |
  median | awk '{printf "synth, 40 pairs: %s s, %.1f pairs/s\n", $1, 40 / $1}'
