#!/usr/bin/env python3
"""Plots of pcnl-register.

usage: plot_register.py pivot|points|montecarlo DATA_DIR OUT_DIR
  pivot       DATA_DIR/pivot.csv, pivot_limits.csv -> OUT_DIR/pivot_residuals.png
  points      DATA_DIR/fiducials.csv, points_summary.csv, tre_map.csv
              -> OUT_DIR/fiducials.png, OUT_DIR/tre_map.png
  montecarlo  DATA_DIR/mc_samples.csv, mc_summary.csv
              -> OUT_DIR/mc_tre_histogram.png, OUT_DIR/mc_fre_tre.png
  predict     DATA_DIR/predict_fiducials.csv, predict_points.csv, predict_summary.csv,
              predict_map.csv[, predict_path.csv]
              -> OUT_DIR/predict_tre_target<k>.png (k = 1, 2, ... over the targets),
                 OUT_DIR/predict_tre_path.png (with a path)
Every length is in mm, as pcnl-register writes it."""
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def number(text):
    return float(text) if text not in ("", "null") else math.nan


def pivot(data, out):
    rows = read(os.path.join(data, "pivot.csv"))
    lim = read(os.path.join(data, "pivot_limits.csv"))[0]
    poses = [int(r["pose"]) for r in rows]
    res = [number(r["residual_mm"]) for r in rows]
    loo = [number(r["loo_mm"]) for r in rows]
    fig, ax = plt.subplots(figsize=(8, 4.5))
    w = 0.38
    ax.bar([p - w / 2 for p in poses], res, w, label="residual |R·t + p − divot|", color="#2e86c1")
    ax.bar([p + w / 2 for p in poses], loo, w, label="leave-one-out deviation", color="#f5b041")
    ax.axhline(number(lim["max_rms_mm"]), color="#c0392b", ls="--", lw=1.2,
               label=f"max RMS residual {number(lim['max_rms_mm']):g} mm")
    ax.axhline(number(lim["max_mm"]), color="#7b241c", ls="-", lw=1.2,
               label=f"max residual (any pose) {number(lim['max_mm']):g} mm")
    ax.axhline(number(lim["rms_mm"]), color="#1e8449", ls=":", lw=1.5,
               label=f"RMS residual of this fit {number(lim['rms_mm']):.3f} mm")
    for r in rows:
        if r["outlier"] == "1":
            p = int(r["pose"])
            ax.annotate("stands apart", (p + w / 2, number(r["loo_mm"])), xytext=(0, 6), textcoords="offset points",
                        ha="center", fontsize=8, color="#7b241c")
    ax.set_xticks(poses)
    ax.set_xlabel("pose")
    ax.set_ylabel("mm")
    ax.set_title(f"Pivot calibration: residual per pose ({lim['status']})")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_ylim(0, max([number(lim["max_mm"])] + [v for v in res + loo if not math.isnan(v)]) * 1.25)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "pivot_residuals.png"), dpi=110)


