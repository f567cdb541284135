#!/usr/bin/env python3
"""Plots of one pcnld run (called by `pcnl-log report --plot DIR`), as PNGs in DIR:
tip_path.png  the tool tip against the planned route, over the scenario's anatomy, skin and entry;
forces.png    the guidance force, its magnitude against the safety clamp and the device clamp;
rcm.png       RCM deviation against its interlock limit, tip error, path deviation (one per axis);
timeline.png  the phases, the interlock trips and the tip depth.
Every time plot carries the phases as bands. Limits are read from the run's safety config
(--safety, safety.toml; the device clamp from field.toml beside it), the anatomy from its scenario
(--scenario): none is written here."""
import argparse
import csv
import os
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    import numpy as np
except ImportError:
    sys.exit("plot_run.py: matplotlib or numpy is missing (apt-get install python3-matplotlib)")
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from plot_anatomy import CLASS_COLOURS, base_from_image, draw_anatomy, mapped, read_toml, skin_outline  # noqa: E402

PHASES = ["outside", "incision", "puncture", "navigation", "retraction"]
COLOURS = ["#bbbbbb", "#4c72b0", "#dd8452", "#55a868", "#c44e52"]
# pcnl-log writes the phase by name (src/telemetry/record.cpp's phase_name); its index here
PHASE_INDEX = {"none": 0, "incision": 1, "puncture": 2, "navigation": 3, "retraction": 4}
TEXT_COLUMNS = {"state", "phase", "interlocks"}  # names, for a person; the rest are numbers
LIMIT = dict(color="#c0392b", lw=1.2, ls="--")  # every limit line
DEVICE_LIMIT = dict(color="#7f8c8d", lw=1.2, ls=":")  # a device's own clamp, beyond the safety limit
FAULT_BIT, INSIDE_BIT = 1 << 4, 1 << 5  # src/telemetry/record.hpp kFault, kInside
VIEWS = [(0, 1, "top (x, y)"), (0, 2, "side (x, z)"), (1, 2, "front (y, z)")]


def read(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return {}
    d = {k: ([r[k] for r in rows] if k in TEXT_COLUMNS else np.array([float(r[k]) for r in rows])) for k in rows[0]}
    if "phase" in d:
        d["phase"] = np.array([PHASE_INDEX.get(p, 0) for p in d["phase"]])
    return d


# ------------------------------------------------------------------ time plots
def phase_segments(t, phase):
    """(start, end, phase) runs of equal phase."""
    cut = np.flatnonzero(np.diff(phase)) + 1
    starts = np.concatenate(([0], cut))
    ends = np.concatenate((cut, [len(t)]))
    return [(t[a], t[min(b, len(t) - 1)], int(phase[a])) for a, b in zip(starts, ends)]


def phase_bands(ax, segs):
    for a, b, ph in segs:
        if ph:
            ax.axvspan(a, b, color=COLOURS[ph], alpha=0.13, lw=0)


def phase_handles():
    return [Patch(color=COLOURS[p], alpha=0.35, label=PHASES[p]) for p in range(1, 5)]


def limit_line(ax, value, label, style=LIMIT):
    ax.axhline(value, **style)
    ax.text(1.0, value, f" {label}", transform=ax.get_yaxis_transform(), color=style["color"], fontsize=8, va="center",
            ha="left", clip_on=False)


def finish(fig, path, written, rect=(0, 0, 1, 1)):
    fig.tight_layout(rect=rect)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)


def fmt(v):
    """A limit as a person reads it: 2 mm, 0.5 mm, 3 N."""
    return f"{v:.3g}"


def time_figure(t, segs, rows, title, path, written):
    """One axis per (label, series, limit, limit label) row, shared time, phase bands on each; a row's
    limit may also be a list of (value, label, line style) for several lines (the highest sets the scale)."""
    fig, axs = plt.subplots(len(rows), 1, figsize=(12, 2.3 * len(rows) + 0.6), sharex=True, squeeze=False)
    for ax, (ylabel, series, limit, llabel) in zip(axs[:, 0], rows):
        phase_bands(ax, segs)
        for y, style in series:
            ax.plot(t, y, **style)
        lines = limit if isinstance(limit, list) else ([(limit, llabel, LIMIT)] if limit is not None else [])
        for value, label, style in lines:
            limit_line(ax, value, label, style)
        if lines:
            highest = max(v for v, _, _ in lines)
            top = max(float(np.nanmax(y)) for y, _ in series) if series else highest
            ax.set_ylim(bottom=min(0, *(float(np.nanmin(y)) for y, _ in series)), top=max(1.2 * highest, 1.05 * top))
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        if any("label" in st for _, st in series):
            ax.legend(loc="upper left", fontsize=8)
    axs[-1, 0].set_xlabel("t [s] from the start of the log")
    axs[0, 0].legend(handles=phase_handles() + axs[0, 0].get_legend_handles_labels()[0], loc="upper left", fontsize=8,
                     ncol=5)
    fig.suptitle(title)
    finish(fig, path, written)


