#!/usr/bin/env python3
"""The localization table of docs/LOCALIZATION.md: skin and intrinsic on the same touches, by
sensor layout x model-error profile x contact count x force bin, on test seeds (1, 2) that the
layout choice and the drift tracking were never tuned on (validation: 101, 102).

usage: scripts/localization_table.py [HEXSKIN] > table.md
"""
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

BIN = sys.argv[1] if len(sys.argv) > 1 else "target/release/hexskin"
RUNS = [
    (layout, profile, contacts)
    for layout in ["sara", "all-joints"]
    for profile in ["none", "typical", "poor"]
    for contacts in [1, 2]
]


def run(spec):
    layout, profile, contacts = spec
    seed = "1" if contacts == 1 else "2"
    out = subprocess.run(
        [BIN, "localize", "--json", "--touches", "200", "--contacts", str(contacts),
         "--seed", seed, "--sensors", layout, "--model-error", profile],
        check=True, capture_output=True, text=True).stdout
    return spec, json.loads(out)


def pct(v):
    return "–" if v is None else f"{100 * v:.0f} %"


def mm(v):
    return "–" if v is None else f"{v:.1f}"


with ThreadPoolExecutor(max_workers=2) as pool:
    results = list(pool.map(run, RUNS))
BINS = ["0.3–1 N", "1–3 N", "3–10 N", "> 10 N"]
print("| layout (measurements) | model error | contacts | method | detected | misplaced | "
      "loc p50 / p95 mm | ≥ 3 N: detected, misplaced, p95 mm | force p50 N | "
      + " | ".join(f"{b}: det / misplaced / p95 mm" for b in BINS) + " |")
print("|---|---|---|---|---|---|---|---|---|" + "---|" * len(BINS))
for (layout, profile, contacts), r in results:
    for method in ["intrinsic", "skin"]:
        if method == "skin" and not (layout == "sara" and profile == "none"):
            continue  # the skin does not depend on the intrinsic sensors
        m = r["methods"][method]
        strong = [b for b in m["by_force"] if b["lo_n"] >= 3.0]
        n = sum(b["touches"] for b in strong)
        det = sum((b["detection_rate"] or 0) * b["touches"] for b in strong) / max(n, 1)
        wrong = sum((b["false_localization_rate"] or 0) * b["touches"] for b in strong) / max(n, 1)
        p95 = max((b["loc_err_mm"]["p95"] or 0) for b in strong)
        print(f"| {layout} ({r['measurements']}) | {profile} | {contacts} | {method} | "
              f"{pct(m['detection_rate'])} | {pct(m['false_localization_rate'])} | "
              f"{mm(m['loc_err_mm']['p50'])} / {mm(m['loc_err_mm']['p95'])} | "
              f"{pct(det)}, {pct(wrong)}, {mm(p95)} | {m['force_err_n']['p50'] or 0:.2f} | "
              + " | ".join(f"{pct(b['detection_rate'])} / {pct(b['false_localization_rate'])} / "
                           f"{mm(b['loc_err_mm']['p95'])} ({b['touches']})" for b in m["by_force"])
              + " |")
