#!/usr/bin/env python3
"""A copy of a `facefit synth` set whose side photos are framed tightly, for `facefit eval`.

Usage: scripts/crop_side_set.py SET OUT TOP BACK

Each side photo is cut TOP face heights (nasion to menton, from the truth) above the
nasion and BACK face heights behind the nose tip, so that the hair runs off the top and
the back of the head off the far edge, as in many real profile photos. The truth's side
points are moved with the crop and its side view's size and sha256 rewritten; the front
photo is linked unchanged. Only the detection figures of `facefit eval OUT` mean anything
(the cameras in the truth are not moved). Needs Pillow (`pip install pillow`).

The figures of docs/results.md: TOP 0.8, BACK 1.5 and TOP 0.5, BACK 1.1 on seed 1.
"""
import hashlib
import json
import os
import sys

from PIL import Image


def main():
    if len(sys.argv) != 5:
        sys.exit(__doc__)
    src, dst = sys.argv[1], sys.argv[2]
    try:
        top, back = float(sys.argv[3]), float(sys.argv[4])
    except ValueError:
        sys.exit(f"crop_side_set: TOP and BACK must be numbers, got {sys.argv[3]!r} {sys.argv[4]!r}")
    if not os.path.isdir(src):
        sys.exit(f"crop_side_set: {src}: not a folder")
    os.makedirs(dst, exist_ok=True)
    for sid in sorted(os.listdir(src)):
        d = os.path.join(src, sid)
        if not os.path.exists(os.path.join(d, "truth.json")):
            continue
        try:
            with open(os.path.join(d, "truth.json")) as f:
                t = json.load(f)
        except (OSError, ValueError) as e:
            print(f"{d}/truth.json: {e}; skipped")
            continue
        side = lambda k: t["points"][k]["side"]
        n, m, p = side("nasion"), side("menton"), side("pronasale")
        if not all("x" in q for q in (n, m, p)):
            print(f"{sid}: a midline point is hidden in the side view; skipped")
            continue
        face = m["y"] - n["y"]
        img = Image.open(os.path.join(d, "side.png")).convert("RGB")
        w, h = img.size
        y0 = max(0, int(n["y"] - top * face))
        # The nose tip ahead of the nasion on the left: the face looks left.
        if p["x"] < n["x"]:
            x0, x1 = 0, min(w, int(p["x"] + back * face))
        else:
            x0, x1 = max(0, int(p["x"] - back * face)), w
        img = img.crop((x0, y0, x1, h))
        for v in t["points"].values():
            s = v.get("side", {})
            if "x" in s:
                s["x"] -= x0
                s["y"] -= y0
        out = os.path.join(dst, sid)
        os.makedirs(out, exist_ok=True)
        img.save(os.path.join(out, "side.png"))
        with open(os.path.join(out, "side.png"), "rb") as f:
            digest = hashlib.sha256(f.read()).hexdigest()
        view = t["views"]["side"]
        view["width"], view["height"], view["sha256"] = img.size[0], img.size[1], digest
        with open(os.path.join(out, "truth.json"), "w") as f:
            json.dump(t, f)
        front = os.path.join(out, "front.png")
        if not os.path.exists(front):
            os.symlink(os.path.abspath(os.path.join(d, "front.png")), front)


if __name__ == "__main__":
    main()