def points(data, out):
    fid = read(os.path.join(data, "fiducials.csv"))
    s = read(os.path.join(data, "points_summary.csv"))[0]
    names = [r["name"] for r in fid]
    x = list(range(len(names)))
    fre = [number(r["fre_mm"]) for r in fid]
    fre_exp = [number(r["fre_expected_mm"]) for r in fid]
    loo = [number(r["loo_mm"]) for r in fid]
    loo_exp = [number(r["loo_expected_mm"]) for r in fid]
    factor, loo_min = number(s["loo_factor"]), number(s["loo_min_mm"])

    fig, ax = plt.subplots(figsize=(max(6, 1.1 * len(names) + 3), 4.8))
    w = 0.38
    ax.bar([i - w / 2 for i in x], fre, w, color="#2e86c1", label="residual (FRE of the fiducial)")
    ax.bar([i + w / 2 for i in x], loo, w, color="#f5b041", label="leave-one-out error")
    for i in x:
        if not math.isnan(fre_exp[i]):
            ax.plot([i - w, i], [fre_exp[i]] * 2, color="#154360", lw=2,
                    label="expected residual √(FLE² − TRE²)" if i == 0 else None)
        if not math.isnan(loo_exp[i]):
            top = max(factor * loo_exp[i], loo_min)
            ax.fill_between([i, i + w], [loo_exp[i]] * 2, [top] * 2, color="#f5b041", alpha=0.25,
                            label=f"leave-one-out band: expected to the flag threshold max({factor:g}× expected, {loo_min:g} mm)"
                            if i == 0 else None)
            ax.plot([i, i + w], [loo_exp[i]] * 2, color="#935116", lw=2,
                    label="expected leave-one-out √(TRE₋ₖ² + FLE²)" if i == 0 else None)
    ax.axhline(number(s["max_fre_point_mm"]), color="#c0392b", ls="--", lw=1.2,
               label=f"max residual of one fiducial {number(s['max_fre_point_mm']):g} mm")
    ax.set_xticks(x)
    ax.set_xticklabels(names, rotation=30 if len(names) > 6 else 0)
    ax.set_ylabel("mm")
    ax.set_title(f"Registration: per-fiducial errors ({s['status']}, FLE {number(s['fle_mm']):g} mm)")
    ax.legend(fontsize=7, loc="upper left")
    vals = [v for v in fre + loo + [number(s["max_fre_point_mm"])] if not math.isnan(v)]
    ax.set_ylim(0, max(vals) * 1.45)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "fiducials.png"), dpi=110)

    grid = read(os.path.join(data, "tre_map.csv"))
    tx, ty, tz = (number(s[k]) for k in ("x_mm", "y_mm", "z_mm"))
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.2))
    planes = [("xy", 0, 1, f"plane z = {tz:g} mm (through the {s['target']})", "x [mm]", "y [mm]"),
              ("xz", 0, 2, f"plane y = {ty:g} mm (through the {s['target']})", "x [mm]", "z [mm]")]
    limit = number(s["max_tre_mm"])
    for ax, (plane, ia, ib, title, la, lb) in zip(axes, planes):
        a_vals, b_vals, z = grid_of([r for r in grid if r["plane"] == plane])
        m = ax.pcolormesh(a_vals, b_vals, z, shading="auto", cmap="viridis")
        cs = ax.contour(a_vals, b_vals, z, colors="white", linewidths=0.6, alpha=0.8)
        ax.clabel(cs, fontsize=7, fmt="%.2f")
        if any(v >= limit for row in z for v in row if not math.isnan(v)):
            ax.contour(a_vals, b_vals, z, levels=[limit], colors="#e74c3c", linewidths=1.5)
        fig.colorbar(m, ax=ax, label="predicted TRE [mm]")
        coords = [(number(r["x_mm"]), number(r["y_mm"]), number(r["z_mm"])) for r in fid]
        ax.scatter([c[ia] for c in coords], [c[ib] for c in coords], marker="^", s=60, color="#f5b041",
                   edgecolor="black", zorder=3, label="fiducials (projected)")
        spots = {}  # fiducials that project onto one spot share one label
        for name, c in zip(names, coords):
            spots.setdefault((round(c[ia], 1), round(c[ib], 1)), []).append(name)
        for (a, b), here in spots.items():
            ax.annotate(", ".join(here), (a, b), xytext=(4, 4), textcoords="offset points", fontsize=7, color="white")
        t = (tx, ty, tz)
        ax.scatter([t[ia]], [t[ib]], marker="*", s=160, color="#e74c3c", edgecolor="white", zorder=4,
                   label=f"{s['target']}: {number(s['tre_mm']):.3f} mm")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel(la)
        ax.set_ylabel(lb)
        ax.set_aspect("equal")
        ax.legend(fontsize=7, loc="lower right")
    fig.suptitle(f"Predicted TRE (Fitzpatrick eq. 46, FLE {number(s['fle_mm']):g} mm), image frame")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "tre_map.png"), dpi=110)


def grid_of(cells):
    """a, b axes and z[b][a] of one plane's rows (a_mm, b_mm, tre_mm)."""
    a_vals = sorted({number(r["a_mm"]) for r in cells})
    b_vals = sorted({number(r["b_mm"]) for r in cells})
    z = [[math.nan] * len(a_vals) for _ in b_vals]
    ai = {v: i for i, v in enumerate(a_vals)}
    bi = {v: i for i, v in enumerate(b_vals)}
    for r in cells:
        z[bi[number(r["b_mm"])]][ai[number(r["a_mm"])]] = number(r["tre_mm"])
    return a_vals, b_vals, z


