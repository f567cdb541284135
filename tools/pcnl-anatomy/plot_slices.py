#!/usr/bin/env python3
"""Slices of a labelmap through the target, labels coloured and named, the planned path over them
(specs/imaging-anatomy.md §6). Written by `pcnl-anatomy plot`, which samples the planes (nearest
label at each pixel centre: labels are never interpolated) and writes into DIR:

  slices.json  {"title", "view", "planes": [{"name", "width", "height", "file", "origin_mm" (the
               centre of pixel (0, 0), LPS), "du_mm" and "dv_mm" (LPS step per column and per row:
               column → screen right, row → screen up), "center_mm"}], "legend": [{"index",
               "name", "class", "role", "rgb"}]}
  <file>       int16 little-endian, height × width, row-major: the legend index at each pixel
               centre, -1 outside every structure (and outside the image)
  path.csv     x_mm,y_mm,z_mm of the planned path (optional)
  marks.csv    kind,name,x_mm,y_mm,z_mm,note — entry, target, closest (optional)

Each pixel spans its centre ± ½ pixel; axes are millimetres in the plane from its centre (the
target). The edge letters (R/L, A/P, S/I) come from the plotted axis vectors du, dv, never from
the plane's name: `letters()` below, checked by --self-test. The path is projected orthogonally
onto each plane: solid within ±2 mm of it, dashed beyond.

usage: plot_slices.py DIR OUT.png | --self-test"""
import json
import math
import os
import sys

import numpy as np


def letters(v):
    """The anatomical letters of LPS direction v: the positive LPS axes are L, P, S and the
    negative ones R, A, I; every component above sin 22.5° of the unit vector takes part, the
    largest first ("L", "PL" for an oblique one)."""
    v = np.asarray(v, float)
    n = np.linalg.norm(v)
    if n == 0:
        return "?"
    v = v / n
    order = np.argsort(-np.abs(v))
    out = ""
    for k in order:
        if abs(v[k]) >= math.sin(math.radians(22.5)) or not out:
            out += ("LPS" if v[k] > 0 else "RAI")[k]
    return out


def self_test():
    # Radiological convention: axial from the feet (patient's left on the viewer's right? no:
    # the patient's RIGHT on the viewer's LEFT, so screen right = +x = L), anterior up (−y);
    # coronal from the front: right = L, up = S; sagittal: anterior left, so right = P, up = S;
    # prone axial: turned 180°: right = R, up = P.
    cases = [((1, 0, 0), "L"), ((-1, 0, 0), "R"), ((0, 1, 0), "P"), ((0, -1, 0), "A"), ((0, 0, 1), "S"), ((0, 0, -1), "I"),
             ((0.8, 0.6, 0), "LP"), ((0.1, -0.99, 0.05), "A"), ((-0.6, 0, 0.8), "SR")]
    bad = [(v, want, letters(v)) for v, want in cases if letters(v) != want]
    for v, want, got in bad:
        print(f"letters({v}) = {got}, expected {want}", file=sys.stderr)
    views = {"axial": ((1, 0, 0), (0, -1, 0), ("R", "L", "P", "A")), "axial prone": ((-1, 0, 0), (0, 1, 0), ("L", "R", "A", "P")),
             "coronal": ((1, 0, 0), (0, 0, 1), ("R", "L", "I", "S")), "sagittal": ((0, 1, 0), (0, 0, 1), ("A", "P", "I", "S"))}
    for name, (du, dv, want) in views.items():
        got = (letters(-np.array(du)), letters(du), letters(-np.array(dv)), letters(dv))
        if got != want:
            print(f"{name}: edges (left, right, bottom, top) {got}, expected {want}", file=sys.stderr)
            bad.append(name)
    print("self-test:", "ok" if not bad else f"{len(bad)} failed")
    return 1 if bad else 0


def read_csv(path):
    if not os.path.exists(path):
        return []
    with open(path) as f:
        head = f.readline().strip().split(",")
        return [dict(zip(head, line.rstrip("\n").split(","))) for line in f if line.strip()]


