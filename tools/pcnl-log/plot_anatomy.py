"""The anatomy of a pcnl scenario (config/scenarios/*.toml) drawn in a plot's view: each
structure's outline (the support points over the view plane's directions, as
tools/pcnl-plan/plots.cpp draws them from src/safety's regions), the skin patch, the entries and
the targets. Shared by the tip plots of pcnl-log (plot_run.py) and pcnl-assess (plot_study.py,
which finds it beside itself in ../pcnl-log, in the repository and installed alike)."""
import math
import os
import sys

import numpy as np

try:
    import tomllib
except ImportError:  # Python < 3.11: no anatomy and no limit lines, said on stderr
    tomllib = None

CLASS_COLOURS = {"bone": "#8c8c8c", "organ": "#d98c5f", "vessel": "#c0392b", "tissue_surface": "#7fb3d5"}


def read_toml(path, what):
    """A TOML file as a dict; {} (said on stderr: without `what`) when it cannot be read."""
    if not path:
        return {}
    if tomllib is None:
        print(f"{os.path.basename(sys.argv[0])}: Python {sys.version_info.major}.{sys.version_info.minor} has no tomllib: no {what}",
              file=sys.stderr)
        return {}
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except (OSError, tomllib.TOMLDecodeError) as e:  # the plots still drawn, without it
        print(f"{os.path.basename(sys.argv[0])}: {path}: {e}: no {what}", file=sys.stderr)
        return {}


def rotation(rpy_deg):
    """src/safety/region_config.cpp: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (math.radians(a) for a in rpy_deg)
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def support(s, d):
    """The point of structure s [mm] farthest along direction d: its outline in a view is the
    support points over the view plane's directions (as tools/pcnl-plan/plots.cpp draws them)."""
    shape = s.get("shape")
    R = rotation(s.get("rpy_deg", [0, 0, 0]))
    if shape in ("box", "ellipsoid"):
        c = np.array(s["center_mm"], float)
        h = np.array(s["half_extents_mm" if shape == "box" else "semi_axes_mm"], float)
        dl = R.T @ d
        if shape == "box":
            return c + R @ (np.sign(dl) * h)
        return c + R @ (h * h * dl) / max(np.linalg.norm(h * dl), 1e-12)
    if shape == "sphere":
        return np.array(s["center_mm"], float) + s["radius_mm"] * d
    if shape in ("capsule", "cylinder"):
        a, b = np.array(s["from_mm"], float), np.array(s["to_mm"], float)
        end = a if a @ d > b @ d else b
        if shape == "capsule":
            return end + s["radius_mm"] * d
        ax = (b - a) / max(np.linalg.norm(b - a), 1e-12)
        radial = d - (d @ ax) * ax
        n = np.linalg.norm(radial)
        return end + (s["radius_mm"] * radial / n if n > 1e-9 else 0)
    if shape == "hull":
        pts = np.array(s["points_mm"], float)
        return pts[np.argmax(pts @ d)]
    return None


def base_from_image(registration):
    """(R, t [mm]) of a pcnl registration file's [registration.base_from_image] (rotation or
    quaternion_wxyz, translation_mm), or None when it holds none."""
    t = registration.get("registration", {}).get("base_from_image")
    if not t:
        return None
    if "rotation" in t:
        r = np.array(t["rotation"], float)
    else:
        w, x, y, z = t["quaternion_wxyz"]
        r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    return r, np.array(t["translation_mm"], float)


def mapped(p, T):
    """Point p [mm] through T = (R, t) (image → base), or p itself without T."""
    return p if T is None else T[0] @ np.asarray(p, float) + T[1]


def outline(s, i, j, T=None):
    """The outline in the view (i, j) of structure s, placed by T = (R, t) when given: the support
    point of R·S + t along d is R·support(S, Rᵀd) + t."""
    pts = []
    for th in np.linspace(0, 2 * math.pi, 97):
        d = np.zeros(3)
        d[i], d[j] = math.cos(th), math.sin(th)
        p = support(s, d if T is None else T[0].T @ d)
        if p is None:
            return None
        p = mapped(p, T)
        pts.append((p[i], p[j]))
    return np.array(pts)


def skin_outline(skin):
    c = np.array(skin["center_mm"], float)
    n = np.array(skin["normal"], float)
    n /= np.linalg.norm(n)
    u = np.array(skin["u_axis"], float)
    u -= (u @ n) * n
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    hu, hv = skin["half_size_mm"]
    return np.array([c + su * hu * u + sv * hv * v for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1), (-1, -1))])


def draw_anatomy(ax, scen, i, j, names, T=None):
    """Structures (filled by class, named when `names`), the skin patch, entries and targets;
    placed by T = (R, t [mm]) (an image-frame scenario's registration) when given."""
    for s in scen.get("structure", []):  # imaged ones (label, segment, file) have no shape: no outline
        o = outline(s, i, j, T)
        if o is None:
            continue
        col = CLASS_COLOURS.get(s.get("class"), "#999999")
        obstacle = s.get("obstacle", True)
        ax.fill(o[:, 0], o[:, 1], color=col, alpha=(0.15 if s.get("class") == "bone" else 0.3) if obstacle else 0.1, lw=0)
        ax.plot(o[:, 0], o[:, 1], color=col, lw=0.7, ls="-" if obstacle else ":")
        if names and s.get("class") != "bone":
            ax.annotate(s["name"], (o[:, 0].mean(), o[:, 1].max()), fontsize=7, color=col, ha="center", va="bottom")
    if "center_mm" in scen.get("skin", {}):  # an imaged scenario's skin is its images' ([entry_patch]): not drawn here
        k = np.array([mapped(p, T) for p in skin_outline(scen["skin"])])
        ax.plot(k[:, i], k[:, j], color="#2e86c1", lw=1.6, ls="--")
    for e in scen.get("entry", []):
        p = mapped(e["position_mm"], T)
        ax.plot(p[i], p[j], "v", color="#2e86c1", mec="k", mew=0.6, ms=8)
    for t in scen.get("target", []):
        if "position_mm" not in t:  # taken from the images' voxels (from_structure): pcnl-anatomy plot shows it
            continue
        p = mapped(t["position_mm"], T)
        ax.plot(p[i], p[j], "*" if t.get("kind") == "stone" else "o", color="#f1c40f" if t.get("kind") == "stone" else "#8e44ad",
                mec="k", mew=0.5, ms=10 if t.get("kind") == "stone" else 6)
        if names:
            ax.annotate(t["name"], (p[i], p[j]), fontsize=7, xytext=(4, -9), textcoords="offset points")
