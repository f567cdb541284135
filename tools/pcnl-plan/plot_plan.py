#!/usr/bin/env python3
"""Plots of a pcnl-plan run: the anatomy with the candidate paths in three orthographic views
(anatomy.png) and the Pareto front as pairwise objective scatter plots (front.png).

usage: plot_plan.py DATA_DIR OUT_DIR [--title TEXT]
DATA_DIR holds outlines.csv, targets.csv, paths.csv and front.csv as written by pcnl-plan."""
import argparse
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

CLASS_COLOURS = {"bone": "#8c8c8c", "organ": "#d98c5f", "vessel": "#c0392b",
                 "tissue_surface": "#7fb3d5", "skin": "#2e86c1"}
VIEWS = [("top (x, y)", "x [mm]", "y [mm]"), ("side (x, z)", "x [mm]", "z [mm]"),
         ("front (y, z)", "y [mm]", "z [mm]")]
AXES = [(0, 1), (0, 2), (1, 2)]
OBJECTIVES = [("smoothness_per_m", "smoothness ∫κ²ds [1/m]"), ("proximity_mm", "proximity ∫φ ds [mm]"),
              ("entry_strain_mj", "entry strain [mJ]"), ("length_mm", "length [mm]")]


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def draw_outline(ax, rows, label_skin=False):
    cls = rows[0]["class"]
    xs = [float(r["a_mm"]) for r in rows]
    ys = [float(r["b_mm"]) for r in rows]
    obstacle = rows[0]["obstacle"] == "1"
    col = CLASS_COLOURS.get(cls, "#999999")
    if cls == "skin":
        ax.plot(xs, ys, color=col, lw=1.5, ls="--", label="skin patch" if label_skin else None)
    else:
        ax.fill(xs, ys, color=col, alpha=(0.18 if cls == "bone" else 0.35) if obstacle else 0.12, lw=0)
        ax.plot(xs, ys, color=col, lw=0.8, ls="-" if obstacle else ":")


