"""Section 3 of docs/breakage-validation.md, the one-dimensional compression: the run's
row and its level-by-level table, the 1- against 2-rank comparison, the yield stress, the
straightness of the normal compression line and the fractal dimension of the gradings,
each verdict from the numbers of :func:`pybsem.validate.breakage_report._packing_numbers`."""

from __future__ import annotations

from .breakage import GRAIN
from .breakage_text import TABLE, _f, _mpa, _pack_row, _verdict

__all__ = ["compression_section"]


def compression_section(plan, packs, records, commit, when, fit_range, mcdowell,
                        numbers):
    nx, nl = plan.scene
    big = packs.get("compression")
    small = packs.get(f"criteria-{plan.criterion}")
    stresses = ", ".join(f"{s / 1e6:g}" for s in plan.stresses)
    if plan.ranks == 1 and plan.more_stresses:
        stresses += (", then " + ", ".join(f"{s / 1e6:g}" for s in plan.more_stresses)
                     + f" (the 2-rank run below: the first {len(plan.stresses)} levels)")
    scene = (f"`inputs/compression1d.in`, {nx} x {nl} = {nx * nl} grains (a random mix of the "
             "octagon, decagon and dodecagon of inputs/shapes.txt, all of area-equivalent "
             f"diameter {GRAIN:g} m, random orientations on hex sites) between two walls and a floor "
             f"under the force-driven bar; criterion `{plan.criterion}`, comminution limit "
             f"`--min-diameter {plan.min_diameter:g}`, at most {plan.max_cycles} breakage cycles "
             "per level (failing particles left at the end carry over to the next level), bar "
             f"stresses {stresses} MPa.")
    status = ""
    if big is None:
        rec = records.get("compression")
        status = (f"\n**The {nx * nl}-grain run did not finish its first level** "
                  f"({commit(rec)}; {when(rec)}): it was stopped before the DEM reached "
                  "the first level's quasi-static state"
                  + (f", after {rec['cpu_s_per_rank'] / 60:.0f} min of CPU per rank. "
                     if rec.get("cpu_s_per_rank") else ". ")
                  if rec else f"\nThe {nx * nl}-grain run was not made. ")
        if small is None:
            return f"\n## 3. One-dimensional compression\n\n{scene}\n{status}\n"
        status += (f"The numbers below are those of the same scene at "
                    f"{small[0].initial_particles} grains (section 4's `{plan.criterion}` run: "
                    "the same criterion, strengths, programme and limits).\n")
        run, v = small
    else:
        run, v = big
        if not v["complete"]:
            rec = run.record or {}
            why = ("is still going, or was stopped without a record of its end"
                   if rec.get("end") is None else
                   f"was stopped (exit {rec.get('returncode')}) before the end of its programme")
            status = (f"\nThe run {why}; the page uses the {v['levels']} levels it finished "
                      "(a stopped run continues from its last restart when the command is "
                      "given again).\n")
        if "yield_stress" not in v and small and "yield_stress" in small[1]:
            sv = small[1]
            status += (f"\nToo few levels for the yield fit (it needs two on each side of the "
                       f"break); the same scene at {small[0].initial_particles} grains "
                       f"(section 4): yield {_mpa(sv['yield_stress'])}, NCL slope "
                       f"{_f(sv.get('ncl_slope'), '.3f')}, D_f {_f(sv.get('df_number'), '.2f')} "
                       f"(number) and {_f(sv.get('df_mass'), '.2f')} (mass).\n")
    power_law = 0.0 < v.get("df_mass", -1.0) < 2.0 and v.get("r2_mass", 0.0) >= 0.98
    pred = (" (McDowell's 2D slope -(2 - D_f) m / 2 needs a power-law grading: not "
            "applicable here, " + ("the mass D_f is outside 0-2.)"
                                   if not 0.0 < v.get("df_mass", -1.0) < 2.0 else
                                   f"the mass fit's r2 is {v.get('r2_mass', 0.0):.2f}.)")
            if not power_law else
            f" McDowell's argument in 2D (the smallest grains carry the load, their strength "
            f"~ d^(-2/m), a fractal grading leaves e ~ d_min^(2 - D_f)) predicts a slope "
            f"-(2 - D_f) m / 2 = {mcdowell(v['df_mass'], plan.m):.3f} for the measured D_f.")
    big2 = _two_ranks_big(plan, big, packs.get("compression-2ranks"), commit, when, numbers)
    two = packs.get(f"criteria-{plan.criterion}-2ranks")
    ranks = ("\nOn 2 ranks: no run in the runs directory (`criteria-" + plan.criterion
             + "-2ranks`, the statistics on 1 and 2 ranks, needs both shared cores at once; an "
             "attempt on 2026-12-18 06:33-06:38 UTC on the oversubscribed cores found two MPI "
             "ranks waiting on each other: the 196-grain scene ran 8 500 steps in 85 s on 2 "
             "ranks, 10 ms per step, while a 1-rank run beside it took 2.7 ms per step). ")
    if two and small:
        ranks = ("\nThe same statistics on 1 and 2 ranks, on the smaller scene of section 4 "
                 f"({plan.criterion}):\n\n{TABLE}\n{_pack_row('1 rank', small[1], small[0])}\n"
                 f"{_pack_row('2 ranks', two[1], two[0])}\n\n"
                 "(A DEM is chaotic: the last bits of a parallel sum differ between 1 and 2 "
                 "ranks and may flip a late event, so the runs agree in their statistics, not "
                 "event by event.) ")
    ranks += ("On a small scene the events are the same on 1 and 2 ranks: "
              "tests/test_crush_packing.py::test_same_events_on_one_and_two_ranks (4 x 3 "
              "octagons, each rank owning half of them: 7 events, level, cycle, particle, "
              "fragment ids and shape indices equal; criterion values to 5e-6 in the first "
              "cycle and 1.3e-3 after splits).\n")
    return f"""
## 3. One-dimensional compression

{scene}
{status}
{TABLE}
{_pack_row(run.name, v, run)}

({commit(run.record)}; {when(run.record)}.)

{_level_table(run, v)}
{big2}
- **Yield stress** {_mpa(v.get('yield_stress'))}: where the two straight parts of ln e
  against ln sigma meet (least-squares fit of two lines continuous at the break, every
  break point tried: `breakage_analysis.yield_stress`). Slope before it
  {_f(v.get('slope_before'), '.3f')}, after it (the normal compression line, {v.get('after', 0)} levels)
  **{_f(v.get('ncl_slope'), '.3f')}**.{pred}
- **Straightness of the NCL**: {_straightness(v)}
- **Fractal dimension** of the last grading, fitted over D = {fit_range[0]:g} to {fit_range[1]:g} m
  (from the comminution limit, below which nothing breaks, to just under the grains'
  size): {_f(v.get('df_number'), '.2f')} from the count N(d >= D) ~ D^(-D_f),
  {_f(v.get('df_mass'), '.2f')} from the mass passing M(d < D)/M ~ D^(2 - D_f). Experiments
  in 3D give D_f ~ 2.5-2.6 (crushed rock and sand; Sammis et al. 1987, McDowell and Bolton
  1998), which corresponds to ~1.5-1.6 for 2D grains counted by area-equivalent diameter
  (one dimension less); Ben-Nun and Einav (2010), with 2D crushable DEM, found the ultimate
  dimension insensitive to the initial porosity, grading and crushing criterion. The
  range fitted here is less than half a decade (the comminution limit is 0.375 grain
  diameters to keep the time step, which follows the smallest fragment, affordable), so
  D_f is that of the first generations of fragments, not of an ultimate grading.{_halves(plan)}
  {_fractal_trend(v)}
- **Mass** over the run: largest |m - m0|/m0 over the levels {v['mass_change']:.1e}
  (target 1e-12): {_verdict(v['mass_change'] <= 1e-12)}. **Particles lost**: {v['lost']}
  (present at the end = grains + one per split).
{ranks}
![compression](figures/breakage_compression.png)

![grading](figures/breakage_grading.png)
{_scaled_section(plan, packs.get("compression-scaled"), commit, when, fit_range)}"""