def main(argv):
    if len(argv) == 2 and argv[1] == "--self-test":
        return self_test()
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    d, out = argv[1], argv[2]
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    with open(os.path.join(d, "slices.json")) as f:
        meta = json.load(f)
    legend = meta["legend"]
    colours = [tuple(e["rgb"]) for e in legend] or [(0.5, 0.5, 0.5)]
    cmap = ListedColormap(colours)
    path = np.array([[float(r["x_mm"]), float(r["y_mm"]), float(r["z_mm"])] for r in read_csv(os.path.join(d, "path.csv"))])
    marks = read_csv(os.path.join(d, "marks.csv"))
    planes = meta["planes"]
    fig, axes = plt.subplots(1, len(planes), figsize=(5.2 * len(planes), 7.0))
    axes = np.atleast_1d(axes)
    present = set()
    for ax, pl in zip(axes, planes):
        w, h = pl["width"], pl["height"]
        img = np.fromfile(os.path.join(d, pl["file"]), dtype="<i2").reshape(h, w)
        present.update(int(v) for v in np.unique(img) if v >= 0)
        du, dv = np.array(pl["du_mm"], float), np.array(pl["dv_mm"], float)
        hu, hv = np.linalg.norm(du), np.linalg.norm(dv)
        eu, ev = du / hu, dv / hv
        o, c = np.array(pl["origin_mm"], float), np.array(pl["center_mm"], float)
        u0, v0 = (o - c) @ eu, (o - c) @ ev  # pixel (0, 0)'s centre in plane mm about the centre
        extent = [u0 - hu / 2, u0 + (w - 0.5) * hu, v0 - hv / 2, v0 + (h - 0.5) * hv]  # centre ± ½ pixel
        ax.set_facecolor("#f4f4f4")
        ax.imshow(np.ma.masked_less(img, 0), cmap=cmap, vmin=-0.5, vmax=len(colours) - 0.5, origin="lower", extent=extent,
                  interpolation="nearest", alpha=0.85)
        n = np.cross(eu, ev)
        if len(path):
            rel = path - c
            pu, pv, pd = rel @ eu, rel @ ev, rel @ n
            near = np.abs(pd) <= 2.0
            for k in range(len(path) - 1):
                ax.plot(pu[k:k + 2], pv[k:k + 2], color="k", lw=1.8 if near[k] and near[k + 1] else 1.2,
                        ls="-" if near[k] and near[k + 1] else "--")
        for m in marks:
            p = np.array([float(m["x_mm"]), float(m["y_mm"]), float(m["z_mm"])]) - c
            style = {"entry": ("v", "#2e86c1", 9), "target": ("*", "#f1c40f", 13), "closest": ("X", "#e74c3c", 9)}.get(m["kind"], ("o", "k", 6))
            ax.plot(p @ eu, p @ ev, style[0], color=style[1], mec="k", mew=0.6, ms=style[2])
            if m["kind"] == "closest" and m.get("note"):
                ax.annotate(m["note"], (p @ eu, p @ ev), fontsize=7, xytext=(0.03, 0.06), textcoords="axes fraction",
                            arrowprops=dict(arrowstyle="-", color="#e74c3c", lw=0.6),
                            bbox=dict(boxstyle="round,pad=0.2", fc="white", alpha=0.8))
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
        ax.set_aspect("equal")
        ax.set_title(pl["name"], fontsize=10)
        ax.set_xlabel("mm (in the plane, from the target)")
        # Edge letters from the plotted axis vectors.
        for txt, xy, ha, va in ((letters(-eu), (0.02, 0.5), "left", "center"), (letters(eu), (0.98, 0.5), "right", "center"),
                                (letters(-ev), (0.5, 0.02), "center", "bottom"), (letters(ev), (0.5, 0.98), "center", "top")):
            ax.text(*xy, txt, transform=ax.transAxes, ha=ha, va=va, fontsize=13, fontweight="bold", color="#1a5276")
    handles = [Patch(color=colours[i], label=f"{legend[i]['name']} ({legend[i]['class']}, {legend[i]['role']})") for i in sorted(present)]
    if len(path):
        handles.append(plt.Line2D([], [], color="k", lw=1.8, label="planned path (solid: within ±2 mm of the plane)"))
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.005), ncol=min(5, max(1, len(handles))), fontsize=7, frameon=False)
    fig.suptitle(f"{meta.get('title', '')}\nradiological convention ({meta.get('view', 'supine')} view): axial from the feet, "
                 "coronal from the front, sagittal anterior left; letters from the plotted axes", fontsize=9)
    fig.tight_layout(rect=(0, 0.21, 1, 0.93))
    fig.savefig(out, dpi=130)
    print(f"plot: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
