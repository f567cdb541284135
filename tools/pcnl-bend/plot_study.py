#!/usr/bin/env python3
"""Plots of the pcnl-bend study: the tip error along each path for every case (errors.png), and
the plant's tool shapes at a few waypoints, uncompensated against compensated (shapes.png).

usage: plot_study.py DATA_DIR OUT_DIR   (DATA_DIR holds errors.csv and shapes.csv)"""
import argparse
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402

FLOOR_MM = 1e-3  # errors below a micrometre are round-off: drawn on the floor of the log axis
STYLE = {"uncompensated": ("#c0392b", "-"), "compensated (plant nominal)": ("#27ae60", "-"),
         "compensated (plant K -50 %)": ("#2980b9", "--"), "compensated (plant K +50 %)": ("#8e44ad", ":")}


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("data")
    ap.add_argument("out")
    a = ap.parse_args()
    errors = read(os.path.join(a.data, "errors.csv"))
    shapes = read(os.path.join(a.data, "shapes.csv"))
    panels = []
    for r in errors:
        key = (r["tool"], r["path"])
        if key not in panels:
            panels.append(key)

    fig, axs = plt.subplots(1, len(panels), figsize=(4.6 * len(panels), 4.2), squeeze=False)
    for ax, (tool, path) in zip(axs[0], panels):
        series = {}
        for r in errors:
            if (r["tool"], r["path"]) == (tool, path):
                series.setdefault(r["case"], []).append((float(r["depth_mm"]), float(r["error_mm"])))
        for case, pts in series.items():
            col, ls = STYLE.get(case, ("k", "-"))
            ax.plot([p[0] for p in pts], [max(p[1], FLOOR_MM) for p in pts], color=col, ls=ls, lw=1.8, label=case)
        # a log axis with a floor, labelled in plain mm (0.001 … 10): no "0" below 10⁻²
        ax.set_yscale("log")
        top = max(max(p[1] for p in pts) for pts in series.values())
        ax.set_ylim(FLOOR_MM * 0.8, max(1.5 * top, 0.1))
        ax.yaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
        ax.set_title(f"{tool}, {path}")
        ax.set_xlabel("depth [mm]")
        ax.set_ylabel("tip error [mm] (log; below 1 µm on the floor)")
        ax.grid(alpha=0.3, which="both")
    axs[0][0].legend(fontsize=7)
    fig.suptitle("Tracking error of the tip in layered tissue: without and with bending compensation")
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "errors.png"), dpi=100)
    plt.close(fig)

    fig, axs = plt.subplots(1, len(panels), figsize=(4.0 * len(panels), 5.5), squeeze=False)
    for ax, (tool, path) in zip(axs[0], panels):
        lines = {}
        for r in shapes:
            if (r["tool"], r["path"]) == (tool, path):
                lines.setdefault((r["case"], int(r["shape"])), []).append((float(r["lateral_mm"]), float(r["depth_mm"])))
        for (case, k), pts in sorted(lines.items()):
            col, ls = STYLE.get(case, ("k", "-"))
            ax.plot([p[0] for p in pts], [-p[1] for p in pts], color=col, ls=ls, lw=1.2,
                    label=case if k == 0 else None)
        lo, hi = ax.get_xlim()  # a lateral scale of at least ±0.5 mm: no 1e-7 mm of round-off
        if hi - lo < 1.0:
            ax.set_xlim((lo + hi) / 2 - 0.5, (lo + hi) / 2 + 0.5)
        ax.axhline(0, color="#7f8c8d", lw=0.8)
        ax.text(ax.get_xlim()[0], 1, " skin", fontsize=7, color="#7f8c8d", va="bottom")
        ax.set_title(f"{tool}, {path}")
        ax.set_xlabel("lateral [mm]")
        ax.set_ylabel("height above the skin [mm]")
        ax.grid(alpha=0.3)
    axs[0][0].legend(fontsize=7, loc="lower left")
    fig.suptitle("The plant's tool shapes at five waypoints (lateral axis exaggerated)")
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "shapes.png"), dpi=100)
    plt.close(fig)
    return 0


if __name__ == "__main__":
    sys.exit(main())