def _scaled_section(plan, scaled, commit, when, fit_range):
    """The compression-scaled run ('' without it): the same scene with density scaling and a
    lower comminution limit, its level table and verdicts."""
    if scaled is None:
        return ""
    run, v = scaled
    stresses = ", ".join(f"{s / 1e6:g}" for s in plan.stresses + plan.scaled_more_stresses)
    status = ("" if v["complete"] else
              f" The run was stopped after {v['levels']} of its "
              f"{len(plan.stresses) + len(plan.scaled_more_stresses)} levels (it continues "
              "from its last restart when the command is given again); the numbers are of "
              "those levels.")
    return f"""
### 3b. The same scene with density scaling and a comminution limit of {plan.scaled_min_diameter:g} m

`compression-scaled`: the scene, criterion, seed and strengths above, on 1 rank, with
`--density-scaling` (docs/breakage.md 6c: a fragment whose rotational time scale would
fall below twice the packing's first is made heavier, so the time step stays the input's) and
`--min-diameter {plan.scaled_min_diameter:g}` ({plan.scaled_min_diameter / GRAIN:.3g} grain
diameters instead of {plan.min_diameter / GRAIN:.3g}: about two more generations of
halvings), bar stresses {stresses} MPa.{status}

{TABLE}
{_pack_row(run.name, v, run)}

({commit(run.record)}; {when(run.record)}.)

{_level_table(run, v)}
- **Yield stress** {_mpa(v.get('yield_stress'))}; NCL slope {_f(v.get('ncl_slope'), '.3f')}
  over {v.get('after', 0)} levels.
- **Straightness of the NCL**: {_straightness(v)}
- **Fractal dimension**, fitted over D = {plan.scaled_min_diameter:g} to {fit_range[1]:g} m:
  {_f(v.get('df_number'), '.2f')} (count), {_f(v.get('df_mass'), '.2f')} (mass).
  {_fractal_trend(v)}
- **Mass**: largest |m - m0|/m0 over the levels {v['mass_change']:.1e} (true masses;
  target 1e-12): {_verdict(v['mass_change'] <= 1e-12)}. **Particles lost**: {v['lost']}.

![compression, density scaling](figures/breakage_compression_scaled.png)

![grading, density scaling](figures/breakage_grading_scaled.png)
"""


