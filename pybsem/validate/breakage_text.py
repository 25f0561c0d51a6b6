"""Formatting shared by the sections of docs/breakage-validation.md
(:mod:`pybsem.validate.breakage_page`, :mod:`pybsem.validate.breakage_compression`): numbers
or n/a, stresses in MPa, verdicts, and the table row of a packing run."""

from __future__ import annotations


def _f(v, fmt=".3g"):
    return "n/a" if v is None or v == "" else format(v, fmt)


def _mpa(v):
    return "n/a" if v is None else f"{v / 1e6:.3g} MPa"


def _verdict(ok):
    return "holds" if ok else "**does not hold**"


def _pack_row(name, v, run):
    y = v.get("yield_stress")
    return (f"| {name} | {run.initial_particles} | {v['levels']}{'' if v['complete'] else ' (stopped)'} | "
            f"{_mpa(y)} | {_f(v.get('ncl_slope'), '.3f')} | {_f(v.get('df_number'), '.2f')} "
            f"(r2 {_f(v.get('r2_number'), '.3f')}) | {_f(v.get('df_mass'), '.2f')} | "
            f"{v['broken']} | {v['particles']} | {v['mass_change']:.1e} | {v['lost']} | "
            f"{_f(run.record.get('cpu_s_per_rank') and run.record['cpu_s_per_rank'] / 60, '.1f')} | "
            f"{_f(run.time_steps[1] / run.time_steps[0] if run.time_steps else None, '.2f')} | "
            f"{_f(run.cost[0] if run.cost else None, '.3g')} | "
            f"{_f(run.cost[2] if run.cost else None, '.2g')} |")


TABLE = ("| run | grains | levels | yield stress | NCL slope d ln e / d ln sigma | D_f (number) | "
         "D_f (mass) | broken | particles at end | max mass change | lost | CPU (min per rank) | "
         "last / first time step | DEM steps | us per particle-step |\n"
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