def name_structures(axs, shapes):
    """Each structure named once, in the view where it looks smallest (a wall seen edge-on, a
    rod end-on), along its longer side: there the name points at one thing only."""
    best = {}
    for (name, view), rows in shapes.items():
        if rows[0]["class"] == "skin":
            continue
        xs = [float(r["a_mm"]) for r in rows]
        ys = [float(r["b_mm"]) for r in rows]
        w, h = max(xs) - min(xs), max(ys) - min(ys)
        if name not in best or w * h < best[name][0]:
            best[name] = (w * h, view, (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2, h > 3 * w, rows[0]["class"])
    for name, (_, view, cx, cy, tall, cls) in best.items():
        axs[view].annotate(name, (cx, cy), fontsize=7, color="#222222", ha="center", va="center", rotation=90 if tall else 0,
                           bbox=dict(boxstyle="round,pad=0.2", fc="white", ec=CLASS_COLOURS.get(cls, "#999999"), lw=0.8,
                                     alpha=0.8))


def spread_panel(ax, by_cand, ref, marks):
    """Each candidate's distance from the chosen path at the same fraction of its length, against
    the length along the chosen path: the bundle the views draw as one line, opened up."""
    base = by_cand[ref]
    along = [0.0]
    for p, q in zip(base, base[1:]):
        along.append(along[-1] + math.dist(p, q))
    style = {"knee": "#8e44ad", "safest": "#e67e22", "shortest": "#16a085"}
    for c, pts in by_cand.items():
        if c == ref or len(pts) != len(base):
            continue
        off = [math.dist(p, q) for p, q in zip(pts, base)]
        tag = next((t for t in marks.get(c, "").split("+") if t in style), None)
        ax.plot(along, off, color=style[tag] if tag else "#1f3a93", lw=1.6 if tag else 0.5, alpha=1 if tag else 0.5,
                label=tag)
    ax.axhline(0, color="#2ca02c", lw=3.2, alpha=0.55, label="chosen path")
    ax.set_title("the candidates: distance from the chosen path")
    ax.set_xlabel("length along the chosen path, from the entry [mm]")
    ax.set_ylabel("distance from the chosen path [mm]")
    ax.grid(alpha=0.25)
    ax.legend(fontsize=8, loc="upper left")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("data")
    ap.add_argument("out")
    ap.add_argument("--title", default="")
    a = ap.parse_args()
    outlines = read(os.path.join(a.data, "outlines.csv"))
    targets = read(os.path.join(a.data, "targets.csv"))
    paths = read(os.path.join(a.data, "paths.csv"))
    front = read(os.path.join(a.data, "front.csv"))
    marks = {int(r["candidate"]): r["mark"] for r in front}
    chosen = [c for c, m in marks.items() if "chosen" in m]

    # ---------------------------------------------------------------- anatomy
    fig, axs = plt.subplots(1, 4, figsize=(23, 6.5), gridspec_kw={"width_ratios": [1, 1, 1, 0.8]})
    shapes = {}
    for r in outlines:
        shapes.setdefault((r["structure"], int(r["view"])), []).append(r)
    for (name, view), rows in shapes.items():
        draw_outline(axs[view], rows, label_skin=view == 0)
    name_structures(axs, shapes)
    by_cand = {}
    for r in paths:
        by_cand.setdefault(int(r["candidate"]), []).append((float(r["x_mm"]), float(r["y_mm"]), float(r["z_mm"])))
    # The candidates all run from one entry to one target within a few mm of each other: drawn
    # over the chosen path (thin, distinct), and in the fourth panel as their distance from the
    # chosen path along its length, where they separate.
    for v, (i, j) in enumerate(AXES):
        for n, (c, pts) in enumerate(by_cand.items()):
            axs[v].plot([p[i] for p in pts], [p[j] for p in pts], color="#1f3a93", lw=0.5, alpha=0.6,
                        label=f"{len(by_cand)} candidate paths" if v == 0 and n == 0 else None)
        for c in chosen:
            pts = by_cand[c]
            axs[v].plot([p[i] for p in pts], [p[j] for p in pts], color="#2ecc71", lw=1.4,
                        label="chosen path" if v == 0 else None)
    spread_panel(axs[3], by_cand, chosen[0] if chosen else next(iter(by_cand)), marks)
    for t in targets:
        p = (float(t["x_mm"]), float(t["y_mm"]), float(t["z_mm"]))
        marker, col = ("v", "#2e86c1") if t["kind"] == "entry" else ("*", "#f1c40f") if t["kind"] == "stone" else ("o", "#8e44ad")
        for v, (i, j) in enumerate(AXES):
            axs[v].plot(p[i], p[j], marker=marker, color=col, ms=11 if marker == "*" else 7, mec="k", mew=0.6, ls="")
            if v == 1:
                axs[v].annotate(t["name"], (p[i], p[j]), fontsize=7, xytext=(4, 4), textcoords="offset points")
    for v, (title, xl, yl) in enumerate(VIEWS):
        axs[v].set_title(title)
        axs[v].set_xlabel(xl)
        axs[v].set_ylabel(yl)
        axs[v].set_aspect("equal", adjustable="datalim")
        axs[v].grid(alpha=0.25)
    handles = [plt.Rectangle((0, 0), 1, 1, color=CLASS_COLOURS[k], alpha=0.5) for k in ("bone", "organ", "vessel", "tissue_surface")]
    labels = ["bone / rigid", "organ", "vessel", "tissue surface"]
    h0, l0 = axs[0].get_legend_handles_labels()
    axs[0].legend(handles + h0, labels + l0, fontsize=8, loc="best")
    fig.suptitle(a.title + f": {len(by_cand)} candidate paths (dark blue), the chosen one (green)")
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "anatomy.png"), dpi=110)
    plt.close(fig)

    # ---------------------------------------------------------------- front
    fig, axs = plt.subplots(3, 3, figsize=(12, 11))
    vals = {k: [float(r[k]) for r in front] for k, _ in OBJECTIVES}
    closest = [float(r["closest_mm"]) for r in front]
    for row in range(3):
        for col in range(3):
            ax = axs[row][col]
            if col > row:
                ax.axis("off")
                continue
            kx, lx = OBJECTIVES[col]
            ky, ly = OBJECTIVES[row + 1]
            sc = ax.scatter(vals[kx], vals[ky], c=closest, cmap="viridis", s=16)
            for i, r in enumerate(front):
                m = r["mark"]
                if not m:
                    continue
                style = {"chosen": ("o", "#2ca02c", 13), "knee": ("D", "none", 9), "safest": ("s", "none", 9),
                         "shortest": ("^", "none", 9)}
                for tag in m.split("+"):
                    mk, fc, ms = style[tag]
                    ax.plot(vals[kx][i], vals[ky][i], marker=mk, mfc=fc, mec="k", ms=ms, ls="",
                            label=tag if (row, col) == (0, 0) else None)
            ax.set_xlabel(lx, fontsize=8)
            ax.set_ylabel(ly, fontsize=8)
            ax.grid(alpha=0.25)
    axs[0][0].legend(fontsize=8)
    cb = fig.colorbar(sc, ax=axs[0][1:], shrink=0.8)
    cb.set_label("closest approach [mm]")
    fig.suptitle(a.title + ": the Pareto front, pairwise")
    fig.savefig(os.path.join(a.out, "front.png"), dpi=100)
    plt.close(fig)
    return 0


if __name__ == "__main__":
    sys.exit(main())
