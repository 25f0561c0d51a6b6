"""``python -m pybsem.validate.breakage``: the breakage validation, runs and page.

Runs ``python -m pybsem.crush`` (docs/breakage.md) for the four validations of
docs/breakage-validation.md, each into its own directory under ``--runs``, then writes
the page, its figures and CSVs (:mod:`pybsem.validate.breakage_report`):

1. ``single-<criterion>``: the deterministic single particle (a disk, strength S) with
   every criterion;
2. ``weibull-d<D>``: ``--single --n N`` with Weibull strengths at three diameters;
3. ``compression``: one-dimensional compression of ``inputs/compression1d.in`` (50 x 40 =
   2000 grains) with the ``octahedral`` criterion, on 2 ranks (``--ranks``); with
   ``--ranks 1`` also ``compression-2ranks``, the same run on 2 ranks (the statistics on 1
   and 2 ranks at 2000 grains); ``compression-scaled``, the same scene on 1 rank with
   ``--density-scaling`` (docs/breakage.md 6c), a lower comminution limit and a longer
   programme (more generations of fragments);
4. ``criteria-<criterion>``: the same input at 14 x 14 = 196 grains with each criterion,
   and ``criteria-octahedral-2ranks``, the octahedral one again on 2 ranks (validation 3's
   statistics on 1 and 2 ranks).

A run whose ``run.json`` records the same command is not repeated (``--rerun`` repeats
it); ``run.json`` keeps the commit, the start and end (UTC) and the wall time, which the
page quotes. ``--quick`` runs tiny versions of everything (tests; a few minutes).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import resource
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from .._files import atomic_write_text

PROG = "python -m pybsem.validate.breakage"
def _checkout() -> Path:
    """The repository whose ``inputs/`` the runs use: the current folder (an installed
    pybsem lives in site-packages, away from the inputs), else the one above the package
    (an editable install)."""
    for root in (Path.cwd(), Path(__file__).resolve().parents[2]):
        if (root / "inputs" / "compression1d.in").is_file():
            return root.resolve()
    return Path.cwd().resolve()


REPO = _checkout()
INPUT = REPO / "inputs" / "compression1d.in"
SHAPES = REPO / "inputs" / "shapes.txt"
CRITERIA = ("bem", "average", "octahedral", "max-force")
GRAIN = 0.04            # m: the area-equivalent diameter of the input's polygons
SPACING = 0.043         # m: the input's site spacing 2 rb + gap


@dataclass(frozen=True)
class Plan:
    """What is run: Weibull parameters, sizes and counts, the loading programme (bar
    stresses, Pa) and the scenes (nx, nlayer) of validations 3 and 4."""

    m: float = 3.0
    sigma0: float = 1.0e6
    strength: float = 1.0e6              # validation 1
    single_n: int = 200
    diameters: tuple = (0.02, 0.04, 0.08)
    stresses: tuple = (1.5e5, 3e5, 6e5, 1e6, 1.6e6, 2.5e6)
    more_stresses: tuple = (4e6, 6.3e6)  # validation 3's 1-rank run goes on: its NCL
    scene: tuple = (50, 40)
    criterion: str = "octahedral"        # validation 3's
    criteria_scene: tuple = (14, 14)
    ranks: int = 2                       # of validation 3's run
    weibull_steps: int = 25              # single: stress step sigma_37(d) / weibull_steps
    min_diameter: float = 0.015          # m: the comminution limit (0.375 grain diameters)
    max_cycles: int = 2
    seed: int = 7
    restart_every: int = 1               # packing runs: a restart after every cycle, so a
                                         # stopped run resumes (run_one) where it stopped
    # validation 3 once more on 1 rank with density scaling (breakage.md 6c) and a lower
    # comminution limit: more generations of fragments at the time step of the first
    # levels (0: not run)
    scaled_min_diameter: float = 0.007   # m: 0.175 grain diameters
    scaled_more_stresses: tuple = (4e6, 6.3e6, 1e7, 1.6e7)   # after `stresses`

    def forces(self, nx, more=()):
        """Bar forces F = sigma W t of the programme (and the stresses ``more`` after it)
        for a scene nx wide (t = 1 m)."""
        width = (nx + 0.5) * SPACING
        return [s * width for s in self.stresses + tuple(more)]


QUICK = Plan(single_n=12, stresses=(3e5, 1e6, 2e6, 4e6), more_stresses=(), scene=(4, 3),
             criteria_scene=(4, 3), max_cycles=3, scaled_min_diameter=0.01,
             scaled_more_stresses=())


def commit_of(repo=REPO):
    """(HEAD's hash, the tracked files of pybsem/ and inputs/ that differ from it)."""
    try:
        head = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
        changed = subprocess.run(["git", "-C", str(repo), "diff", "--name-only", "HEAD", "--",
                                  "pybsem", "inputs"], capture_output=True, text=True,
                                 check=True).stdout.split()
    except (OSError, subprocess.CalledProcessError):
        return "unknown", ["(no git)"]
    return head, changed


def crush_runs(plan: Plan):
    """(name, arguments of python -m pybsem.crush, ranks) of every run of the plan."""
    weib = ["--weibull-m", repr(plan.m), "--sigma0", repr(plan.sigma0), "--d0", repr(GRAIN)]
    runs = []
    for c in CRITERIA:
        runs.append((f"single-{c}", ["--single", "--diameter", repr(GRAIN), "--strength",
                                     repr(plan.strength), "--stress-step",
                                     repr(plan.strength / 20.5), "--criterion", c], 1))
    for d in plan.diameters:
        step = plan.sigma0 * (GRAIN / d) ** (2.0 / plan.m) / plan.weibull_steps
        runs.append((f"weibull-d{d:g}", ["--single", "--diameter", repr(d), "--n",
                                         str(plan.single_n), "--seed", "11", "--criterion",
                                         "bem", "--stress-step", repr(step)] + weib, 1))

    def packing(nx, nlayer, criterion, more=(), min_diameter=plan.min_diameter):
        return ([str(INPUT), "--var", "nx", str(nx), "--var", "nlayer", str(nlayer),
                 "--var", "shapes", str(SHAPES), "--criterion", criterion, "--seed",
                 str(plan.seed), "--min-diameter", repr(min_diameter), "--max-cycles",
                 str(plan.max_cycles), "--restart-every", str(plan.restart_every),
                 "--levels"] + [repr(f) for f in plan.forces(nx, more)] + weib)

    runs.append(("compression", packing(*plan.scene, plan.criterion,
                                        plan.more_stresses if plan.ranks == 1 else ()),
                 plan.ranks))
    if plan.ranks == 1:     # validation 3's statistics on 1 and 2 ranks, at its own size
        runs.append(("compression-2ranks", packing(*plan.scene, plan.criterion), 2))
    if plan.scaled_min_diameter:
        runs.append(("compression-scaled", packing(
            *plan.scene, plan.criterion, plan.scaled_more_stresses,
            plan.scaled_min_diameter) + ["--density-scaling"], 1))
    for c in CRITERIA:
        runs.append((f"criteria-{c}", packing(*plan.criteria_scene, c), 1))
    # the same statistics on 1 and 2 ranks: validation 3's criterion on the smaller scene
    runs.append((f"criteria-{plan.criterion}-2ranks", packing(*plan.criteria_scene,
                                                              plan.criterion), 2))
    return runs


def _children_cpu() -> float:
    """CPU seconds (user + system) of the finished child processes (mpiexec's ranks
    included, once mpiexec has waited for them)."""
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _mpi(cmd, ranks):
    if ranks == 1:
        return cmd
    # the mpiexec beside this Python (the MPI that mpi4py was built with), else PATH's
    near = Path(sys.executable).parent / "mpiexec"
    return [str(near) if near.exists() else "mpiexec", "-n", str(ranks)] + cmd


def run_one(name, args, ranks, runs_dir: Path, rerun=False, say=print):
    """Run ``python -m pybsem.crush ARGS --out runs_dir/name`` unless its run.json records
    the same command and a success; returns the run.json dict. A run of the same command
    that stopped (killed, or failed) after writing a restart (``--restart-every``) is
    continued with ``--resume`` (unless ``rerun``); run.json then keeps every part (start,
    end, wall, CPU), its start is the first part's, its wall and CPU times the sums."""
    out = runs_dir / name
    cmd = _mpi([sys.executable, "-m", "pybsem.crush"] + args + ["--out", str(out), "--quiet"],
               ranks)
    record = out / "run.json"
    old = json.loads(record.read_text()) if record.exists() and not rerun else None
    same = old is not None and old.get("command") == cmd[cmd.index("-m"):]
    if same and old.get("returncode") == 0:
        say(f"{name}: kept (run at {old['start']}, commit {old['commit'][:7]})")
        return old
    more = None if same or old is None else _more_levels(old.get("command"), cmd[cmd.index("-m"):])
    resume = (same or more is not None) and (out / "restart" / "state.json").is_file()
    out.mkdir(parents=True, exist_ok=True)
    head, changed = commit_of()
    start = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())
    t0 = time.perf_counter()
    say(f"{name}: {'resuming' if resume else 'running'} ({ranks} rank{'s' if ranks > 1 else ''}) ...")
    part = {"commit": head, "dirty": bool(changed), "changed": changed, "start": start,
            "end": None, "wall_s": None, "cpu_s_per_rank": None, "returncode": None,
            "load_average": os.getloadavg()[0]}
    parts = (old.get("parts") or [_as_part(old)]) if resume else []
    info = {"name": name, "command": cmd[cmd.index("-m"):], "ranks": ranks, **part,
            "start": parts[0]["start"] if parts else start, "parts": parts + [part]}
    # written first too: a run stopped from outside keeps its commit and start
    atomic_write_text(record, json.dumps(info, indent=2) + "\n")
    run = _mpi([sys.executable, "-m", "pybsem.crush", "--resume", str(out), "--quiet"]
               + (["--levels"] + more if more else []), ranks) if resume else cmd
    cpu0 = _children_cpu()
    with open(out / "stderr.txt", "a" if resume else "w") as err:
        rc = subprocess.call(run, stdout=subprocess.DEVNULL, stderr=err, cwd=REPO)
    part.update(end=time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
                wall_s=time.perf_counter() - t0, returncode=rc,
                cpu_s_per_rank=(_children_cpu() - cpu0) / ranks,
                load_average=max(part["load_average"], os.getloadavg()[0]))
    done = info["parts"]
    info.update(end=part["end"], returncode=rc, load_average=max(p["load_average"] for p in done),
                wall_s=sum(p["wall_s"] or 0.0 for p in done),
                cpu_s_per_rank=sum(p["cpu_s_per_rank"] or 0.0 for p in done))
    atomic_write_text(record, json.dumps(info, indent=2) + "\n")
    state = "done" if rc == 0 else f"FAILED (exit {rc}, see {out / 'stderr.txt'})"
    say(f"{name}: {state} in {part['wall_s']:.0f} s")
    return info


