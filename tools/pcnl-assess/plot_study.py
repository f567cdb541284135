#!/usr/bin/env python3
"""Plots of the pcnl-assess training study: learning curves per metric and group with error bars
(learning_curves.png), the last training trial against the retention trial per participant
(retention.png), and one guided and one unguided participant's tip paths against the planned
path (example_paths.png).

usage: plot_study.py DATA_DIR OUT_DIR [--scenario FILE]   (DATA_DIR holds trials.csv and paths.csv)"""
import argparse
import csv
import os
import statistics
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# the scenario's anatomy, shared with pcnl-log's tip plot (share/pcnl/pcnl-log/ when installed)
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "pcnl-log"))
from plot_anatomy import draw_anatomy, read_toml  # noqa: E402

COLOUR = {"guided": "#2980b9", "unguided": "#c0392b"}
# trials.csv's columns are SI, named with their unit (pcnl-assess's JSON keys); the plots scale
# them to the unit of their label.
METRICS = [("completion_s", "completion time [s]", 1.0), ("path_dev_mean_m", "mean path deviation [mm]", 1e3),
           ("rcm_rms_m", "RMS RCM deviation [µm]", 1e6), ("target_error_m", "target error [mm]", 1e3),
           ("log_dlj", "log dimensionless jerk", 1.0), ("mean_force_n", "mean guidance force [N]", 1.0)]


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def mean_sd(v):
    return (statistics.fmean(v), statistics.stdev(v) if len(v) > 1 else 0.0) if v else (float("nan"), 0.0)


def learning_curves(rows, out):
    n = max(int(r["trial"]) for r in rows)
    fig, axs = plt.subplots(2, 3, figsize=(14, 7.5))
    for ax, (key, label, scale) in zip(axs.flat, METRICS):
        for k, group in enumerate(("guided", "unguided")):
            xs, ms, sds = [], [], []
            for t in range(1, n + 1):
                v = [float(r[key]) * scale for r in rows if r["group"] == group and int(r["trial"]) == t]
                m, sd = mean_sd(v)
                xs.append(t + (0.5 if t == n else 0.0) + (k - 0.5) * 0.12)
                ms.append(m)
                sds.append(sd)
            ax.errorbar(xs[:-1], ms[:-1], yerr=sds[:-1], color=COLOUR[group], marker="o", capsize=3, lw=1.6, label=group)
            ax.errorbar(xs[-1:], ms[-1:], yerr=sds[-1:], color=COLOUR[group], marker="s", capsize=3, ls="none")
        ax.axvline(n - 0.25, color="#7f8c8d", lw=0.8, ls=":")
        ax.set_xticks(list(range(1, n)) + [n + 0.5])
        ax.set_xticklabels([str(t) for t in range(1, n)] + ["R"])
        ax.set_xlabel("training trial (R: retention, no guidance)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axs[0][0].legend(fontsize=8)
    fig.suptitle("Learning curves: mean ± sd per group")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "learning_curves.png"), dpi=100)
    plt.close(fig)


def retention(rows, out):
    n = max(int(r["trial"]) for r in rows)
    fig, axs = plt.subplots(2, 3, figsize=(14, 7.5))
    for ax, (key, label, scale) in zip(axs.flat, METRICS):
        for k, group in enumerate(("guided", "unguided")):
            for j, t in enumerate((n - 1, n)):
                v = [float(r[key]) * scale for r in rows if r["group"] == group and int(r["trial"]) == t]
                x = k * 2.5 + j
                ax.scatter([x + 0.06 * (i - len(v) / 2) for i in range(len(v))], v, s=14, color=COLOUR[group],
                           alpha=0.45 if j == 0 else 0.9)
                m, sd = mean_sd(v)
                ax.errorbar([x + 0.35], [m], yerr=[sd], color=COLOUR[group], marker="D", capsize=4)
        ax.set_xticks([0, 1, 2.5, 3.5])
        ax.set_xticklabels([f"guided\ntrial {n - 1}", "guided\nretention", f"unguided\ntrial {n - 1}", "unguided\nretention"],
                           fontsize=8)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle("Last training trial and retention trial (no guidance for anyone), per participant")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "retention.png"), dpi=100)
    plt.close(fig)


def example_paths(paths, out, scen):
    fig, axs = plt.subplots(1, 2, figsize=(12, 6.5))
    views = [("y_mm", "z_mm", "front view (y, z)"), ("x_mm", "z_mm", "side view (x, z)")]
    series = {}
    for r in paths:
        series.setdefault((r["kind"], r["trial"]), []).append(r)
    for ax, (a, b, title) in zip(axs, views):
        xs = [float(p[a]) for p in paths]
        zs = [float(p[b]) for p in paths]
        draw_anatomy(ax, scen, "xyz".index(a[0]), "xyz".index(b[0]), names=True)
        ax.set_xlim(min(xs) - 20, max(xs) + 20)  # the paths and what is around them, not the whole body
        ax.set_ylim(min(zs) - 15, max(zs) + 15)
        for (kind, trial), pts in sorted(series.items()):
            if kind == "planned":
                ax.plot([float(p[a]) for p in pts], [float(p[b]) for p in pts], color="k", lw=2.2, label="planned path")
                continue
            ls = "-" if trial != "retention" else "--"
            name = f"{kind}, trial {trial}" if trial != "retention" else f"{kind}, retention"
            ax.plot([float(p[a]) for p in pts], [float(p[b]) for p in pts], color=COLOUR.get(kind, "g"), ls=ls, lw=1.0,
                    label=name)
        ax.set_xlabel(a.replace("_mm", " [mm]"))
        ax.set_ylabel("z [mm]")
        ax.set_title(title)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    handles, labels = axs[0].get_legend_handles_labels()
    if scen:
        from matplotlib.lines import Line2D
        handles += [Line2D([], [], color="#2e86c1", lw=1.6, ls="--"), Line2D([], [], color="#2e86c1", marker="v", ls="",
                                                                             mec="k")]
        labels += ["skin patch", "entry"]
    fig.legend(handles, labels, fontsize=8, loc="lower center", ncol=4)
    fig.suptitle("Tip paths of one guided and one unguided novice against the planned path, in the scenario")
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(os.path.join(out, "example_paths.png"), dpi=100)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("data")
    ap.add_argument("out")
    ap.add_argument("--scenario", help="the study's scenario TOML: its anatomy, skin and entry under the tip paths")
    a = ap.parse_args()
    rows = read(os.path.join(a.data, "trials.csv"))
    learning_curves(rows, a.out)
    retention(rows, a.out)
    example_paths(read(os.path.join(a.data, "paths.csv")), a.out, read_toml(a.scenario, "anatomy on the tip paths"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
