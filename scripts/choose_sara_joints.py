#!/usr/bin/env python3
"""Choose the four joints of the `sara` sensor layout on a validation set of touches.

000 says SARA has four joint-torque sensors and not in which joints. Every 4-subset of the seven
joints is run on the validation touches (random touches, seeds 101 and 102: single contacts and
pairs, one on the structure and one beyond the wrist); the subset with the most touches detected
within the gate wins (ties: the lower p95 error). The test figures in docs/LOCALIZATION.md come
from other seeds and a hand-placed touches file, never from these.

usage: scripts/choose_sara_joints.py [HEXSKIN] > choice.json
"""
import itertools
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

BIN = sys.argv[1] if len(sys.argv) > 1 else "target/release/hexskin"
VALIDATION = [
    ["--touches", "100", "--seed", "101"],
    ["--touches", "100", "--contacts", "2", "--seed", "102"],
]


def run(joints):
    spec = ",".join(str(j) for j in joints)
    detected, touches, p95 = 0, 0, 0.0
    for extra in VALIDATION:
        out = subprocess.run(
            [BIN, "localize", "--json", "--sensors", spec] + extra,
            check=True, capture_output=True, text=True).stdout
        m = json.loads(out)["methods"]["intrinsic"]
        n = json.loads(out)["touches"]
        touches += n
        detected += round(m["detection_rate"] * n)
        p95 = max(p95, m["loc_err_mm"]["p95"] or 0.0)
    return {"joints": spec, "detected": detected, "touches": touches, "p95_mm": p95}


with ThreadPoolExecutor(max_workers=2) as pool:
    rows = list(pool.map(run, itertools.combinations(range(1, 8), 4)))
rows.sort(key=lambda r: (-r["detected"], r["p95_mm"]))
json.dump({"best": rows[0], "all": rows}, sys.stdout, indent=1)
print()