def predict(data, out):
    fid = read(os.path.join(data, "predict_fiducials.csv"))
    pts = read(os.path.join(data, "predict_points.csv"))
    s = read(os.path.join(data, "predict_summary.csv"))[0]
    grid = read(os.path.join(data, "predict_map.csv"))
    path_file = os.path.join(data, "predict_path.csv")
    path = read(path_file) if os.path.exists(path_file) else []
    fle, limit = number(s["fle_mm"]), number(s["max_tre_mm"])
    targets = [p for p in pts if p["kind"] == "target"]
    entries = [p for p in pts if p["kind"] == "entry"]
    xyz = lambda r: (number(r["x_mm"]), number(r["y_mm"]), number(r["z_mm"]))  # noqa: E731
    for k, t in enumerate(targets, start=1):
        tx, ty, tz = xyz(t)
        fig, axes = plt.subplots(1, 2, figsize=(13, 6.4))
        planes = [("xy", 0, 1, f"plane z = {tz:g} mm", "x [mm]", "y [mm]"),
                  ("xz", 0, 2, f"plane y = {ty:g} mm", "x [mm]", "z [mm]")]
        for ax, (plane, ia, ib, title, la, lb) in zip(axes, planes):
            a_vals, b_vals, z = grid_of([r for r in grid if r["index"] == t["index"] and r["plane"] == plane])
            m = ax.pcolormesh(a_vals, b_vals, z, shading="auto", cmap="viridis")
            cs = ax.contour(a_vals, b_vals, z, colors="white", linewidths=0.6, alpha=0.85)
            ax.clabel(cs, fontsize=7, fmt="%.2f")
            if any(v >= limit for row in z for v in row if not math.isnan(v)):
                ax.contour(a_vals, b_vals, z, levels=[limit], colors="#e74c3c", linewidths=1.5)
            fig.colorbar(m, ax=ax, label="predicted TRE [mm]")
            groups = [("used", lambda r: r["role"] == "fit" and r["used"] == "1", "^", "#f5b041", "fit fiducials used"),
                      ("left", lambda r: r["role"] == "fit" and r["used"] != "1", "^", "none", "fit fiducials left out"),
                      ("check", lambda r: r["role"] == "check", "s", "#5dade2", "check fiducials")]
            for _, keep, marker, face, label in groups:
                sel = [xyz(r) for r in fid if keep(r)]
                if sel:
                    ax.scatter([c[ia] for c in sel], [c[ib] for c in sel], marker=marker, s=60, facecolors=face,
                               edgecolors="black" if face != "none" else "#f5b041", linewidths=1.4, zorder=3, label=label)
            spots = {}
            for r in fid:
                c = xyz(r)
                spots.setdefault((round(c[ia], 1), round(c[ib], 1)), []).append(r["name"])
            for (a, b), here in spots.items():
                ax.annotate(", ".join(here), (a, b), xytext=(4, 4), textcoords="offset points", fontsize=7, color="white",
                            rotation=25)
            if path:
                ax.plot([xyz(r)[ia] for r in path], [xyz(r)[ib] for r in path], color="#ec7063", lw=1.6, label="path (projected)")
            if entries:
                ax.scatter([xyz(e)[ia] for e in entries], [xyz(e)[ib] for e in entries], marker="o", s=40, color="white",
                           edgecolor="black", zorder=4, label="entries")
            ax.scatter([(tx, ty, tz)[ia]], [(tx, ty, tz)[ib]], marker="*", s=180, color="#e74c3c", edgecolor="white", zorder=5,
                       label=f"{t['name']}: {number(t['tre_mm']):.3f} mm")
            ax.set_title(f"{title} (through {t['name']})", fontsize=10)
            ax.set_xlabel(la)
            ax.set_ylabel(lb)
            ax.set_aspect("equal")
            ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3, frameon=False)
        fig.suptitle(f"Predicted TRE (eq. 46, FLE {fle:g} mm, {s['fiducials']} of {s['candidates']} fit fiducials), "
                     f"scenario frame — {s['status']}")
        fig.tight_layout()
        fig.savefig(os.path.join(out, f"predict_tre_target{k}.png"), dpi=110)
        plt.close(fig)
    if path:
        fig, ax = plt.subplots(figsize=(8, 4.5))
        sv = [number(r["s_mm"]) for r in path]
        tre = [number(r["tre_mm"]) for r in path]
        ax.plot(sv, tre, color="#2e86c1", lw=2, label="predicted TRE along the path")
        worst = max(range(len(tre)), key=lambda i: tre[i])
        ax.scatter([sv[worst]], [tre[worst]], color="#c0392b", zorder=3, label=f"max {tre[worst]:.3f} mm at {sv[worst]:.1f} mm")
        if limit <= 2 * max(tre):  # on the scale of the curve
            ax.axhline(limit, color="#c0392b", ls="--", lw=1.2, label=f"max_predicted_tre_mm {limit:g} mm")
            ax.set_ylim(0, max(max(tre), limit) * 1.15)
        else:  # far above: the curve would be a flat line under it
            ax.set_ylim(0, max(tre) * 1.4)
            ax.text(0.01, 0.97, f"max_predicted_tre_mm {limit:g} mm (off the scale, {limit / max(tre):.1f}× the max)",
                    transform=ax.transAxes, va="top", fontsize=8, color="#c0392b")
        ax.set_xlabel("arc length from the entry [mm]")
        ax.set_ylabel("predicted TRE [mm]")
        ax.set_title(f"Predicted TRE along the path (FLE {fle:g} mm)")
        ax.legend(fontsize=8, loc="lower right")
        fig.tight_layout()
        fig.savefig(os.path.join(out, "predict_tre_path.png"), dpi=110)
        plt.close(fig)