def _more_levels(old, new):
    """The levels of ``new`` (a crush command line) when it is ``old`` with more levels after
    old's (the programme continued past its end: ``--resume DIR --levels ...``), else None."""
    from ..crush.checkpoint import split_levels

    if not old or "--levels" not in old or "--levels" not in new:
        return None
    (rest0, lv0), (rest1, lv1) = split_levels(old), split_levels(new)
    if rest0 != rest1 or len(lv1) <= len(lv0) or lv1[:len(lv0)] != lv0:
        return None
    return lv1


def _as_part(rec):
    """The part of a run record written before parts were kept (its own times)."""
    keys = ("commit", "dirty", "changed", "start", "end", "wall_s", "cpu_s_per_rank",
            "returncode", "load_average")
    return {k: rec.get(k) for k in keys}


def _parser():
    p = argparse.ArgumentParser(
        prog=PROG, formatter_class=argparse.RawDescriptionHelpFormatter,
        description=__doc__.split("\n\n", 1)[1],
        epilog=("outputs: OUT/breakage-validation.md, OUT/figures/breakage_*.png and "
                "breakage_*.csv; the runs' own outputs stay in --runs.\n\nexamples:\n"
                f"  {PROG} --out docs                   # everything (hours: not yet run to its end)\n"
                f"  {PROG} --out docs --only compression\n"
                f"  {PROG} --out docs --report-only     # the page from the runs kept\n"
                f"  {PROG} --quick --out /tmp/bv --runs /tmp/bv/runs"))
    p.add_argument("--out", default="docs", help="where the page and figures/ go (default docs)")
    p.add_argument("--runs", default="out/breakage-validation",
                   help="directory of the runs (default out/breakage-validation)")
    p.add_argument("--quick", action="store_true",
                   help="tiny scenes and counts (minutes; the numbers are not the page's)")
    p.add_argument("--ranks", type=int, choices=(1, 2), default=2,
                   help="ranks of validation 3's compression (default 2, mpiexec -n 2); with "
                        "1, also compression-2ranks: the same run on 2 ranks")
    p.add_argument("--only", nargs="+", metavar="NAME",
                   help="run only these (prefixes: single, weibull, compression, criteria)")
    p.add_argument("--rerun", action="store_true", help="repeat runs kept from before")
    p.add_argument("--report-only", action="store_true", help="no runs: the page from --runs")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


def main(argv=None) -> int:
    a = _parser().parse_args(argv)
    plan = dataclasses.replace(QUICK if a.quick else Plan(), ranks=a.ranks)
    runs_dir = Path(a.runs).resolve()
    say = (lambda msg: None) if a.quiet else (lambda msg: print(msg, flush=True))
    runs = crush_runs(plan)
    if not a.report_only and not INPUT.is_file():
        print(f"python -m pybsem.validate.breakage: {INPUT} not found: run it from the "
              "top folder of a pybsem checkout (it uses inputs/compression1d.in and "
              "inputs/shapes.txt)", file=sys.stderr)
        return 2
    if not a.report_only:
        for name, args, ranks in runs:
            if a.only and not any(name.startswith(o) for o in a.only):
                continue
            run_one(name, args, ranks, runs_dir, a.rerun, say)
    from .breakage_report import write_report

    page = write_report(plan, runs, runs_dir, Path(a.out), quick=a.quick)
    say(f"wrote {page}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
