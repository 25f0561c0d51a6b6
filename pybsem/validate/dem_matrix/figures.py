"""The figures of the DEM stability matrix: the force along the path over a corner and the
collision error against dt (``OUT/figures/stability_dem_*.png``)."""

import os

import numpy as np


def figures(results, figdir):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = []
    by = {r["name"]: r for r in results}
    if "corner" in by and by["corner"].get("curves"):
        r = by["corner"]
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        styles = {"plugin": ("k", "-", 3.0), "reference": ("tab:blue", "--", 1.5),
                  "reference v1": ("tab:red", ":", 1.5)}
        for c in r["curves"]:
            col, ls, lw = styles.get(c["code"], ("gray", "-", 1))
            x = np.array(c["x"]) * 1e3
            ax[0].plot(x, np.array(c["fy"]) / 1e3, color=col, ls=ls, lw=lw, label=c["code"])
            ax[1].plot(x, np.array(c["fx"]) / 1e3, color=col, ls=ls, lw=lw, label=c["code"])
        for a_, t in zip(ax, ("F_y on the diamond (kN)", "F_x on the diamond (kN)")):
            a_.set_xlabel("vertex position past the corner, x - H (mm)")
            a_.set_ylabel(t)
            a_.axvline(0, color="0.8", lw=0.8)
            a_.legend()
        fig.suptitle(f"A vertex sliding over a corner (overlap {r['delta0'] * 1e3:g} mm with the face)")
        fig.tight_layout()
        p = os.path.join(figdir, "stability_dem_corner.png")
        fig.savefig(p, dpi=110)
        plt.close(fig)
        out.append(p)
    if "dt" in by and by["dt"].get("curves"):
        r = by["dt"]
        fig, ax = plt.subplots(figsize=(7, 4.8))
        labels = sorted({c["label"] for c in r["curves"]}, key=lambda l: [x["label"] for x in r["curves"]].index(l))
        colors = dict(zip(labels, ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")))
        for c in r["curves"]:
            plug = c["code"] == "plugin"
            ax.loglog(c["dts"], c["err"], marker="o" if plug else "x", ls="-" if plug else "--",
                      color=colors[c["label"]], ms=7 if plug else 6, lw=2.2 if plug else 1.0,
                      label=f"{c['code']}: {c['label']} ({c['measure']})")
        d = np.array(r["dts"])
        ax.loglog(d, 1e-2 * (d / d[0]) ** 2, color="0.6", lw=0.8, label="slope 2")
        ax.loglog(d, 3e-2 * (d / d[0]), color="0.6", lw=0.8, ls=":", label="slope 1")
        from matplotlib.ticker import NullFormatter

        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("dt (s)")
        ax.set_ylabel("relative error after the collision")
        ax.legend(fontsize=7)
        fig.tight_layout()
        p = os.path.join(figdir, "stability_dem_dt.png")
        fig.savefig(p, dpi=110)
        plt.close(fig)
        out.append(p)
    return out


