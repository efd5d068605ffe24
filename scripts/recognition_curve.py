#!/usr/bin/env python3
"""Plot accuracy against rotation angle from `hexskin recognize --evaluate N --json` reports.

Usage: scripts/recognition_curve.py OUT.png REPORT.json [REPORT.json ...]
Each report adds one line per model and charset (digits, letters), labelled with the report's
file name. Needs matplotlib.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    out, reports = sys.argv[1], sys.argv[2:]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for path in reports:
        with open(path) as f:
            rep = json.load(f)
        tag = path.rsplit("/", 1)[-1].removesuffix(".json")
        for r in rep["evaluation"]:
            curve = r.get("rotation_curve")
            if not curve:
                continue
            cs = r["score"]["charset"]
            ax = axes[0 if cs == "digits" else 1]
            xs = [a["angle_deg"] for a in curve]
            ys = [100 * a["accuracy"] for a in curve]
            ax.plot(xs, ys, marker="o", ms=3, label=f"{r['model']} ({tag})")
    for ax, title in zip(axes, ["digits 0–8", "letters A–I, Z"]):
        ax.set_title(title)
        ax.set_xlabel("rotation (°)")
        ax.set_xticks(range(0, 361, 45))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("accuracy (%)")
    fig.tight_layout()
    fig.savefig(out, dpi=90)


if __name__ == "__main__":
    main()
