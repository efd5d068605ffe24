#!/usr/bin/env python3
"""Scaling of the skin-network sim: cells x threads -> CPU seconds per simulated second, events per
second, peak memory. Runs `hexskin topology --cells N --threads T --json --timing` under GNU time
and writes one JSON line per run, then plots them (docs/BENCHMARKS.md, "Scale").

    python3 scripts/scaling.py --bin target/release/hexskin --out /tmp/scaling.jsonl
    python3 scripts/scaling.py --plot /tmp/scaling.jsonl --png docs/scaling.png   # needs matplotlib
"""

import argparse
import json
import subprocess
import sys
import tempfile

SIZES = [(74, 0.3), (1000, 0.3), (10000, 0.3), (30000, 0.2)]  # cells, simulated streaming s


def measure(binary, cells, duration_s, threads):
    with tempfile.NamedTemporaryFile("r") as rss:
        out = subprocess.run(
            ["/usr/bin/time", "-f", "%M", "-o", rss.name, binary, "topology",
             "--cells", str(cells), "--duration", str(duration_s), "--threads", str(threads),
             "--json", "--timing"],
            check=True, capture_output=True, text=True).stdout
        peak_kb = int(rss.read().split()[-1])
    d = json.loads(out)
    return {
        "cells": cells, "threads": threads, "sim_s": d["sim_time_s"], "wall_s": d["wall_time_s"],
        "cpu_s": d["cpu_time_s"], "real_time_factor": d["real_time_factor"],
        "cpu_s_per_sim_s": d["cpu_time_s"] / d["sim_time_s"],
        "wall_s_per_sim_s": d["wall_time_s"] / d["sim_time_s"],
        "events": d["events_processed"], "events_per_wall_s": d["events_per_s"],
        "peak_rss_kb": peak_kb, "organized": d["organized"],
    }


def plot(rows, png):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 3, figsize=(13, 4))
    for threads, mark in [(1, "o-"), (2, "s--")]:
        r = sorted((x for x in rows if x["threads"] == threads), key=lambda x: x["cells"])
        cells = [x["cells"] for x in r]
        ax[0].loglog(cells, [x["wall_s_per_sim_s"] for x in r], mark, label=f"{threads} thread(s), wall")
        ax[0].loglog(cells, [x["cpu_s_per_sim_s"] for x in r], mark, alpha=0.4,
                     label=f"{threads} thread(s), CPU")
        ax[1].semilogx(cells, [x["events_per_wall_s"] / 1e6 for x in r], mark, label=f"{threads} thread(s)")
        ax[2].loglog(cells, [x["peak_rss_kb"] / 1024 for x in r], mark, label=f"{threads} thread(s)")
    c = [74, 30000]
    base = min(x["cpu_s_per_sim_s"] / x["cells"] for x in rows if x["cells"] >= 1000)
    ax[0].loglog(c, [base * n for n in c], ":", color="gray", label="linear in cells")
    ax[0].axhline(1.0, color="red", lw=0.8, label="real time")
    ax[0].set(xlabel="cells", ylabel="seconds per simulated second", title="cost")
    ax[1].set(xlabel="cells", ylabel="M events per wall second", title="throughput")
    ax[2].set(xlabel="cells", ylabel="peak RSS (MiB)", title="memory")
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7)
    fig.suptitle("hexskin topology --cells N, 250 Hz periodic, patches of 64 (one interface each)")
    fig.tight_layout()
    fig.savefig(png, dpi=110)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default="target/release/hexskin")
    ap.add_argument("--out")
    ap.add_argument("--plot")
    ap.add_argument("--png", default="docs/scaling.png")
    a = ap.parse_args()
    if a.plot:
        plot([json.loads(l) for l in open(a.plot) if l.strip()], a.png)
        return
    out = open(a.out, "w") if a.out else sys.stdout
    for cells, duration in SIZES:
        for threads in (1, 2):
            print(json.dumps(measure(a.bin, cells, duration, threads)), file=out, flush=True)


if __name__ == "__main__":
    main()
