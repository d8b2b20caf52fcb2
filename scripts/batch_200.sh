#!/usr/bin/env bash
# The issue's bulk-run demonstration: 200 synthetic subjects (seed 1, clean, 800 x 1000),
# 4 of them broken in place (truncated JPEG, wall, no side photo, NaN landmarks) plus an
# empty 201st folder, through `facefit batch`; then a rerun with nothing changed
# and a rerun after one landmark edit. Prints counts, wall times and exit codes.
# Usage: scripts/batch_200.sh [FACEFIT_BINARY] [WORK_DIR] [EXTRA BATCH FLAGS...]
set -uo pipefail
BIN=${1:-target/release/facefit}
WORK=${2:-$(mktemp -d)}
shift 2 2>/dev/null || shift $#
BIN=$(realpath "$BIN")
mkdir -p "$WORK" && cd "$WORK" || exit 1
rm -rf set out
"$BIN" synth --count 200 --seed 1 -o set >/dev/null || exit 1
# 1. A truncated JPEG: s0010's front photo as JPEG, cut in half.
"$BIN" synth --count 1 --seed 1 --format jpg -o jpg >/dev/null || exit 1
rm set/s0010/front.png
head -c $(( $(stat -c %s jpg/s0000/front.jpg) / 2 )) jpg/s0000/front.jpg > set/s0010/front.jpg
# 2. A photo of a wall: s0020's front photo replaced by a plain PNG of the same size.
python3 - set/s0020/front.png <<'PY'
import sys, zlib, struct
w, h = 800, 1000
rows = []
for y in range(h):
    row = bytearray(b"\0")
    for x in range(w):
        t = (x * 7 + y * 13) % 5
        row += bytes([200 + t, 195 + y // 100, 185 + t])
    rows.append(bytes(row))
def chunk(k, d):
    return struct.pack(">I", len(d)) + k + d + struct.pack(">I", zlib.crc32(k + d) & 0xffffffff)
png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) \
    + chunk(b"IDAT", zlib.compress(b"".join(rows))) + chunk(b"IEND", b"")
open(sys.argv[1], "wb").write(png)
PY
# 3. A missing side photo.
rm set/s0030/side.png
# 4. A landmark file with NaN: the truth file as the operator's, one coordinate NaN.
sed '0,/"x": [0-9.]*/s//"x": NaN/' set/s0040/truth.json > set/s0040/landmarks.json
# 5. An empty folder.
mkdir -p set/s0200
run() {
  local t0=$(date +%s.%N)
  "$BIN" batch set -o out "$@"
  local rc=$?
  echo "exit $rc, wall $(echo "$(date +%s.%N) - $t0" | bc) s"
}
echo "== first run"; run "$@" 2>err1.txt; tail -6 err1.txt
echo "== second run, nothing changed"; run "$@" 2>/dev/null
echo "== third run, s0050 given an operator landmark file"
cp set/s0050/truth.json set/s0050/landmarks.json
run "$@" 2>/dev/null
python3 - <<'PY'
import json
s = json.load(open("out/summary.json"))
print("counts", s["counts"])
for r in s["subjects"]:
    if r["status"] == "failed" or r["subject"] in ("s0030", "s0050"):
        print(r["subject"], r["status"], r["reason"] or "", r["views"] or "", (r["warnings"] or [""])[0][:90])
PY
