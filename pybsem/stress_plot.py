"""The stress command's figures (``--plot``): the paper's figures 16-18, each particle's
global-frame field on its global points over the packing, one PNG per quantity and dump,
drawn from the results file (either format)."""

from __future__ import annotations

import math
import os

import numpy as np

from .frames import to_global
from .results import format_version, iter_groups, read_results
from .shapes import Shape

__all__ = ["plot", "plot_paths", "PLOT_QUANTITIES"]


def plot_paths(output, n_dumps):
    stem = os.path.splitext(os.path.abspath(output))[0]
    names = ("sigma_xx", "tau_xy", "sigma_yy", "max_principal")
    out = []
    for k in range(n_dumps):
        pre = stem if n_dumps == 1 else f"{stem}_{k:03d}"
        out.append({q: f"{pre}_{q}.png" for q in names})
    return out


PLOT_QUANTITIES = {"sigma_xx": r"$\sigma_{xx}$", "tau_xy": r"$\tau_{xy}$",
                   "sigma_yy": r"$\sigma_{yy}$",
                   "max_principal": r"maximum principal stress $\sigma_1$"}


class _ShapeDrawing:
    """A shape's outline, trusted outline and grid triangles (local frame), from the
    file's /shapes group."""

    def __init__(self, g, grid):
        from matplotlib.tri import Triangulation

        self.shape = Shape(str(g.attrs["name"]), g["vertices"][()],
                           float(g.attrs["sphero_radius"]))
        self.outline = self.shape.outline()
        self.trusted = g["trusted"][()]
        pts = g["points"][()]
        if self.shape.is_disk:
            r = self.shape.sphero_radius - 0.5 * float(np.max(g["element_lengths"][()]))
            t = np.linspace(0.0, 2.0 * math.pi, 181)
            self.clip = r * np.column_stack([np.cos(t), np.sin(t)])
        else:
            v = self.shape.vertices
            self.clip = np.vstack([v, v[:1]])
        if grid and pts.shape[0] >= 3:
            t = Triangulation(pts[:, 0], pts[:, 1]).triangles
            self.triangles = t[np.any(self.trusted[t], axis=1)]
        else:
            self.triangles = np.zeros((0, 3), np.int64)


def _values(sg):
    c = 0.5 * (sg[:, 0] + sg[:, 1])
    r = np.hypot(0.5 * (sg[:, 0] - sg[:, 1]), sg[:, 2])
    vals = {"sigma_xx": sg[:, 0], "tau_xy": sg[:, 2], "sigma_yy": sg[:, 1],
            "max_principal": c + r}
    return {q: v / 1e6 for q, v in vals.items()}


def _particles(f, k):
    """(shape group path, theta, position, global points, global tensor) of every particle
    of dump ``k`` of an open results file."""
    if format_version(f) == 2:
        for sg in iter_groups(f, k):
            pg, sig = sg.field("points_global"), sg.field("sigma_global")
            th, pos = sg.values("theta"), sg.values("positions")
            for j in range(len(sg)):
                yield sg.shape_group, float(th[j]), pos[j], pg[j], sig[j]
        return
    for (_, _), rec in read_results(f.filename, dump=k).items():
        if "sigma_global" not in rec:
            raise ValueError("--plot with --layout per-particle needs --quantity sigma")
        yield (rec["shape_group"], float(rec["theta"]), rec["position"],
               rec["points_global"], rec["sigma_global"])


def _parts(f, k, drawings, grid):
    from matplotlib.tri import Triangulation

    parts = []  # (points_global, triangles, trusted mask, values dict, outline, clip)
    for spath, th, pos, pg, sig in _particles(f, k):
        if spath not in drawings:
            drawings[spath] = _ShapeDrawing(f[spath], grid)
        dr = drawings[spath]
        s = (float(pos[0]), float(pos[1]))
        tri = (Triangulation(pg[:, 0], pg[:, 1], dr.triangles) if dr.triangles.shape[0]
               else None)
        parts.append((pg, tri, dr.trusted, _values(sig), to_global(dr.outline, s, th),
                      to_global(dr.clip, s, th)))
    return parts


def plot(h5_path, output):
    """One PNG per quantity and dump of the results file ``h5_path`` (named after
    ``output``): each particle's global-frame field on its global points, clipped to its
    trusted area, particle outlines and walls drawn. Returns the files written."""
    import h5py
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    with h5py.File(h5_path, "r") as f:
        keys = sorted(f["dumps"], key=int)
        files = plot_paths(output, len(keys))
        grid = str(f.attrs["points"]) == "grid"
        drawings = {}
        for k in range(len(keys)):
            dg = f[f"dumps/{k}"]
            parts = _parts(f, k, drawings, grid)
            walls = [str(w).split() for w in dg.attrs["walls"]]
            title = f"step {int(dg.attrs['timestep'])}, {os.path.basename(str(dg.attrs['path']))}"
            written += _draw(plt, parts, walls, title, files[k])
    return written


def _draw(plt, parts, walls, where, files):
    """The four figures of one dump."""
    from matplotlib.patches import Polygon

    written = []
    if not parts:
        return written
    allpts = np.vstack([p[4] for p in parts])
    lo, hi = allpts.min(0), allpts.max(0)
    span = float(max(hi - lo)) or 1.0
    pad = 0.03 * span
    w, h = hi[0] - lo[0] + 2 * pad, hi[1] - lo[1] + 2 * pad
    figw = 9.0
    figh = min(max(figw * 0.85 * h / w + 1.0, 3.0), 14.0)
    for q, title in PLOT_QUANTITIES.items():
        fig, ax = plt.subplots(figsize=(figw, figh))
        ref = np.concatenate([p[3][q][p[2]] for p in parts])
        if ref.size:
            vmin, vmax = (float(x) for x in np.percentile(ref, [1.0, 99.0]))
        else:
            vmin, vmax = -1.0, 1.0
        if not vmax > vmin:
            vmin, vmax = vmin - max(abs(vmin), 1e-6) * 0.05, vmax + max(abs(vmax), 1e-6) * 0.05
        mappable = None
        for pg, tri, trusted, vals, outline, clip in parts:
            patch = Polygon(clip, closed=True, transform=ax.transData, facecolor="none",
                            edgecolor="none")
            ax.add_patch(patch)
            if tri is not None:
                art = ax.tripcolor(tri, np.clip(vals[q], vmin, vmax), shading="gouraud",
                                   cmap="turbo", vmin=vmin, vmax=vmax, rasterized=True)
                art.set_clip_path(patch)
                art.set_in_layout(False)  # limits are set: keep layout cheap
            else:
                art = ax.scatter(pg[trusted, 0], pg[trusted, 1], c=vals[q][trusted], s=10,
                                 cmap="turbo", vmin=vmin, vmax=vmax)
            mappable = art
            (line,) = ax.plot(outline[:, 0], outline[:, 1], color="k", lw=0.6)
            line.set_in_layout(False)
        for _, name, pos in walls:
            pos = float(pos)
            color = "tab:red" if name == "bar" else "0.3"
            if name in ("xlo", "xhi"):
                ax.axvline(pos, color=color, lw=2.0)
            elif name in ("ylo", "yhi", "bar"):
                ax.axhline(pos, color=color, lw=2.0)
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(f"{title} (MPa, tension positive), {where}", fontsize=10)
        if mappable is not None:
            fig.colorbar(mappable, ax=ax, label=f"{title} (MPa)", shrink=0.85,
                         extend="both")
        fig.tight_layout()
        fn = files[q]
        fig.savefig(fn, dpi=150, bbox_inches="tight")
        plt.close(fig)
        written.append(fn)
    return written
