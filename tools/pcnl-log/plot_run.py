#!/usr/bin/env python3
"""Plots of one pcnld run (called by `pcnl-log report --plot DIR`): the tool tip against the
planned route, the guidance force, the RCM deviation, and the phase timeline, as PNGs in DIR."""
import argparse, csv, os, sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit("plot_run.py: matplotlib is missing (apt-get install python3-matplotlib)")

PHASES = ["outside", "incision", "puncture", "navigation", "retraction"]
COLOURS = ["#bbbbbb", "#4c72b0", "#dd8452", "#55a868", "#c44e52"]
# pcnl-log writes the phase by name (src/telemetry/record.cpp's phase_name); its index here
PHASE_INDEX = {"none": 0, "incision": 1, "puncture": 2, "navigation": 3, "retraction": 4}
TEXT_COLUMNS = {"state", "phase", "interlocks"}  # names, for a person; the rest are numbers


def read(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return {}
    d = {k: [r[k] if k in TEXT_COLUMNS else float(r[k]) for r in rows] for k in rows[0]}
    if "phase" in d:
        d["phase"] = [PHASE_INDEX.get(p, 0) for p in d["phase"]]
    return d


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("ticks")
    ap.add_argument("out")
    ap.add_argument("--route")
    ap.add_argument("--stone")
    a = ap.parse_args()
    d = read(a.ticks)
    if not d:
        sys.exit("plot_run.py: no ticks in " + a.ticks)
    t = d["t_s"]
    t0 = t[0]
    t = [x - t0 for x in t]
    mm = lambda v: [x * 1e3 for x in v]
    route = read(a.route) if a.route else None
    stone = [float(x) for x in a.stone.split(",")] if a.stone else None
    written = []

    # tip path against the planned route, three views around the route
    from matplotlib.lines import Line2D
    fig, ax = plt.subplots(1, 3, figsize=(15, 5))
    keys = ["tip_x_m", "tip_y_m", "tip_z_m"]  # in ticks.csv and route.csv
    near = list(range(len(t)))
    if route:
        lo = [min(route[k]) - 0.015 for k in keys]
        hi = [max(route[k]) + 0.015 for k in keys]
        near = [n for n in near if all(lo[i] <= d[keys[i]][n] <= hi[i] for i in range(3))]
    handles = []
    for k, (i, j, name) in enumerate([(0, 1, "top (x, y)"), (0, 2, "side (x, z)"), (1, 2, "front (y, z)")]):
        if route:
            ax[k].plot(mm(route[keys[i]]), mm(route[keys[j]]), "-", color="#2ca02c", lw=4, alpha=0.35)
        for ph in range(1, 5):
            idx = [n for n in near if d["phase"][n] == ph]
            if idx:
                ax[k].plot([d[keys[i]][n] * 1e3 for n in idx], [d[keys[j]][n] * 1e3 for n in idx], ".", ms=1.2,
                           color=COLOURS[ph], rasterized=True)
        if stone:
            ax[k].plot([stone[i]], [stone[j]], "k*", ms=12)
        ax[k].set_title(name)
        ax[k].set_xlabel("xyz"[i] + " [mm]")
        ax[k].set_ylabel("xyz"[j] + " [mm]")
        ax[k].set_aspect("equal", adjustable="datalim")
        ax[k].grid(alpha=0.3)
    handles = [Line2D([], [], color="#2ca02c", lw=4, alpha=0.35, label="planned route")]
    handles += [Line2D([], [], color=COLOURS[p], marker=".", ls="", ms=8, label=PHASES[p]) for p in range(1, 5)]
    if stone:
        handles.append(Line2D([], [], color="k", marker="*", ls="", ms=10, label="stone"))
    ax[0].legend(handles=handles, fontsize=8)
    fig.suptitle("tool tip (estimated: the arm's kinematics plus the bending model inside the body) against the planned route")
    fig.tight_layout()
    written.append(os.path.join(a.out, "tip_path.png"))
    fig.savefig(written[-1], dpi=110)

    # guidance force
    fig, ax = plt.subplots(figsize=(12, 4))
    for key, c in (("f_x_n", "r"), ("f_y_n", "g"), ("f_z_n", "b")):
        ax.plot(t, d[key], c, lw=0.8, label=key[:3])
    norm = [(x * x + y * y + z * z) ** 0.5 for x, y, z in zip(d["f_x_n"], d["f_y_n"], d["f_z_n"])]
    ax.plot(t, norm, "k", lw=1.2, label="|F|")
    ax.set_xlabel("t [s]"); ax.set_ylabel("force on the handle [N], device frame")
    ax.set_title("guidance force rendered on the Falcon"); ax.grid(alpha=0.3); ax.legend()
    fig.tight_layout(); written.append(os.path.join(a.out, "forces.png")); fig.savefig(written[-1], dpi=110)

    # RCM deviation, tip error, path deviation
    fig, ax = plt.subplots(figsize=(12, 4))
    ax.plot(t, mm(d["rcm_deviation_m"]), "k", lw=1, label="RCM deviation")
    ax.plot(t, mm(d["tip_error_m"]), "r", lw=0.8, label="tip error (to its target)")
    ax.plot(t, mm(d["path_deviation_m"]), "b", lw=0.8, label="path deviation")
    ax.set_xlabel("t [s]"); ax.set_ylabel("[mm]"); ax.set_yscale("symlog", linthresh=0.01)
    ax.set_title("RCM deviation (interlock at 2 mm), tip error and path deviation"); ax.grid(alpha=0.3); ax.legend()
    fig.tight_layout(); written.append(os.path.join(a.out, "rcm.png")); fig.savefig(written[-1], dpi=110)

    # phase timeline with depth
    fig, ax = plt.subplots(2, 1, figsize=(12, 4.5), sharex=True, gridspec_kw={"height_ratios": [1, 3]})
    start = 0
    for n in range(1, len(t) + 1):
        if n == len(t) or d["phase"][n] != d["phase"][start]:
            ph = int(d["phase"][start])
            ax[0].axvspan(t[start], t[n - 1], color=COLOURS[ph], alpha=0.8)
            if t[n - 1] - t[start] > 0.03 * t[-1]:
                ax[0].text((t[start] + t[n - 1]) / 2, 0.5, PHASES[ph], ha="center", va="center", fontsize=9)
            start = n
    faults = [t[i] for i in range(len(t)) if int(d["flags"][i]) & (1 << 4)]
    if faults:
        ax[0].plot(faults, [0.1] * len(faults), "k|", ms=8)
    ax[0].set_yticks([]); ax[0].set_title("phase timeline")
    ax[1].plot(t, mm(d["depth_m"]), "k", lw=1)
    ax[1].set_ylabel("tip depth [mm]"); ax[1].set_xlabel("t [s]"); ax[1].grid(alpha=0.3)
    fig.tight_layout(); written.append(os.path.join(a.out, "timeline.png")); fig.savefig(written[-1], dpi=110)
    print("wrote " + ", ".join(written))


if __name__ == "__main__":
    main()