def _level_table(run, v):
    """Level by level: e, the local slope d ln e / d ln sigma, e_p and the area lost,
    particles, and the fractal dimension of the grading (number, mass; r2) over the fit
    range."""
    rows = []
    have = run.particle_area is not None
    for k in range(len(run.stress)):
        local = "" if k == 0 else f"{v['local_slopes'][k - 1]:.3f}"
        fr = v.get("fractal_per_level", {}).get(k + 1)
        df = ("- | -" if fr is None else
              f"{fr[0]:.2f} ({fr[1]:.2f}) | {fr[2]:.2f} ({fr[3]:.2f})")
        ep = (f"{run.void_ratio_particles[k]:.4f} | {100 * run.area_lost[k]:.2f} %" if have
              else "- | -")
        rows.append(f"| {k + 1} | {run.stress[k] / 1e6:.3g} | {run.void_ratio[k]:.4f} | {local} | "
                    f"{ep} | {int(run.particles[k])} | {int(run.broken[k])} | {df} |")
    return ("| level | bar stress (MPa) | e | d ln e / d ln sigma from the level before | "
            "e_p | solid area lost | particles | broken so far | D_f, number (r2) | "
            "D_f, mass (r2) |\n"
            "|---|---|---|---|---|---|---|---|---|---|\n" + "\n".join(rows) + "\n\n"
            "(e from the masses, A_s = sum m/(rho t); e_p from the particles' own area A_p, "
            "which each split lowers by the corners it loses at its crack's ends (the density "
            "rule keeps the mass, docs/breakage.md 4); D_f of each level's grading over the "
            "fit range below; '-': no particle in a part of the range yet.)\n")


