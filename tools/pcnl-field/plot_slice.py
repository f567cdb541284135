#!/usr/bin/env python3
"""Draw one slice of a pcnl guidance field: force magnitude as an image, force arrows, and the
demonstration paths projected onto the slice. Called by `pcnl-field plot`, which writes the
slice and the paths as CSV; run it directly only to restyle a plot."""
import argparse
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("slice_csv", help="rows: u_m,v_m,fu_n,fv_n,fmag_n (u fastest)")
    ap.add_argument("out_png")
    ap.add_argument("--paths", help="rows: demo,u_m,v_m", default=None)
    ap.add_argument("--title", default="guidance field")
    ap.add_argument("--labels", default="x,y", help="axis names of u,v")
    ap.add_argument("--stride", type=int, default=6, help="arrow every N nodes")
    ap.add_argument("--clamp", type=float, default=None,
                    help="the device clamp [N] (render.max_force_n): the colour scale and the arrows stop there")
    a = ap.parse_args()

    data = np.loadtxt(a.slice_csv, delimiter=",", skiprows=1, ndmin=2)
    if data.size == 0:
        print("plot_slice: empty slice", file=sys.stderr)
        return 1
    u, v, fu, fv, fm = data.T
    us, vs = np.unique(u), np.unique(v)
    nu, nv = len(us), len(vs)
    shape = (nv, nu)
    mag = fm.reshape(shape)
    # What the hand feels: the device clamps |F| at render.max_force_n, so the grid's far larger
    # values by the walls (hundreds of N) would only wash out the scale.
    clamp = a.clamp if a.clamp and a.clamp > 0 else None
    fig, ax = plt.subplots(figsize=(8, 7), dpi=120)
    extent = [us[0] * 1e3, us[-1] * 1e3, vs[0] * 1e3, vs[-1] * 1e3]
    im = ax.imshow(mag, origin="lower", extent=extent, cmap="viridis", aspect="equal", vmin=0, vmax=clamp)
    over = clamp is not None and float(np.max(mag)) > clamp
    label = "|F| at rest [N]" + (f", clipped at the device clamp {clamp:.3g} N" if clamp else "")
    fig.colorbar(im, ax=ax, label=label, extend="max" if over else "neither")
    if clamp:
        print(f"colour scale and arrows clipped at the device clamp {clamp:.3g} N (render.max_force_n)"
              + (f"; the grid's largest |F| is {float(np.max(mag)):.3g} N" if over else ""))
    s = max(1, a.stride)
    U = u.reshape(shape)[::s, ::s] * 1e3
    V = v.reshape(shape)[::s, ::s] * 1e3
    FU = fu.reshape(shape)[::s, ::s]
    FV = fv.reshape(shape)[::s, ::s]
    if clamp:  # arrows as the device renders them: the direction kept, the length clamped
        n = np.hypot(FU, FV)
        k = np.where(n > clamp, clamp / np.maximum(n, 1e-12), 1.0)
        FU, FV = FU * k, FV * k
    ax.quiver(U, V, FU, FV, color="white", alpha=0.8, angles="xy", scale_units="xy",
              scale=np.max(np.hypot(FU, FV)) / (s * (us[1] - us[0]) * 1e3 + 1e-12) if nu > 1 else 1)
    if a.paths:
        paths = {}
        with open(a.paths) as fh:
            rd = csv.reader(fh)
            next(rd, None)
            for row in rd:
                paths.setdefault(row[0], []).append((float(row[1]) * 1e3, float(row[2]) * 1e3))
        # one colour and dash per demonstration (from red: viridis has none), its end a star;
        # the dashes keep demonstrations that lie on each other apart
        colours = plt.get_cmap("tab10").colors
        dashes = ["-", "--", ":", "-."]
        for k, (name, pts) in enumerate(paths.items()):
            p = np.array(pts)
            col = colours[(k + 3) % len(colours)]
            ax.plot(p[:, 0], p[:, 1], dashes[k % len(dashes)], color=col, lw=max(2.4 - 0.5 * k, 1.0), label=name)
            ax.plot(p[-1, 0], p[-1, 1], "*", color=col, mec="k", mew=0.5, ms=11)
        if paths:
            ax.legend(loc="upper right", fontsize=7)
    lu, lv = a.labels.split(",")
    ax.set_xlabel(f"{lu} [mm]")
    ax.set_ylabel(f"{lv} [mm]")
    ax.set_title(a.title)
    fig.tight_layout()
    fig.savefig(a.out_png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
