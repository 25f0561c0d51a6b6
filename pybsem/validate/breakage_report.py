"""The breakage validation page: docs/breakage-validation.md, its figures and CSVs.

:func:`write_report` reads the runs of :mod:`pybsem.validate.breakage` (through
:mod:`pybsem.validate.breakage_data`), computes the numbers (:mod:`.breakage_analysis`)
and writes ``OUT/breakage-validation.md``, ``OUT/figures/breakage_*.png`` and
``breakage_*.csv``. A run that is missing or failed is named on the page as such.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import re
import math
from pathlib import Path

import numpy as np

from .._files import atomic_output, atomic_write_text
from . import breakage_data as data
from .breakage import GRAIN
from .breakage_analysis import mcdowell_slope, straight_line

__all__ = ["write_report"]


def _csv(path, header, rows):
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        w.writerow([f"{v:.10g}" if isinstance(v, float) else v for v in r])
    atomic_write_text(path, buf.getvalue())


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _plain(ax, x=True, y=True):
    """Plain numbers on log axes (the default 10^x labels overlap on a short decade)."""
    from matplotlib.ticker import FormatStrFormatter, MaxNLocator, NullFormatter

    for on, axis in ((x, ax.xaxis), (y, ax.yaxis)):
        if on:
            axis.set_major_locator(MaxNLocator(5))
            axis.set_major_formatter(FormatStrFormatter("%.3g"))
            axis.set_minor_formatter(NullFormatter())


def _positive(p):
    return np.where(p > 0, p, np.nan)


def _save(fig, path):
    with atomic_output(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    _plt().close(fig)


def _commit(rec):
    """The commit of a run; of each part, when a resumed run's parts ran different ones."""
    if not rec:
        return "unknown"
    parts = rec.get("parts") or []
    if len({(p.get("commit"), tuple(p.get("changed") or ())) for p in parts}) > 1:
        return "; ".join(f"part {i} {_one_commit(p)}" for i, p in enumerate(parts, 1))
    return _one_commit(rec)


def _one_commit(rec):
    c = "commit " + (rec.get("commit") or "unknown")[:7]
    if rec.get("changed"):
        return c + " with uncommitted changes to " + ", ".join(rec["changed"])
    return c + (" with uncommitted changes in the checkout" if rec.get("dirty") else "")


def _when(rec):
    if not rec:
        return "no run record"
    if rec.get("end") is None:
        return f"started {rec['start']}, still running or killed without a record of its end"
    state = "" if rec["returncode"] == 0 else f", stopped (exit {rec['returncode']})"
    parts = rec.get("parts") or []
    unrecorded = any(p.get("cpu_s_per_rank") is None for p in parts)
    cpu = (f"{rec['cpu_s_per_rank'] / 60:.1f} min of CPU per rank"
           + (" in the parts with a record" if unrecorded else "") + ", "
           if rec.get("cpu_s_per_rank") else "")
    resumed = (f" in {len(parts)} parts (resumed from its restart: "
               + "; ".join(f"{p['start'][11:16]}-"
                           + (p["end"][11:16] if p["end"] else "its end not recorded")
                           for p in parts) + ")" if len(parts) > 1 else "")
    return (f"{rec['start']} - {rec['end'][11:]}{resumed}, {cpu}{rec['wall_s'] / 60:.1f} min "
            f"wall on {rec['ranks']} rank{'s' if rec['ranks'] > 1 else ''}{state}, load "
            f"average {rec['load_average']:.0f} on the 2 cores (the largest at a start or end)")


def _load(kind, runs_dir, name, *args):
    d = runs_dir / name
    rec = d / "run.json"
    if kind is data.packing and (d / "lammps.log").exists():
        # a packing run stopped before its end still gives its finished levels
        try:
            return kind(d, name, *args), None
        except (OSError, ValueError, IndexError) as exc:
            return None, f"`{name}`: no usable output ({str(exc).replace(str(d), name)})"
    if not rec.exists():
        return None, f"`{name}`: not run"
    r = json.loads(rec.read_text())
    if r.get("returncode") != 0:
        return None, f"`{name}`: failed (exit {r.get('returncode')})"
    return kind(d, *args), None