def montecarlo(data, out):
    samples = read(os.path.join(data, "mc_samples.csv"))
    summary = read(os.path.join(data, "mc_summary.csv"))
    layouts = [r["layout"] for r in summary]
    cols = min(2, len(layouts))
    rows = (len(layouts) + cols - 1) // cols
    for kind in ("hist", "scatter"):
        fig, axes = plt.subplots(rows, cols, figsize=(6 * cols, 4.2 * rows), squeeze=False)
        for k, row in enumerate(summary):
            ax = axes[k // cols][k % cols]
            mine = [r for r in samples if r["layout"] == row["layout"]]
            tre = [number(r["tre_mm"]) for r in mine]
            fre = [number(r["fre_mm"]) for r in mine]
            if kind == "hist":
                ax.hist(tre, bins=40, color="#2e86c1", alpha=0.8)
                ax.axvline(number(row["expected_tre_mm"]), color="#c0392b", lw=2,
                           label=f"predicted RMS (eq. 46) {number(row['expected_tre_mm']):.4f} mm")
                ax.axvline(number(row["observed_tre_mm"]), color="#1e8449", lw=2, ls="--",
                           label=f"observed RMS {number(row['observed_tre_mm']):.4f} mm")
                ax.set_xlabel("TRE at the target [mm]")
                ax.set_ylabel("trials")
            else:
                ax.scatter(fre, tre, s=5, alpha=0.4, color="#2e86c1")
                ax.axvline(number(row["expected_fre_mm"]), color="#c0392b", lw=1.2, ls="--",
                           label=f"√(1 − 2/N)·FLE {number(row['expected_fre_mm']):.4f} mm")
                ax.set_xlabel("RMS FRE [mm]")
                ax.set_ylabel("TRE at the target [mm]")
                ax.text(0.98, 0.95, f"ρ = {number(row['rho']):.3f}", transform=ax.transAxes, ha="right", va="top")
            ax.set_title(f"{row['layout']} (N = {row['n']}, {len(mine)} trials)", fontsize=10)
            ax.legend(fontsize=7, loc="upper right" if kind == "hist" else "upper left")
        for k in range(len(summary), rows * cols):
            axes[k // cols][k % cols].axis("off")
        fig.suptitle("Monte Carlo: TRE at the target against the prediction" if kind == "hist"
                     else "Monte Carlo: FRE says nothing of TRE")
        fig.tight_layout()
        fig.savefig(os.path.join(out, "mc_tre_histogram.png" if kind == "hist" else "mc_fre_tre.png"), dpi=110)


def main():
    if len(sys.argv) != 4 or sys.argv[1] not in ("pivot", "points", "montecarlo", "predict"):
        sys.stderr.write(__doc__)
        return 2
    kind, data, out = sys.argv[1:]
    os.makedirs(out, exist_ok=True)
    {"pivot": pivot, "points": points, "montecarlo": montecarlo, "predict": predict}[kind](data, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
