#!/usr/bin/env python3
"""The held-out half of a real reference set: the photos of the people the front regressor
was not learnt from (templates/detect/README.md: it learns from even S-numbers).

    python3 scripts/heldout_reference.py SET_DIR/reference.json OUT.json
    facefit eval --reference OUT.json -o OUT_DIR

Photo paths are made absolute, so OUT.json may live anywhere.
"""
import json
import os
import re
import sys


def learnt_from(file):
    m = re.match(r"S(\d{3})", os.path.basename(file))
    return bool(m) and int(m.group(1)) % 2 == 0


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__.strip().splitlines()[3].strip())
    src, out = sys.argv[1], sys.argv[2]
    ref = json.load(open(src))
    base = os.path.dirname(os.path.abspath(src))
    ref["images"] = [
        dict(i, file=os.path.join(base, i["file"]))
        for i in ref["images"]
        if not learnt_from(i["file"])
    ]
    with open(out, "w") as f:
        json.dump(ref, f, indent=1)
    print(f"{out}: {len(ref['images'])} photos of held-out people")


if __name__ == "__main__":
    main()