def tip_path(d, route, stone, scen, out, written, T=None):
    keys = ["tip_x_m", "tip_y_m", "tip_z_m"]  # in ticks.csv and route.csv
    tip = np.stack([d[k] * 1e3 for k in keys], axis=1)
    # the region to show: the anatomy and the route, not the approach from the arm's home
    boxes = [mapped(e["position_mm"], T) for e in scen.get("entry", [])] + [
        mapped(t["position_mm"], T) for t in scen.get("target", []) if "position_mm" in t]  # not a voxel-derived one
    if "center_mm" in scen.get("skin", {}):  # an imaged scenario's skin comes from its images
        boxes += [mapped(p, T) for p in skin_outline(scen["skin"])]
    if route:
        boxes += list(np.stack([route[k] * 1e3 for k in keys], axis=1))
    if not boxes:
        boxes = list(tip[d["phase"] > 0]) or list(tip)
    lo, hi = np.min(boxes, axis=0) - 25, np.max(boxes, axis=0) + 25
    near = np.all((tip >= lo) & (tip <= hi), axis=1)
    fig, ax = plt.subplots(1, 3, figsize=(17, 6))
    for k, (i, j, name) in enumerate(VIEWS):
        draw_anatomy(ax[k], scen, i, j, names=(k == 1), T=T)
        if route:
            ax[k].plot(route[keys[i]] * 1e3, route[keys[j]] * 1e3, "-", color="#2ca02c", lw=4, alpha=0.4)
        for ph in range(0, 5):
            idx = near & (d["phase"] == ph)
            if idx.any():
                ax[k].plot(tip[idx, i], tip[idx, j], ".", ms=1.2, color=COLOURS[ph], rasterized=True)
        if stone:
            ax[k].plot([stone[i]], [stone[j]], "k*", ms=13, mfc="none")
        ax[k].set_xlim(lo[i], hi[i])
        ax[k].set_ylim(lo[j], hi[j])
        ax[k].set_title(name)
        ax[k].set_xlabel("xyz"[i] + " [mm]")
        ax[k].set_ylabel("xyz"[j] + " [mm]")
        ax[k].set_aspect("equal", adjustable="datalim")
        ax[k].grid(alpha=0.3)
    handles = [Line2D([], [], color="#2ca02c", lw=4, alpha=0.4, label="planned route")]
    handles += [Line2D([], [], color=COLOURS[p], marker=".", ls="", ms=8, label="tip, " + PHASES[p]) for p in range(5)]
    if scen:
        handles += [Line2D([], [], color="#2e86c1", lw=1.6, ls="--", label="skin patch"),
                    Line2D([], [], color="#2e86c1", marker="v", ls="", mec="k", label="entry")]
        handles += [Patch(color=c, alpha=0.4, label=k.replace("_", " ")) for k, c in CLASS_COLOURS.items()]
    if stone:
        handles.append(Line2D([], [], color="k", marker="*", mfc="none", ls="", ms=10, label="stone (the plan's target)"))
    fig.legend(handles=handles, fontsize=8, loc="lower center", ncol=len(handles) // 2 + 1)
    fig.suptitle("tool tip (the arm's kinematics plus the bending model inside the body) against the planned route, "
                 "base frame")
    finish(fig, os.path.join(out, "tip_path.png"), written, rect=(0, 0.1, 1, 1))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("ticks")
    ap.add_argument("out")
    ap.add_argument("--route", help="pcnld --route-out CSV")
    ap.add_argument("--stone", help="X,Y,Z in mm")
    ap.add_argument("--scenario", help="the run's scenario TOML: its anatomy, skin and entries on the tip plot")
    ap.add_argument("--safety", help="the run's safety.toml: its limits drawn as lines")
    ap.add_argument("--registration", help="the run's registration file: an image-frame scenario drawn in the base frame")
    a = ap.parse_args()
    d = read(a.ticks)
    if not d:
        sys.exit("plot_run.py: no ticks in " + a.ticks)
    t = d["t_s"] - d["t_s"][0]
    route = read(a.route) if a.route else None
    stone = [float(x) for x in a.stone.split(",")] if a.stone else None
    scen = read_toml(a.scenario, "anatomy on the tip plot")
    T = base_from_image(read_toml(a.registration, "registration of the anatomy")) if a.registration else None
    if scen.get("frame", {}).get("name") == "image" and T is None:
        print(f"plot_run.py: {a.scenario} is in the image frame and no --registration places it: the anatomy is drawn "
              "where the image puts it, not where the robot found it", file=sys.stderr)
    safety = read_toml(a.safety, "limit lines")
    rcm_limit = safety.get("rcm", {}).get("max_deviation_mm")
    force_limit = safety.get("force", {}).get("guidance_max_n")
    # the device clamp of the field's lookup, in field.toml beside the safety config
    field_cfg = os.path.join(os.path.dirname(a.safety), "field.toml") if a.safety else None
    device_clamp = read_toml(field_cfg, "device clamp line").get("render", {}).get("max_force_n") if field_cfg and \
        os.path.exists(field_cfg) else None
    drawn = [f"RCM deviation {fmt(rcm_limit)} mm (rcm.max_deviation_mm)" if rcm_limit is not None else None,
             f"force clamp {fmt(force_limit)} N (force.guidance_max_n)" if force_limit is not None else None,
             f"device clamp {fmt(device_clamp)} N ({field_cfg} render.max_force_n)" if device_clamp is not None else None]
    drawn = [x for x in drawn if x]
    print(f"limits drawn from {a.safety}: " + ", ".join(drawn) if drawn else "no limit lines (no --safety limits)")
    if scen:
        print(f"anatomy of {a.scenario}{' (placed by ' + a.registration + ')' if T is not None else ''}: {len(scen.get('structure', []))} structures, the skin patch, "
              f"{len(scen.get('entry', []))} entries")
    segs = phase_segments(t, d["phase"])
    # path deviation means something once the tool is on its route: through the entry point or
    # past the incision (the incision phase is the approach from wherever the arm was)
    on_route = (d["phase"] >= 2) | ((d["flags"].astype(int) & INSIDE_BIT) != 0)
    masked = lambda v: np.where(on_route, v, np.nan)
    written = []

    tip_path(d, route, stone, scen, a.out, written, T)

    fmag = np.sqrt(d["f_x_n"] ** 2 + d["f_y_n"] ** 2 + d["f_z_n"] ** 2)
    force_lines = ([(force_limit, f"safety clamp {fmt(force_limit)} N (interlock)", LIMIT)] if force_limit is not None
                   else []) + ([(device_clamp, f"device clamp {fmt(device_clamp)} N (the Falcon's, field.toml)", DEVICE_LIMIT)]
                               if device_clamp is not None else [])
    time_figure(t, segs, [
        ("|F| [N]", [(fmag, dict(color="k", lw=1.0))], force_lines, None),
        ("F components [N]", [(d[k], dict(color=c, lw=0.8, label=k[0] + "_" + k[2])) for k, c in
                              (("f_x_n", "#c0392b"), ("f_y_n", "#27ae60"), ("f_z_n", "#2980b9"))], None, None),
    ], "guidance force rendered on the Falcon (device frame)", os.path.join(a.out, "forces.png"), written)

    time_figure(t, segs, [
        ("RCM deviation [mm]", [(d["rcm_deviation_m"] * 1e3, dict(color="k", lw=1.0))], rcm_limit,
         f"interlock {fmt(rcm_limit)} mm" if rcm_limit is not None else None),
        ("tip error [mm]", [(d["tip_error_m"] * 1e3, dict(color="#c0392b", lw=0.8))], None, None),
        ("path deviation [mm]", [(masked(d["path_deviation_m"] * 1e3), dict(color="#2980b9", lw=0.8))], None, None),
    ], "RCM deviation (shaft to the entry point), tip error (to its target), path deviation (to the route, from "
       "the puncture on)", os.path.join(a.out, "rcm.png"), written)

    # phases by name, the trips, and the depth
    fig, ax = plt.subplots(2, 1, figsize=(12, 4.8), sharex=True, gridspec_kw={"height_ratios": [1, 3]})
    for s, e, ph in segs:
        ax[0].axvspan(s, e, color=COLOURS[ph], alpha=0.8, lw=0)
        if e - s > 0.03 * t[-1]:
            ax[0].text((s + e) / 2, 0.5, PHASES[ph], ha="center", va="center", fontsize=9)
    faults = t[(d["flags"].astype(int) & FAULT_BIT) != 0]
    if len(faults):
        ax[0].plot(faults, np.full(len(faults), 0.1), "k|", ms=8)
    trips = [(t[n], d["interlocks"][n]) for n in range(1, len(t)) if d["interlocks"][n] and
             d["interlocks"][n] != d["interlocks"][n - 1]]
    for when, names in trips:  # each newly latched set of interlocks, by name
        for a_ in ax:
            a_.axvline(when, **LIMIT)
        ax[1].text(when, 1.0, " " + names, transform=ax[1].get_xaxis_transform(), color=LIMIT["color"], fontsize=7,
                   rotation=90, va="top", ha="right")
    ax[0].set_yticks([])
    ax[0].set_title("phases" + (" (black ticks: in Fault; red lines: interlocks latched)" if len(faults) or trips else
                                ", no interlock tripped"))
    phase_bands(ax[1], segs)
    ax[1].plot(t, d["depth_m"] * 1e3, "k", lw=1)
    ax[1].axhline(0, color="#2e86c1", lw=1, ls="--")
    ax[1].text(0, 0, " skin", color="#2e86c1", fontsize=8, va="bottom")
    ax[1].set_ylabel("tip depth below the skin [mm]")
    ax[1].set_xlabel("t [s] from the start of the log")
    ax[1].grid(alpha=0.3)
    finish(fig, os.path.join(a.out, "timeline.png"), written)
    print("wrote " + ", ".join(written))


if __name__ == "__main__":
    main()