# ---------------------------------------------------------------- validation 1 and 2

def _single_section(plan, runs_dir, figs, notes):
    from .breakage import CRITERIA

    rows, lines, records, failed = [], [], [], []
    for c in CRITERIA:
        s, err = _load(data.single, runs_dir, f"single-{c}")
        if err:
            notes.append(err)
            continue
        S = s["strength"]
        records.append(s["record"])
        half = abs(s["area_minus"] - s["area_plus"]) / s["area_parent"]
        mass = abs(s["mass_after"] - s["mass_before"]) / s["mass_before"]
        rows.append([c, int(s["level"]), s["brazilian_stress"], s["criterion_value"],
                     s["criterion_value"] / S, s["normal_x"], s["normal_y"], s["crack_x"],
                     half, mass, s["screened_levels"]])
        ok = (int(s["level"]) == 21 and abs(abs(s["normal_x"]) - 1.0) < 1e-9
              and abs(s["crack_x"]) < 1e-9 and half < 1e-12 and mass < 1e-12
              and abs(s["criterion_value"] / s["brazilian_stress"] - 1.0) < 0.01)
        if not ok:
            failed.append(c)
        lines.append(f"| {c} | {s['level']} | {s['brazilian_stress'] / S:.4f} | "
                     f"{s['criterion_value'] / S:.4f} | ({s['normal_x']:.3g}, {s['normal_y']:.2g}) | "
                     f"{s['crack_x']:.2g} | {half:.1e} | {mass:.1e} | {s['screened_levels']} | "
                     f"{s['record']['commit'][:7]}, {s['record']['start'][11:16]} |")
    _csv(figs / "breakage_single.csv", ["criterion", "level", "brazilian_stress",
                                        "criterion_value", "value_over_strength", "normal_x",
                                        "normal_y", "crack_x", "area_asymmetry",
                                        "mass_change", "screened_levels"], rows)
    verdict = (f"Level 21, crack along the loading diameter, equal halves (to 1e-12), mass kept "
               f"(to 1e-12), criterion within 1 % of the Brazilian stress: "
               + ("no run to check." if not lines else
                  "holds for every criterion run." if not failed else
                  f"**does not hold** for {', '.join(failed)}."))
    return lines + ["", verdict], (records[0] if records else None)


def _weibull_section(plan, runs_dir, figs, notes):
    stats = []
    for d in plan.diameters:
        w, err = _load(data.weibull, runs_dir, f"weibull-d{d:g}", d)
        if err:
            notes.append(err)
        else:
            stats.append(w)
    _csv(figs / "breakage_weibull.csv", ["diameter", "tested", "broken", "m_mle",
                                         "m_regression", "sigma_e_mle", "sigma_37_quantile",
                                         "sigma_37_model", "max_mass_change"],
         [[w["diameter"], w["tested"], w["broken"], w["m_mle"], w["m_regression"],
           w["sigma_e"], w["sigma_37"], plan.sigma0 * (GRAIN / w["diameter"]) ** (2 / plan.m),
           w["max_mass_change"]] for w in stats])
    slope = None
    if len(stats) >= 2:
        slope = float(np.polyfit(np.log([w["diameter"] for w in stats]),
                                 np.log([w["sigma_e"] for w in stats]), 1)[0])
    if stats:
        plt = _plt()
        fig, (ax, bx) = plt.subplots(1, 2, figsize=(9, 3.6))
        for w in stats:
            s, n = w["stresses"], w["tested"]
            line, = ax.step(np.concatenate([[0.0], s]) / 1e6, 1.0 - np.arange(s.size + 1) / n,
                            where="post", label=f"d = {w['diameter']:g} m ({n})")
            sig = np.linspace(0.0, 1.05 * s.max(), 200)
            area = math.pi * w["diameter"] ** 2 / 4
            a0 = math.pi * GRAIN ** 2 / 4
            ax.plot(sig / 1e6, np.exp(-(area / a0) * (sig / plan.sigma0) ** plan.m), "--",
                    color=line.get_color(), lw=0.8)
        ax.set_xlabel("Brazilian stress at breakage 2F/(pi d t) (MPa)")
        ax.set_ylabel("survival probability")
        ax.legend(fontsize=8, title="test; dashed: model P_s", title_fontsize=8)
        dd = np.array([w["diameter"] for w in stats])
        bx.loglog(dd, [w["sigma_e"] / 1e6 for w in stats], "o", label="sigma_37 (max. likelihood)")
        bx.loglog(dd, plan.sigma0 * (GRAIN / dd) ** (2 / plan.m) / 1e6, "--",
                  label=f"sigma0 (d0/d)^(2/m), slope {-2 / plan.m:.3f}")
        bx.set_xlabel("diameter d (m)")
        bx.set_ylabel("sigma_37 (MPa)")
        bx.legend(fontsize=8)
        fig.tight_layout()
        _save(fig, figs / "breakage_survival.png")
    return stats, slope


