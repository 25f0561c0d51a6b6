"""python -m pybsem.crush: crushing tests driven through LAMMPS (docs/breakage.md).

Two modes: ``--single``, the single-particle test of :mod:`pybsem.crush.single` (one
particle or many, ``--n``; one rank), and ``INPUT``, the crushing of a packing defined by a
LAMMPS input (:mod:`pybsem.crush.packing`, ``inputs/crushing.in``; one rank or several
under ``mpiexec``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from .._files import atomic_write_text
from ..breakage.criteria import BEM_CRITERIA, CRITERIA
from ..breakage.weibull import Deterministic, Weibull, fit_modulus
from .evaluators import DEFAULT_CACHE_BYTES
from .outputs import table, write_packing

PROG = "python -m pybsem.crush"

RESUME_OPTIONS = ("resume", "quiet", "plot", "restart_every", "stop_after", "bem_cache_mb")

COLUMNS = ["particle", "strength", "broke", "level", "brazilian_stress", "bar_reaction",
           "criterion", "criterion_value", "crack_x", "crack_y", "normal_x", "normal_y",
           "area_parent", "area_minus", "area_plus", "density_factor", "mass_before",
           "mass_after", "n_atoms_after", "screened_levels"]


def _parser():
    p = argparse.ArgumentParser(
        prog=PROG,
        description=(
            "Crushing tests through LAMMPS and the pybsem plugin (docs/breakage.md).\n\n"
            "Packing mode, INPUT: a LAMMPS input with the scene (inputs/crushing.in and its "
            "contract: fixes shapes, bar, qs, walls xlo, xhi, ylo; variables levels, Mbar, "
            "Cbar; no run). For each bar force level the DEM runs to the quasi-static "
            "criteria, every particle's criterion is compared with its strength, the "
            "failing particles are split (all in one cycle), and cycles repeat until one "
            "breaks nothing (--max-cycles); fragments draw strengths for their own area. "
            "Under mpiexec -n K the DEM runs on K ranks; every rank reads the same dump, "
            "the particles' criteria are divided among the ranks (id mod K) and the "
            "verdicts gathered, so every rank splits the same particles. "
            "--restart-every/--stop-after write a restart after a cycle, --resume DIR "
            "continues it.\n\n"
            "Single-particle crushing test, --single (one rank): a disk of diameter D on a "
            "fixed floor under a force-driven bar. Load levels raise the bar force so that "
            "the Brazilian stress 2F/(pi D t) grows by --stress-step per level; at each "
            "level the DEM (LAMMPS with the pybsem plugin) runs to the quasi-static "
            "criteria and the criterion is compared with the particle's strength. The "
            "first level that reaches it breaks the disk along the criterion's crack into "
            "two fragments (mass conserved), after the specimen is unloaded. With --n N, N "
            "particles are tested one after the other, each with its own strength."),
        epilog=(
            "packing outputs in --out DIR: breakage.csv (one row per broken particle: level, "
            "cycle, id, criterion value, strength, crack point and normal (global), fragment "
            "ids and areas), levels.csv (per level: bar force and stress, void ratio, "
            "particles, mass, broken so far), grading.csv (per level: area-equivalent "
            "diameter, mass fraction passing), cycles.csv (per cycle: candidates, evaluated, "
            "screened, BEM evaluators built and reused with their seconds, evicted, the most "
            "bytes their cache held), summary.json "
            "(complete, mass change over the run, shapes added, friction history counts), "
            "crush.log, lammps.log, dumps/, restart/ (with --restart-every or --stop-after), "
            "stress/cycle_NNNN.h5 (with --save-cycles or --stress-every); with --plot "
            "compression.png, grading.png and packing_sigma1.png. The CSV files and "
            "summary.json are rewritten after every level.\n"
            "single outputs in --out DIR: breakage.csv (one row per particle: strength, breaking "
            "level, Brazilian stress, criterion value, crack point and normal in the "
            "particle's frame, fragment areas, masses before and after the split), "
            "summary.json (counts; with --n >= 3 the Weibull modulus fitted to the "
            "breaking stresses), crush.log (the progress lines), particle_NNNN/ (the "
            "LAMMPS log and contact dumps of each test), survival.png with --plot.\n\n"
            "examples:\n"
            f"  {PROG} inputs/crushing.in --strength 1.2e6 --criterion average "
            "--min-diameter 0.03 --var nx 4 --var nlayer 3 --out out/crush\n"
            f"  {PROG} --single --diameter 0.04 --strength 1e6 --out out/crush1\n"
            f"  {PROG} --single --diameter 0.04 --n 200 --weibull-m 3 --sigma0 1e6 "
            "--d0 0.04 --seed 1 --criterion average --plot"),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("input", nargs="?", help="LAMMPS input of the packing (packing mode)")
    p.add_argument("--single", action="store_true", help="the single-particle test")
    p.add_argument("--levels", type=float, nargs="+",
                   help="packing: bar force levels (N, > 0; default: the input's variable "
                        "levels); with --resume, the run's own levels followed by more: the "
                        "programme continues past its end")
    p.add_argument("--min-diameter", type=float, default=0.0,
                   help="packing: area-equivalent diameter (m) below which a particle never "
                        "breaks (the comminution limit; default 0)")
    p.add_argument("--min-fragment", type=float, default=0.0, metavar="F",
                   help="packing: smallest fragment as a fraction of the fragments' area "
                        "(0..0.4): a crack that would leave less is moved parallel to itself "
                        "towards the centroid until the smaller fragment has F "
                        "(docs/breakage.md 4); default 0: the crack through the critical "
                        "point")
    p.add_argument("--density-scaling", action="store_true",
                   help="packing: a fragment whose rotational time scale sqrt(I/kn)/r_b "
                        "would fall below twice the packing's first gets its mass and inertia "
                        "multiplied by one factor so that it does not, and the time step "
                        "stays the input's (the dynamics change, not the quasi-static "
                        "states; masses, void ratio and gradings use the true masses; "
                        "docs/breakage.md 6c)")
    p.add_argument("--max-cycles", type=int, default=20,
                   help="packing: breakage cycles per level at most (default 20)")
    p.add_argument("--bem-cache-mb", type=float, default=DEFAULT_CACHE_BYTES / 2 ** 20,
                   metavar="MB",
                   help="packing, bem criteria: bound of each rank's cache of BEM evaluators "
                        "(MiB; least recently used evicted first and rebuilt when their shape "
                        "comes again, the same values; inf: no bound; default "
                        f"{DEFAULT_CACHE_BYTES / 2 ** 20:g}, about 70 octagons of the 1D "
                        "compression scene); a --resume may change it")
    p.add_argument("--var", nargs=2, action="append", default=[], metavar=("NAME", "VALUE"),
                   help="packing: a LAMMPS -var NAME VALUE for the input (repeatable)")
    p.add_argument("--restart-every", type=int, default=0, metavar="N",
                   help="packing: after every N-th cycle (counted over all levels) write a "
                        "LAMMPS restart and the driver's state to DIR/restart (atomically; "
                        "the previous one is removed); default 0: none")
    p.add_argument("--stop-after", type=int, default=0, metavar="N",
                   help="packing: stop after N cycles in all, with the restart written and "
                        "the outputs so far (summary.json: complete false); default 0: run "
                        "the whole programme")
    p.add_argument("--resume", metavar="DIR",
                   help="packing: continue the run whose --out was DIR from its last restart "
                        "(DIR/restart/state.json), with the options it was started with; "
                        "only --quiet, --plot, --restart-every, --stop-after, "
                        "--bem-cache-mb and --levels (the run's levels followed by more) "
                        "may be given besides; start it from the directory the run was "
                        "started in")
    p.add_argument("--save-cycles", type=int, nargs="+", default=[], metavar="N",
                   help="packing: cycles (counted over all levels, from 1) whose stress file "
                        "DIR/stress/cycle_NNNN.h5 is written: the BEM stress of the particles "
                        "the criterion evaluated (pybsem.stress, the criterion's load model, "
                        "its grid, trusted points, sigma_1 stored)")
    p.add_argument("--stress-every", type=int, default=0, metavar="K",
                   help="packing: also write the stress file of every K-th cycle (default 0)")
    p.add_argument("--diameter", type=float, default=0.04,
                   help="single: disk diameter D (m, default 0.04)")
    p.add_argument("--n", type=int, default=1, help="single: number of particles tested (default 1)")
    g = p.add_argument_group("strength (one of)")
    g.add_argument("--strength", type=float,
                   help="deterministic strength S (Pa) of every particle and fragment")
    g.add_argument("--weibull-m", type=float, help="Weibull modulus m (> 0)")
    g.add_argument("--sigma0", type=float, help="Weibull strength at the reference size (Pa)")
    g.add_argument("--d0", type=float, help="reference diameter d0 (m)")
    g.add_argument("--seed", type=int, default=1, help="random seed of the strengths (default 1)")
    p.add_argument("--criterion", choices=CRITERIA, default="bem",
                   help="breakage criterion (docs/breakage.md 2; default bem)")
    p.add_argument("--stress-step", type=float,
                   help="single: Brazilian stress added per load level (Pa; default: S/50, or "
                        "sigma_37(D)/50 for Weibull strengths)")
    p.add_argument("--max-levels", type=int, default=200,
                   help="single: load levels before a particle counts as unbroken (default 200)")
    p.add_argument("--thickness", type=float, default=1.0, help="single: thickness t (m, default 1)")
    p.add_argument("--density", type=float, default=2500.0, help="single: density (kg/m^3, default 2500)")
    p.add_argument("--kn", type=float, default=6.0e8, help="single: normal stiffness (N/m, default 6e8)")
    p.add_argument("--kt", type=float, default=1.2e7, help="single: tangential stiffness (N/m, default 1.2e7)")
    p.add_argument("--mu", type=float, default=0.5, help="single: friction coefficient (default 0.5)")
    p.add_argument("--out", default="out/crush", help="output directory (default out/crush)")
    p.add_argument("--plot", action="store_true",
                   help="also write figures: single: survival.png (the fraction of particles "
                        "unbroken against the Brazilian stress, with the model's P_s); "
                        "packing: compression.png (log e against log bar stress), "
                        "grading.png (gradings per level) and, when particles broke, "
                        "packing_sigma1.png (the last dump on which particles broke, coloured "
                        "by sigma_1, the cracks drawn; pybsem.crush.figures)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on the terminal")
    return p


def _strength_model(p, a):
    weib = (a.weibull_m, a.sigma0, a.d0)
    if a.strength is not None:
        if any(v is not None for v in weib):
            p.error("give either --strength or --weibull-m/--sigma0/--d0, not both")
        try:
            return Deterministic(a.strength)
        except ValueError as exc:
            p.error(f"--{exc}")
    if any(v is None for v in weib):
        p.error("a strength is needed: --strength S, or all of --weibull-m, --sigma0, --d0")
    try:
        return Weibull(*weib)
    except ValueError as exc:
        p.error(str(exc).replace("Weibull modulus m", "--weibull-m")
                .replace("reference diameter d0", "--d0").replace("sigma0", "--sigma0"))


def _check(p, a):
    if a.single == (a.input is not None):
        p.error("give either an INPUT file (packing mode) or --single")
    if a.single:
        for var in ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "PMI_NRANKS"):
            if int(os.environ.get(var, "1") or 1) > 1:
                p.error(f"--single runs on one rank ({var}={os.environ[var]}): start it "
                        "without mpiexec")
    if a.input is not None and not os.path.isfile(a.input):
        p.error(f"{a.input}: no such input file")
    if a.levels is not None and any(not (f > 0) for f in a.levels):
        p.error(f"--levels must be > 0 N, got {a.levels}")
    if not a.min_diameter >= 0:
        p.error(f"--min-diameter must be >= 0, got {a.min_diameter!r}")
    for name in ("restart_every", "stop_after", "stress_every"):
        if getattr(a, name) < 0:
            p.error(f"--{name.replace('_', '-')} must be >= 0, got {getattr(a, name)}")
    if any(k < 1 for k in a.save_cycles):
        p.error(f"--save-cycles must be >= 1, got {a.save_cycles}")
    if a.single and (a.restart_every or a.stop_after or a.save_cycles or a.stress_every
                     or a.density_scaling):
        p.error("--restart-every, --stop-after, --save-cycles, --stress-every and "
                "--density-scaling are options of the packing mode")
    if not a.bem_cache_mb > 0:       # nan fails too
        p.error(f"--bem-cache-mb must be > 0 (inf: no bound), got {a.bem_cache_mb!r}")
    if not 0.0 <= a.min_fragment <= 0.4:
        p.error(f"--min-fragment must be in [0, 0.4], got {a.min_fragment!r}")
    if a.max_cycles < 1:
        p.error(f"--max-cycles must be >= 1, got {a.max_cycles}")
    for name in ("diameter", "thickness", "density", "kn", "kt"):
        v = getattr(a, name)
        if not (math.isfinite(v) and v > 0):
            p.error(f"--{name} must be > 0, got {v!r}")
    if a.n < 1:
        p.error(f"--n must be >= 1, got {a.n}")
    if a.max_levels < 1:
        p.error(f"--max-levels must be >= 1, got {a.max_levels}")
    if a.stress_step is not None and not (math.isfinite(a.stress_step) and a.stress_step > 0):
        p.error(f"--stress-step must be > 0, got {a.stress_step!r}")
    if not a.mu >= 0:
        p.error(f"--mu must be >= 0, got {a.mu!r}")


def _row(k, r, criterion):
    values = [k, r.strength, int(r.broke), r.level, r.brazilian, r.reaction, criterion,
              r.value, *map(float, r.crack_point), *map(float, r.crack_normal), *r.areas,
              r.density_factor, *r.masses, r.n_atoms, r.screened]
    return dict(zip(COLUMNS, values))


def _summary(a, model, results):
    broken = [r for r in results if r.broke]
    out = {"particles": len(results), "broken": len(broken), "criterion": a.criterion,
           "diameter": a.diameter, "thickness": a.thickness,
           "strength": ({"deterministic": model.strength} if isinstance(model, Deterministic)
                        else {"weibull_m": model.m, "sigma0": model.sigma0, "d0": model.d0,
                              "seed": a.seed}),
           "screened_levels": int(sum(r.screened for r in results)),
           "max_mass_change": max((abs(r.masses[1] - r.masses[0]) / r.masses[0]
                                   for r in broken), default=0.0)}
    stresses = np.array([r.brazilian for r in broken])
    if len(broken) >= 3 and np.unique(stresses).size > 1:
        m, sig_e = fit_modulus(stresses, "mle")
        out["fit"] = {"method": "mle", "m": m, "sigma_e": sig_e,
                      "note": "fitted to the breaking levels' Brazilian stresses"}
    return out


def _plot(path, a, model, results):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = np.sort([r.brazilian for r in results if r.broke])
    n = len(results)
    fig, ax = plt.subplots(figsize=(5, 3.6))
    if s.size:
        ax.step(np.concatenate([[0.0], s]), 1.0 - np.arange(s.size + 1) / n, where="post",
                label=f"test ({n} particles, {a.criterion})")
        sig = np.linspace(0.0, 1.1 * s.max(), 200)
        area = math.pi * a.diameter ** 2 / 4
        ax.plot(sig, model.survival(sig, area), "--", label="model P_s")
    ax.set_xlabel("Brazilian stress 2F/(pi d t) (Pa)")
    ax.set_ylabel("survival probability")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _packing(a, model, out, say, comm=None, resume=None, argv=(), lines=None):
    from .packing import PackingSetup, SceneError, run_packing

    setup = PackingSetup(a.input, a.criterion, None if a.levels is None else tuple(a.levels),
                         a.min_diameter, a.max_cycles, variables=tuple(map(tuple, a.var)),
                         restart_every=a.restart_every, stop_after=a.stop_after,
                         stress_cycles=tuple(a.save_cycles), stress_every=a.stress_every,
                         min_fragment=a.min_fragment, density_scaling=a.density_scaling,
                         bem_cache_bytes=a.bem_cache_mb * 2 ** 20)
    try:
        log = run_packing(setup, model, a.seed, out, say, comm, resume=resume, argv=argv,
                          lines=lines, on_level=lambda log: write_packing(a, out, say, log,
                                                                           final=False))
    except (SceneError, RuntimeError) as exc:    # RuntimeError: no quasi-static state
        if comm is None or comm.Get_rank() == 0:
            where = "" if isinstance(exc, SceneError) else f"{a.input}: "
            print(f"{PROG}: error: {where}{exc}", file=sys.stderr)
        return 1
    if comm is not None and comm.Get_rank() != 0:
        return 0
    write_packing(a, out, say, log)
    return 0


def _resume_args(p, a, argv):
    """The options of the run to resume (its state file's command line), with the few that
    --resume may change."""
    from .checkpoint import CheckpointError, extend_levels, load_state

    given = [k for k, v in vars(a).items() if k not in RESUME_OPTIONS + ("levels",)
             and v != p.get_default(k)]
    if given:
        p.error(f"--resume DIR takes the options of the interrupted run; only --quiet, --plot, "
                f"--restart-every, --stop-after, --bem-cache-mb and a longer --levels may be "
                f"given besides (got {', '.join('--' + k.replace('_', '-') for k in given)})")
    try:
        doc = load_state(a.resume)
        if a.levels is not None:
            extend_levels(doc, a.levels)
    except CheckpointError as exc:
        p.error(str(exc))
    if doc.get("cwd") != os.getcwd():
        p.error(f"--resume {a.resume}: start it from {doc.get('cwd')} (the directory the run "
                "was started in: the input's paths are relative to it)")
    b = p.parse_args(doc["argv"])
    b.out, b.quiet, b.plot = a.resume, a.quiet, a.plot or b.plot
    b.stop_after = a.stop_after
    if a.bem_cache_mb != p.get_default("bem_cache_mb"):
        b.bem_cache_mb = a.bem_cache_mb
    if a.restart_every:
        b.restart_every = a.restart_every
    return b, doc


def main(argv=None) -> int:
    p = _parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    a = p.parse_args(argv)
    doc = None
    if a.resume is not None:
        a, doc = _resume_args(p, a, argv)
        argv = doc["argv"]
    _check(p, a)
    model = _strength_model(p, a)
    comm = None
    if a.input is not None:
        from ..stress import mpi_world

        comm = mpi_world()
    rank = comm.Get_rank() if comm is not None else 0
    out = Path(a.out)
    if rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    if comm is not None:
        comm.Barrier()
    lines = []

    def say(msg):
        lines.append(msg)
        if not a.quiet and rank == 0:
            print(msg, flush=True)

    try:
        if a.input is not None:
            return _packing(a, model, out, say, comm, resume=doc, argv=argv, lines=lines)
        return _single(a, model, out, say)
    finally:
        if rank == 0:
            atomic_write_text(out / "crush.log", "\n".join(lines) + "\n")


def _single(a, model, out, say):
    from .single import SingleSetup, disk_solver, run_single

    area = math.pi * a.diameter ** 2 / 4
    strengths = model.sample(np.full(a.n, area), np.random.default_rng(a.seed))
    ref = model.strength if isinstance(model, Deterministic) else float(model.sigma_37(a.diameter))
    setup = SingleSetup(a.diameter, a.stress_step or ref / 50.0, a.criterion, a.max_levels,
                        a.thickness, a.density, a.kn, a.kt, a.mu)
    bem = disk_solver(setup) if a.criterion in BEM_CRITERIA else None
    results = []
    t0 = time.perf_counter()
    for k, S in enumerate(strengths, start=1):
        work = out / f"particle_{k:04d}"
        work.mkdir(exist_ok=True)
        r = run_single(setup, float(S), work, log=str(work / "log.lammps"), bem=bem)
        results.append(r)
        state = (f"broke at level {r.level} (2F/(pi d t) = {r.brazilian:.6g} Pa, "
                 f"{a.criterion} {r.value:.6g} Pa), fragments {r.areas[1]:.6g} + "
                 f"{r.areas[2]:.6g} m^2" if r.broke else f"unbroken after {r.levels_run} levels")
        say(f"particle {k}/{a.n}: strength {S:.6g} Pa: {state}; screened {r.screened} "
            f"levels; {time.perf_counter() - t0:.1f} s")
    summary = _summary(a, model, results)
    atomic_write_text(out / "breakage.csv", table(COLUMNS, [_row(k, r, a.criterion)
                                                           for k, r in enumerate(results, start=1)]))
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    if "fit" in summary:
        say(f"Weibull fit of the breaking stresses: m = {summary['fit']['m']:.4g}, "
            f"sigma_e = {summary['fit']['sigma_e']:.6g} Pa")
    say(f"{summary['broken']} of {summary['particles']} particles broke; wrote "
        f"{out / 'breakage.csv'}, {out / 'summary.json'}")
    if a.plot:
        _plot(out / "survival.png", a, model, results)
        say(f"wrote {out / 'survival.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
