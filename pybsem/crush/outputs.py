"""The outputs of a packing run of ``python -m pybsem.crush`` (docs/breakage.md 6c):
breakage.csv, levels.csv, grading.csv, cycles.csv and summary.json, rewritten after every
level (atomically), and at the end the summary line and, with ``--plot``, the figures."""

from __future__ import annotations

import csv
import io
import json

from .._files import atomic_write_text

__all__ = ["EVENT_COLUMNS", "LEVEL_COLUMNS", "CYCLE_COLUMNS", "table", "write_packing"]

EVENT_COLUMNS = ["level", "bar_force", "cycle", "dump", "particle", "criterion_value", "strength",
                 "crack_x", "crack_y", "normal_x", "normal_y", "fragments", "area_parent",
                 "area_minus", "area_plus", "density_factor", "shapes"]
LEVEL_COLUMNS = ["level", "bar_force", "bar_stress", "void_ratio", "particles", "mass",
                 "broken", "cycles", "evaluated_so_far", "screened_so_far", "width", "height",
                 "solid_area", "particle_area", "void_ratio_particles"]
CYCLE_COLUMNS = ["cycle_in_all", "level", "cycle", "dump", "particles", "broken", "candidates",
                 "evaluated", "screened", "solvers_built", "build_seconds", "solves_reused",
                 "solve_seconds", "wall", "dem_seconds", "evicted", "cache_bytes"]


def table(columns, rows):
    """CSV text: a header of ``columns``, then each row's values (floats to 17 digits; a
    value the row lacks is left empty: the levels of a run resumed from a state written
    before a column existed)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for row in rows:
        w.writerow([f"{row[c]:.17g}" if isinstance(row.get(c), float) else row.get(c, "")
                    for c in columns])
    return buf.getvalue()


def _plot_packing(out, log):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.6))
    ax.loglog([r["bar_stress"] for r in log.levels], [r["void_ratio"] for r in log.levels], "o-")
    ax.set_xlabel("bar stress F/(W t) (Pa)")
    ax.set_ylabel("void ratio e")
    fig.tight_layout()
    fig.savefig(out / "compression.png", dpi=120)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(5, 3.6))
    for level, d, passing in log.gradings:
        ax.semilogx(d, passing, drawstyle="steps-post", label=f"level {level}")
    ax.set_xlabel("area-equivalent diameter (m)")
    ax.set_ylabel("mass fraction passing")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "grading.png", dpi=120)
    plt.close(fig)


def _bem_totals(cycles):
    keys = ("evaluated", "screened", "solvers_built", "build_seconds", "solves_reused",
            "solve_seconds", "evicted")
    out = {k: sum(c.get(k, 0) for c in cycles) for k in keys}
    out["cache_bytes"] = max((c.get("cache_bytes", 0) for c in cycles), default=0)
    return out


def write_packing(a, out, say, log, final=True):
    """The outputs of the run so far (``final``: at its end, with the summary line and the
    figures)."""
    grading = [{"level": lv, "diameter": float(x), "passing": float(y)}
               for lv, d, pas in log.gradings for x, y in zip(d, pas)]
    # the last dump's particles and the fragments its cycle added (0 when complete)
    particles = log.cycles[-1]["particles"] + log.cycles[-1]["broken"]
    summary = {"input": a.input, "criterion": a.criterion, "complete": log.complete,
               "levels": len(log.levels), "cycles": len(log.cycles),
               "broken": len(log.events), "particles": particles,
               "initial_mass": log.initial_mass, "final_mass": log.final_mass,
               "relative_mass_change": (log.final_mass - log.initial_mass) / log.initial_mass,
               "shapes_added": log.shapes_added, "shapes_reused": log.shapes_reused,
               "failed_not_split": log.not_split,
               "density_scaling": {"fragments_scaled": log.density_scaled,
                                   "largest_factor": log.largest_density_scale},
               "history": {"parent_contacts": log.parent_contacts,
                           "continued": log.history_continued,
                           "fragment_contacts": log.fragment_contacts},
               "criterion_work": _bem_totals(log.cycles)}
    atomic_write_text(out / "breakage.csv", table(EVENT_COLUMNS, log.events))
    atomic_write_text(out / "levels.csv", table(LEVEL_COLUMNS, log.levels))
    atomic_write_text(out / "grading.csv", table(["level", "diameter", "passing"], grading))
    atomic_write_text(out / "cycles.csv", table(CYCLE_COLUMNS, [
        {k: c.get(k, 0) for k in CYCLE_COLUMNS} for c in log.cycles]))
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    if not final:
        return
    if log.not_split:
        say(f"{log.not_split} failing particle(s) not split: the crack left a side without "
            "a core (docs/breakage.md 4)")
    w = summary["criterion_work"]
    say(f"{summary['broken']} particles broke, {summary['particles']} particles at the end, "
        f"mass change {summary['relative_mass_change']:.3g} (relative); criterion: "
        f"{w['evaluated']} evaluated, {w['screened']} screened, {w['solvers_built']} BEM "
        f"solvers built ({w['build_seconds']:.2f} s), {w['solves_reused']} solves with a "
        f"cached one ({w['solve_seconds']:.2f} s), {w['evicted']} evicted from the "
        f"cache ({w['cache_bytes'] / 2 ** 20:.0f} MiB at most); friction history: "
        f"{log.history_continued} of {log.parent_contacts} parent contacts continued; wrote "
        f"{out / 'breakage.csv'}, levels.csv, grading.csv, cycles.csv, summary.json")
    if a.plot and log.levels:
        from .figures import packing_figure

        _plot_packing(out, log)
        say(f"wrote {out / 'compression.png'}, {out / 'grading.png'}")
        if log.events:
            packing_figure(out)
            say(f"wrote {out / 'packing_sigma1.png'}")