def _area_note(v):
    """What the area lost does to the void ratio at the last level."""
    if "area_lost" not in v:
        return ""
    text = (f"\n- **Solid area lost** at the last level: {100 * v['area_lost']:.2f} % of the "
            f"grains' area; e {v['e_last']:.4f} from the masses, e_p {v['e_particles']:.4f} "
            "from the particles' own area. The masses count the lost corners as solid, "
            "while the packing may have compacted into them: had the fragments kept the "
            f"area, e would lie between {v['e_last']:.4f} (no lost corner filled) and e_p "
            f"A_p/A_s = {v['e_particles'] * (1 - v['area_lost']):.4f} (every one filled).")
    if "ncl_particles_slope" in v:
        text += (f" From e_p the line through the same levels has the slope "
                 f"{v['ncl_particles_slope']:.3f} (r2 {v['ncl_particles_r2']:.4f}), against "
                 f"{v['ncl_line_slope']:.3f} from e.")
    return text


def _straightness(v):
    return _line(v) + _at_limit(v) + _area_note(v)


def _at_limit(v):
    """How much of the last grading is below the comminution limit (it no longer breaks)."""
    b = v.get("below_limit")
    if b is None:
        return ""
    text = (f" At the last level {100 * b:.0f} % of the mass is in particles below the "
            "comminution limit, which no longer break")
    if b < 0.5:
        return text + "."
    return (text + ": the last levels compress a packing crushed down to the limit, so "
            "this line is not yet that of continued crushing through self-similar "
            "generations, which needs a lower limit.")


def _line(v):
    k = v.get("local_slopes", [])
    grow = [b / a for a, b in zip(k[:-1], k[1:]) if a < 0 and b < 0]
    trend = ""
    if len(grow) >= 2 and min(grow[-2:]) > 1.2:
        trend = (f" The local slope d ln e / d ln sigma (table above) still grows at the last "
                 f"levels, x{grow[-2]:.2f} and x{grow[-1]:.2f} per level, to "
                 f"{k[-1]:.3f}: the compression line is still steepening at the last level, "
                 "not yet straight, so validation 3's straight NCL is **not shown**.")
    if "ncl_line_slope" not in v:
        return (f"a free line needs 3 levels at or above the yield stress, the run has "
                f"{v.get('after', 0)}.{trend}")
    return (f"one free straight line through the {v['after']} levels at and above the yield "
            f"stress has the slope {v['ncl_line_slope']:.3f}, r2 {v['ncl_line_r2']:.4f}; e "
            f"departs from it by at most {100 * v['ncl_line_dev']:.2f} % (the largest |ln e - "
            f"line|).{trend}")


def _halves(plan):
    if plan.criterion == "bem":
        return ""
    g = [GRAIN / 2 ** (k / 2) for k in (1, 2, 3)]
    return (f" The `{plan.criterion}` crack passes through the centroid: it halves the "
            "centrally symmetric grains, and leaves each fragment at least 4/9 of its parent "
            "(Winternitz), so the sizes come in generations near d0 / sqrt(2)^k ("
            + ", ".join(f"{d:.3f}" for d in g) + " m: the steps of the grading figure), a "
            "staircase rather than a continuous distribution.")