# ---------------------------------------------------------------- validation 3 and 4

def _fit_range(plan):
    """The fractal fit's sizes: from the comminution limit (below it nothing breaks, so the
    grading is not self-similar there) to just below the grains' own size."""
    return plan.min_diameter, 0.95 * GRAIN


def plan_of(plan, name):
    """The plan as it applies to run ``name``: compression-scaled has its own comminution
    limit (the fractal fit's lower end)."""
    if name == "compression-scaled":
        return dataclasses.replace(plan, min_diameter=plan.scaled_min_diameter)
    return plan


def _packing_numbers(run, plan):
    out = {"run": run.name, "levels": len(run.stress), "complete": run.complete,
           "particles": int(run.particles[-1]), "broken": int(run.broken[-1]),
           "mass_change": run.mass_change, "lost": run.lost}
    try:
        y = run.yield_fit()
        out.update(yield_stress=y.stress, slope_before=y.k1, ncl_slope=y.k2, after=y.n_after)
        above = run.stress >= y.stress
        if above.sum() >= 3:      # how straight the NCL is: one free line through its levels
            k, r2, dev = straight_line(np.log(run.stress[above]), np.log(run.void_ratio[above]))
            out.update(ncl_line_slope=k, ncl_line_r2=r2, ncl_line_dev=dev)
            if run.particle_area is not None:     # the same from the particles' own area
                k, r2, dev = straight_line(np.log(run.stress[above]),
                                           np.log(run.void_ratio_particles[above]))
                out.update(ncl_particles_slope=k, ncl_particles_r2=r2)
    except ValueError as exc:
        out["yield_error"] = str(exc)
    per_level = {}
    for i, (k, _, _) in enumerate(run.gradings):
        try:
            per_level[k] = run.fractal(*_fit_range(plan), level=i)
        except ValueError:
            per_level[k] = None           # no fragment in the range yet
    out["fractal_per_level"] = per_level
    if run.gradings:        # the mass that can no longer break at the last level
        _, d, m = run.gradings[-1]
        out["below_limit"] = float(data.grading_points(d, m, [plan.min_diameter])[0][0])
    last = per_level[run.gradings[-1][0]] if run.gradings else None
    if last is not None:                  # D_f of the last grading
        out.update(zip(("df_number", "r2_number", "df_mass", "r2_mass"), last))
    out["local_slopes"] = [float(np.log(run.void_ratio[k] / run.void_ratio[k - 1])
                                 / np.log(run.stress[k] / run.stress[k - 1]))
                           for k in range(1, len(run.stress))]
    if run.particle_area is not None:
        out["area_lost"] = float(run.area_lost[-1])
        out["e_particles"] = float(run.void_ratio_particles[-1])
        out["e_last"] = float(run.void_ratio[-1])
    return out


