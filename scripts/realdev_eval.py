#!/usr/bin/env python3
"""Landmark accuracy of `facefit detect` on a real-photo set with reference points.

    python3 scripts/realdev_eval.py FACEFIT_BINARY SET_DIR [OUT_DIR]

SET_DIR holds `reference.json` and the photos it names (the layout of the team's
`realdev` set: `images[]` with `file`, `view` (front, side, oblique), `facing` and
`points: {id: [x, y]}` in full-image pixels). Each photo is read alone (`detect --front`
or `--side`) into OUT_DIR/<photo>.json (default: a temporary folder), and scored as
docs/landmarks.md says: fronts by the outer-eye-corner distance, sides by sqrt(w*h) of the
reference points' box; a reference point the reading lacks or hides scores 1.0, a refused
photo counts as a failure and is left out of the mean and median. Prints one line per view
(photos and people: a person's NME is the mean of their photos'), then the worst photos.
"""
import json
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile

FAILURE_NME = 0.08
WORST = 8


def person(file):
    """`images/S001-08-t10_01.jpg` -> `S001`: the set's photos carry the subject's id;
    a photo without one (`obama-front.jpg`) is its own person."""
    name = os.path.basename(file)
    found = re.search(r"S\d{3}", name)
    return found.group(0) if found else name


def normaliser(image):
    pts = image["points"]
    if image["view"] == "front":
        a, b = pts["right.exocanthion"], pts["left.exocanthion"]
        return math.dist(a, b)
    xs = [p[0] for p in pts.values()]
    ys = [p[1] for p in pts.values()]
    return math.sqrt((max(xs) - min(xs)) * (max(ys) - min(ys)))


def nme(image, reading):
    """Mean error over the reference's points in units of the view's normaliser."""
    view = "front" if image["view"] == "front" else "side"
    norm = normaliser(image)
    errors = []
    for pid, (x, y) in image["points"].items():
        obs = reading.get("points", {}).get(pid, {}).get(view)
        if obs is None or obs.get("hidden") or "x" not in obs:
            errors.append(1.0)
        else:
            errors.append(math.dist((x, y), (obs["x"], obs["y"])) / norm)
    return sum(errors) / len(errors)


def detect(binary, photo, view, out):
    flag = "--front" if view == "front" else "--side"
    run = subprocess.run([binary, "detect", flag, photo, "-o", out],
                         capture_output=True, text=True)
    if run.returncode != 0 or not os.path.exists(out):
        return None
    with open(out) as f:
        return json.load(f)


def summary(name, scored, unit="photos"):
    answered = [s for _, s in scored if s is not None]
    refused = len(scored) - len(answered)
    fails = refused + sum(1 for s in answered if s > FAILURE_NME)
    if not answered:
        return f"{name}: {len(scored)} {unit}, all refused"
    return (f"{name}: {len(scored)} {unit}, mean {statistics.mean(answered):.4f}, "
            f"median {statistics.median(answered):.4f}, failures at {FAILURE_NME} "
            f"{fails}/{len(scored)} ({refused} refused)")


def main(argv):
    if len(argv) not in (3, 4):
        sys.exit(__doc__.strip().splitlines()[2].strip())
    binary, root = argv[1], argv[2]
    out_dir = argv[3] if len(argv) == 4 else tempfile.mkdtemp(prefix="realdev-")
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(root, "reference.json")) as f:
        reference = json.load(f)
    by_view = {"front": [], "side": []}
    for image in reference["images"]:
        view = "front" if image["view"] == "front" else "side"
        photo = os.path.join(root, image["file"])
        out = os.path.join(out_dir, os.path.basename(image["file"]) + ".json")
        reading = detect(binary, photo, view, out)
        score = None if reading is None else nme(image, reading)
        by_view[view].append((image["file"], score))
    for view, scored in by_view.items():
        if not scored:
            continue
        print(summary(view, scored))
        people = {}
        for file, s in scored:
            people.setdefault(person(file), []).append(s)
        per_person = [(p, None if None in v else statistics.mean(v)) for p, v in people.items()]
        print("  " + summary("per person", per_person, "people"))
        worst = sorted(scored, key=lambda fs: math.inf if fs[1] is None else fs[1], reverse=True)
        for file, s in worst[:WORST]:
            print(f"    {'refused' if s is None else f'{s:.3f}'}  {file}")
    print(f"readings in {out_dir}")


if __name__ == "__main__":
    main(sys.argv)