def _fractal_trend(v):
    """The mass D_f level by level, and whether the two fits agree (a power law would give
    one D_f for both)."""
    per = [(k, f) for k, f in sorted(v.get("fractal_per_level", {}).items()) if f is not None]
    if not per:
        return "No level has fragments across the range fitted yet."
    path = ", ".join(f"{f[2]:.2f}" for _, f in per)
    last = per[-1][1]
    agree = abs(last[0] - last[2]) <= 0.1 * max(abs(last[2]), 1.0) and min(last[1], last[3]) > 0.98
    closer = abs(last[2] - 1.55) < abs(per[0][1][2] - 1.55)
    return (f"Level by level (levels {per[0][0]}-{per[-1][0]}) the mass D_f went {path}"
            + (", towards the experiments' ~1.5-1.6 as more grains broke. " if closer and
               len(per) > 1 else ". ")
            + ("At the last level the count and mass fits agree and both lines are straight "
               f"(r2 {last[1]:.3f}, {last[3]:.3f}): a power law over the range."
               if agree else
               f"At the last level the count gives {last[0]:.2f} and the mass {last[2]:.2f}, "
               f"with r2 {last[1]:.2f} and {last[3]:.2f}: a power law would give one D_f for "
               "both with straight lines, so the grading is **not yet fractal** over the "
               "range fitted."))


def _two_ranks_big(plan, big, two, commit, when, numbers):
    """The 1-vs-2-rank table of the full-size compression ('' without both runs); a 1-rank
    run of a longer programme is compared over the 2-rank run's levels."""
    if big is None or two is None:
        return ""
    (r1, v1), (r2, v2) = big, two
    common = ""
    if len(r1.stress) > len(r2.stress) and v2["complete"]:
        r1 = r1.first(len(r2.stress))
        v1 = numbers(r1)
        common = (f" The 1-rank run went on to {len(big[0].stress)} levels; it is compared "
                  f"here as it stood after the 2-rank run's {len(r2.stress)} (its times are "
                  "not known per level: n/a).")

    def rel(key):
        a, b = v1.get(key), v2.get(key)
        return "" if a is None or b is None or a == 0 else f" ({b / a - 1:+.1%})"

    y1, y2 = v1.get("yield_stress"), v2.get("yield_stress")
    stopped = ("" if v2["complete"] else
               f" The 2-rank run had finished {v2['levels']} of its {len(plan.stresses)} "
               "levels when the page was written (a stopped run continues from its last "
               "restart when the command is given again); its row is of those levels, so "
               "compare it with the 1-rank run level by level (below).")
    n = min(len(r1.stress), len(r2.stress))
    levels = "\n".join(
        f"| {k + 1} | {r1.stress[k] / 1e6:.3g} | {r1.void_ratio[k]:.4f} | {r2.void_ratio[k]:.4f} "
        f"| {r2.void_ratio[k] / r1.void_ratio[k] - 1:+.2%} | {int(r1.particles[k])} | "
        f"{int(r2.particles[k])} |" for k in range(n))
    return f"""
The same run on 2 ranks (`mpiexec -n 2`, each rank owning half of the grains; the same
input, options and seed):

{TABLE}
{_pack_row('1 rank', v1, r1)}
{_pack_row('2 ranks', v2, r2)}

(2 ranks: {commit(r2.record)}; {when(r2.record)}.) On 2 ranks: yield stress
{_mpa(y2)} against {_mpa(y1)}{rel('yield_stress')}, NCL slope
{_f(v2.get('ncl_slope'), '.3f')} against {_f(v1.get('ncl_slope'), '.3f')}{rel('ncl_slope')},
D_f (number) {_f(v2.get('df_number'), '.2f')} against {_f(v1.get('df_number'), '.2f')},
{v2['broken']} against {v1['broken']} splits{rel('broken')}, mass change
{v2['mass_change']:.1e} against {v1['mass_change']:.1e}, {v2['lost']} and {v1['lost']}
particles lost. The forces are summed in another order on 2 ranks and a DEM is chaotic:
the difference in the last bits grows, the two runs break other grains at other cycles
from the first levels on, and they are compared by these statistics, not event by
event.{stopped}{common}

| level | bar stress (MPa) | e, 1 rank | e, 2 ranks | e: 2 / 1 - 1 | particles, 1 rank | particles, 2 ranks |
|---|---|---|---|---|---|---|
{levels}
"""