def _compression_figures(run, nums, plan, figs, suffix="", also=None):
    """breakage_compression{suffix}.png (e against sigma, with the yield fit) and
    breakage_grading{suffix}.png; ``also``: (label, run) of a second compression curve."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.2, 3.8))
    ax.loglog(run.stress / 1e6, run.void_ratio, "o-", ms=4, label=f"{run.initial_particles} grains")
    if run.particle_area is not None:
        ax.loglog(run.stress / 1e6, run.void_ratio_particles, "^--", ms=3, lw=0.8,
                  color="C0", alpha=0.6, label="e_p (particles' own area)")
    if also is not None:
        ax.loglog(also[1].stress / 1e6, also[1].void_ratio, "s:", ms=3, color="grey",
                  label=also[0])
    if "yield_stress" in nums:
        y = run.yield_fit()
        xs = np.log(run.stress)
        for lo, hi, k in ((xs.min(), y.b, y.k1), (y.b, xs.max(), y.k2)):
            x = np.array([lo, hi])
            ax.loglog(np.exp(x) / 1e6, np.exp(y.c + k * (x - y.b)), "k--", lw=0.8)
        ax.axvline(y.stress / 1e6, color="grey", lw=0.6)
        ax.set_title(f"yield {y.stress / 1e6:.3g} MPa, NCL slope {y.k2:.3f}", fontsize=9)
    ax.set_xlabel("bar stress F/(W t) (MPa)")
    ax.set_ylabel("void ratio e")
    _plain(ax)
    ax.legend(fontsize=8)
    fig.tight_layout()
    _save(fig, figs / f"breakage_compression{suffix}.png")

    fig, ax = plt.subplots(figsize=(5.2, 3.8))
    at = np.geomspace(min(0.2 * GRAIN, 0.8 * plan.min_diameter), 1.05 * GRAIN, 40)
    for k, d, m in run.gradings:
        passing, _ = data.grading_points(d, m, at)
        ax.loglog(at, _positive(passing), label=f"{run.stress[k - 1] / 1e6:.2g} MPa")
    if "df_mass" in nums:
        lo, hi = _fit_range(plan)
        x = np.geomspace(lo, hi, 2)
        _, d, m = run.gradings[-1]
        p_hi = data.grading_points(d, m, [hi])[0][0]
        ax.loglog(x, p_hi * (x / hi) ** (2 - nums["df_mass"]), "k--", lw=1,
                  label=f"D_f = {nums['df_mass']:.2f} (mass fit)")
    ax.set_xlabel("area-equivalent diameter D (m)")
    ax.set_ylabel("mass fraction passing")
    _plain(ax, y=False)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    _save(fig, figs / f"breakage_grading{suffix}.png")


def _criteria_figure(runs, figs):
    plt = _plt()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(9.5, 3.8))
    at = np.geomspace(0.2 * GRAIN, 1.05 * GRAIN, 40)
    for run in runs:
        ax.loglog(run.stress / 1e6, run.void_ratio, "o-", ms=3, label=run.name)
        _, d, m = run.gradings[-1]
        bx.loglog(at, _positive(data.grading_points(d, m, at)[0]), label=run.name)
    ax.set_xlabel("bar stress (MPa)")
    ax.set_ylabel("void ratio e")
    _plain(ax)
    _plain(bx, y=False)
    bx.set_xlabel("area-equivalent diameter D (m)")
    bx.set_ylabel("mass fraction passing (last level)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    _save(fig, figs / "breakage_criteria.png")


def _levels_csv(path, runs):
    rows = []
    for run in runs:
        for k in range(len(run.stress)):
            ep = "" if run.particle_area is None else float(run.void_ratio_particles[k])
            rows.append([run.name, k + 1, float(run.stress[k]), float(run.void_ratio[k]), ep,
                         int(run.particles[k]), int(run.broken[k]), float(run.mass[k])])
    _csv(path, ["run", "level", "bar_stress", "void_ratio", "void_ratio_particles", "particles",
                "broken", "mass"], rows)


def _grading_csv(path, runs):
    at = np.geomspace(0.2 * GRAIN, 1.05 * GRAIN, 40)
    rows = []
    for run in runs:
        for k, d, m in run.gradings:
            passing, count = data.grading_points(d, m, at)
            rows += [[run.name, k, float(D), float(p), int(c)] for D, p, c in zip(at, passing, count)]
    _csv(path, ["run", "level", "diameter", "mass_passing", "number_at_least"], rows)


def write_report(plan, runs, runs_dir, out, quick=False) -> Path:
    """Write the page, figures and CSVs from the runs in ``runs_dir``; returns the page."""
    from .breakage_page import page_text

    runs_dir, out = Path(runs_dir), Path(out)
    figs = out / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    notes = []
    page = out / "breakage-validation.md"
    # sections 1 and 2 whose runs are not in runs_dir keep their text, figures and CSVs of
    # the page being rewritten (a page regenerated from some of its runs: "its parts")
    old = _sections(page.read_text()) if page.exists() else {}
    keep = {k for k, prefix in ((1, "single-"), (2, "weibull-")) if k in old
            and not any((runs_dir / n / "run.json").exists() for n, _, _ in runs
                        if n.startswith(prefix))}
    single = (([], None) if 1 in keep else _single_section(plan, runs_dir, figs, notes))
    stats, slope = (([], None) if 2 in keep else _weibull_section(plan, runs_dir, figs, notes))
    packs = {}
    for name, _, _ in runs:
        if name.startswith(("compression", "criteria")):
            run, err = _load(data.packing, runs_dir, name)
            if err:
                notes.append(err)
            else:
                packs[name] = (run, _packing_numbers(run, plan_of(plan, name)))
    main = packs.get("compression") or packs.get(f"criteria-{plan.criterion}")
    if main:
        _compression_figures(*main, plan, figs)
    if "compression-scaled" in packs:
        _compression_figures(*packs["compression-scaled"], plan_of(plan, "compression-scaled"),
                             figs, "_scaled", also=main and (
                                 f"--min-diameter {plan.min_diameter:g}, not scaled", main[0]))
    records = {name: json.loads((runs_dir / name / "run.json").read_text())
               for name, _, _ in runs if (runs_dir / name / "run.json").exists()}
    crit = [packs[n][0] for n in packs if n.startswith("criteria") and not n.endswith("ranks")]
    if crit:
        _criteria_figure(crit, figs)
    _levels_csv(figs / "breakage_levels.csv", [r for r, _ in packs.values()])
    _grading_csv(figs / "breakage_grading.csv", [r for r, _ in packs.values()])
    _csv(figs / "breakage_packings.csv",
         ["run", "grains", "levels", "complete", "particles", "broken", "yield_stress",
          "ncl_slope", "df_number", "df_mass", "mass_change", "lost", "commit"],
         [[n, int(r.initial_particles), v["levels"], v["complete"], v["particles"], v["broken"],
           v.get("yield_stress", ""), v.get("ncl_slope", ""), v.get("df_number", ""),
           v.get("df_mass", ""), v["mass_change"], v["lost"], _commit(r.record)]
          for n, (r, v) in packs.items()])
    text = page_text(plan, quick, single, stats, slope, packs, records, notes, _commit, _when,
                     _fit_range(plan), mcdowell_slope, lambda run: _packing_numbers(run, plan))
    if keep:
        new = _sections(text)
        for k in keep:
            new[k] = (old[k].rstrip("\n") + "\n\n(This section is carried over from the page "
                      "as it was before this regeneration: its runs are not in the runs "
                      "directory used.)\n\n" if "carried over" not in old[k] else old[k])
        text = "".join(new[k] for k in sorted(new))
    atomic_write_text(page, text)
    return page


def _sections(text):
    """{0: the head, 1: '## 1. ...' to before '## 2.', ...}; later '## ' parts (limits,
    missing runs) follow as 5, 6, ... in their order."""
    parts = re.split(r"(?m)^(?=## )", text)
    out, extra = {0: parts[0]}, 5
    for part in parts[1:]:
        m = re.match(r"## (\d+)\.", part)
        if m and int(m.group(1)) < 5:
            out[int(m.group(1))] = part
        else:
            out[extra] = part
            extra += 1
    return out
