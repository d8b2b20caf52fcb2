#!/usr/bin/env python3
"""Remakes the per-point detection table of docs/results.md from two `facefit eval` results.

    python3 scripts/table.py docs/results.md CLEAN_OUT/eval.json HARD_OUT/eval.json

Each row `| point | front clean | front hard | side clean | side hard |` gets the points'
mean normalised errors (`detection.<view>.points.<id>.mean_error`) to three places; a
point no truth of the set shows is "–". Other lines are left as they are.
"""
import json
import re
import sys

ROW = re.compile(r"^\| ([a-z_.]+) \| [0-9.–]+ \| [0-9.–]+ \| [0-9.–]+ \| [0-9.–]+ \|$")


def main(argv):
    if len(argv) != 4:
        sys.exit("usage: table.py MARKDOWN_FILE CLEAN_EVAL_JSON HARD_EVAL_JSON")
    readme, clean, hard = argv[1:4]
    evals = {}
    for preset, path in (("clean", clean), ("hard", hard)):
        try:
            with open(path, encoding="utf-8") as f:
                evals[preset] = json.load(f)["detection"]
        except (OSError, ValueError, KeyError) as e:
            sys.exit(f"table.py: {path}: not an eval.json with detection results ({e})")

    def cell(preset, view, point):
        p = evals[preset].get(view, {}).get("points", {}).get(point)
        return "–" if not p or not p.get("count") else f"{p['mean_error']:.3f}"

    try:
        with open(readme, encoding="utf-8") as f:
            lines = f.read().split("\n")
    except OSError as e:
        sys.exit(f"table.py: {readme}: {e.strerror}")
    out, rows = [], 0
    for line in lines:
        m = ROW.match(line)
        if m:
            pt = m.group(1)
            line = (f"| {pt} | {cell('clean', 'front', pt)} | {cell('hard', 'front', pt)} "
                    f"| {cell('clean', 'side', pt)} | {cell('hard', 'side', pt)} |")
            rows += 1
        out.append(line)
    if rows == 0:
        sys.exit(f"table.py: {readme}: no per-point table rows found")
    tmp = readme + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write("\n".join(out))
    import os
    os.replace(tmp, readme)
    print(f"{readme}: {rows} rows remade")


if __name__ == "__main__":
    main(sys.argv)
