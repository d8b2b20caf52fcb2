#!/usr/bin/env python3
"""A/B of front detection cost between two facefit binaries on a loaded machine.

Usage: scripts/ab_front_detect.py OLD_BINARY NEW_BINARY PHOTO [RUNS]

Runs `facefit detect --front PHOTO` with each binary in turn, RUNS times (default 5), and
prints each binary's median CPU time (user + system, from getrusage) and wall time per
run. Alternating the two under the same load makes their difference meaningful when the
machine is too busy for the criterion bench; process start-up, decoding and cascade
loading are in both, so only the difference is the detector's."""

import os
import resource
import subprocess
import sys
import tempfile
import time


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__.splitlines()[2])
    bins = {"old": sys.argv[1], "new": sys.argv[2]}
    photo = sys.argv[3]
    runs = int(sys.argv[4]) if len(sys.argv) > 4 else 5
    cpu = {k: [] for k in bins}
    wall = {k: [] for k in bins}
    with tempfile.TemporaryDirectory() as out:
        for _ in range(runs):
            for k, b in bins.items():
                r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                t0 = time.time()
                subprocess.run(
                    [b, "detect", "--front", photo, "-o", os.path.join(out, k + ".json")],
                    check=True,
                    capture_output=True,
                )
                r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                used = r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime
                cpu[k].append(used * 1e3)
                wall[k].append((time.time() - t0) * 1e3)
    for k in bins:
        c, w = sorted(cpu[k]), sorted(wall[k])
        print(f"{k}: CPU median {c[len(c) // 2]:.1f} ms (min {c[0]:.1f}), wall median {w[len(w) // 2]:.1f} ms")
    with open("/proc/loadavg") as f:
        print("load average", f.read().strip())


if __name__ == "__main__":
    main()
