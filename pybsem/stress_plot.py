"""The stress command's figures (``--plot``): the paper's figures 16-18, each particle's
global-frame field on its global points over the packing, one PNG per quantity and dump."""

from __future__ import annotations

import os

import numpy as np

from .results import principal_stresses, to_global
from .stress_operator import shape_key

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


def plot(output, paths, dumps, tasks, results, ops):
    """One PNG per quantity and dump: each particle's global-frame field on its global
    points, clipped to its trusted area, particle outlines and walls drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon
    from matplotlib.tri import Triangulation

    written = []
    files = plot_paths(output, len(dumps))
    for k, d in enumerate(dumps):
        parts = []  # (points_global, triangles, trusted mask, values dict, outline, clip)
        for i, (kk, pid) in enumerate(tasks):
            if kk != k or i not in results:
                continue
            _, _, der = results[i]
            shape = d.shape_of(pid)
            op = ops[shape_key(shape)]
            row = d.particle(pid)
            th, s = row["theta"], (row["x"], row["y"])
            sg = der["_sigma_global"]
            vals = {"sigma_xx": sg[:, 0], "tau_xy": sg[:, 2], "sigma_yy": sg[:, 1],
                    "max_principal": principal_stresses(sg)[0][:, 0]}
            tri = op.triangles()
            pg = der["points_global"]
            tri = Triangulation(pg[:, 0], pg[:, 1], tri) if tri.shape[0] else None
            parts.append((pg, tri, op.trusted,
                          {q: v / 1e6 for q, v in vals.items()},
                          to_global(shape.outline(), th, s),
                          to_global(op.trusted_outline(), th, s)))
        if not parts:
            continue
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
            for partner, (name, pos) in d.walls.items():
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
            ax.set_title(f"{title} (MPa, tension positive), step {d.timestep}, "
                         f"{os.path.basename(paths[k])}", fontsize=10)
            if mappable is not None:
                fig.colorbar(mappable, ax=ax, label=f"{title} (MPa)", shrink=0.85,
                             extend="both")
            fig.tight_layout()
            fn = files[k][q]
            fig.savefig(fn, dpi=150, bbox_inches="tight")
            plt.close(fig)
            written.append(fn)
    return written
