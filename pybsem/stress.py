"""``python -m pybsem.stress``: contact dumps -> sub-particle stress fields (HDF5, figures).

Reads one or more contact dumps (``docs/dump-format.md``), computes the stress field of
every requested particle with the BEM (``pybsem.solver.StressSolver``, one solver per
shape, reused for every particle of that shape and every dump; the particles of one shape
in one dump are computed together by ``StressSolver.stress_many``) and writes one HDF5 file
(``docs/hdf5-format.md``; ``--layout stacked``: one group of stacked arrays per dump and
shape instead of one group per particle, read either with :func:`read_results`).
``--plot`` draws the paper's figures 16-18 (sigma_xx, tau_xy, sigma_yy and the maximum
principal stress over the packing). Under ``mpiexec -n K`` the
particles are spread over the ranks and rank 0 writes the same file as a 1-rank run.

The command page is ``docs/stress-command.md``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import textwrap
import time
import traceback

import numpy as np

from . import dump as _dump
from ._progress import Progress
from .results import read_results
from .results import derived, principal_stresses, rotate_stress
from .results_writer import write_format1
from .stress_operator import (ComputeError, ShapeOperator, UsageError, for_the_command,
                              one_line, shape_key, shape_warnings)
from .stress_plot import plot

__all__ = ["main", "build_parser", "parse_particle_list", "ShapeOperator",
           "principal_stresses", "rotate_stress", "QUANTITIES", "LAYOUTS",
           "read_results"]

PROG = "python -m pybsem.stress"
QUANTITIES = ("sigma", "principal", "max_principal")
POINT_MODES = ("grid", "line", "centre")
LAYOUTS = ("per-particle", "stacked")
#: warn when a particle's relative load imbalance exceeds this (net force over the sum of
#: the element force magnitudes, or net moment over that sum times the radius)
IMBALANCE_WARN = 0.1

# ----------------------------------------------------------------------------- helpers


def parse_particle_list(spec: str) -> list:
    """``"1,5,7-9"`` -> [1, 5, 7, 8, 9] (sorted, unique)."""
    out = set()
    for part in spec.replace(" ", "").split(","):
        if not part:
            continue
        try:
            if "-" in part[1:]:
                lo, hi = part.split("-", 1) if part[0] != "-" else (None, None)
                lo, hi = int(lo), int(hi)
                if hi < lo:
                    raise ValueError
                out.update(range(lo, hi + 1))
            else:
                out.add(int(part))
        except (TypeError, ValueError):
            raise UsageError(f"--particles: bad item {part!r} (expected e.g. 1,5,7-9)") from None
    if not out:
        raise UsageError("--particles: empty list")
    bad = [i for i in out if i <= 0]
    if bad:
        raise UsageError(f"--particles: ids must be > 0, got {bad[0]}")
    return sorted(out)


def _launched_under_mpi() -> bool:
    for var in ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "MPI_LOCALNRANKS", "PMIX_SIZE"):
        v = os.environ.get(var)
        if v is not None:
            try:
                if int(v) > 1:
                    return True
            except ValueError:
                pass
    return False


def mpi_world():
    """COMM_WORLD when started by mpiexec with more than one rank, else None.

    mpi4py is imported only then (a plain run never initialises MPI)."""
    if not _launched_under_mpi():
        return None
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    return comm if comm.Get_size() > 1 else None


def _report_notes(rank, notes, shapes, element_length=None):
    """One warning line per shape and distinct warning, in the shapes' order."""
    for key in list(shapes) + [k for k in notes if k not in shapes]:
        shape = shapes.get(key)
        name = shape.name if shape is not None else key[0]
        disk = shape is not None and shape.is_disk and element_length is None
        for cls, text in notes.get(key, {}):
            _warn(rank, f"shape {name!r} ({cls}): {for_the_command(text, disk)}")


# ----------------------------------------------------------------------------- the command


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG,
        description=textwrap.fill(
            "Compute the sub-particle stress field of every particle of one or more contact "
            "dumps (docs/dump-format.md) with the boundary element method, and write them to "
            "one HDF5 file (docs/hdf5-format.md). Stresses in Pa, tension positive, forces "
            "per unit thickness (the dump's forces divided by its material thickness). One "
            "BEM solver per shape, reused for every particle of that shape and every dump "
            "(one batched call per shape and dump); the evaluation points are fixed per "
            "shape (local frame).", 79),
        epilog=(
            "examples:\n"
            f"  {PROG} out/contacts.dump -o results.h5 --plot\n"
            f"  {PROG} 'out/contacts_*.dump' --particles 1,5,7-9 --grid 61\n"
            f"  {PROG} out/contacts.dump --points centre --quantity max_principal\n"
            f"  mpiexec -n 4 {PROG} out/contacts.dump -o results.h5\n"
            "\n"
            "exit status: 0 success, 2 bad usage or a malformed dump (the message names the\n"
            "file and the line), 1 a failure while computing. No partial output is left.\n"
            "See docs/stress-command.md."
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("dumps", nargs="+", metavar="DUMP",
                   help="contact dump files or quoted glob patterns (one snapshot each)")
    p.add_argument("-o", "--output", default="results.h5",
                   help="HDF5 file to write (default results.h5), written atomically")
    g = p.add_argument_group("evaluation points (fixed per shape, local frame)")
    g.add_argument("--points", choices=POINT_MODES, default="grid",
                   help="grid: N x N over the shape's bounding box clipped to the BEM "
                        "boundary (default); line: N points on a line through the centroid; "
                        "centre: the centroid only")
    g.add_argument("--grid", type=int, default=41, metavar="N",
                   help="grid size N (points per side for grid, along the line for line; "
                        "default 41)")
    g.add_argument("--line-angle", type=float, default=0.0, metavar="DEG",
                   help="angle of the line from the local x axis, degrees (default 0)")
    g.add_argument("--trusted-only", action="store_true",
                   help="keep only the trusted points (inside the core polygon; disks: radius "
                        "R - l/2)")
    g = p.add_argument_group("selection and output")
    g.add_argument("--particles", metavar="LIST",
                   help="particle ids to compute, e.g. 1,5,7-9 (default: all)")
    g.add_argument("--quantity", default="sigma,principal", metavar="Q[,Q...]",
                   help="what to store: sigma (local and global tensors), principal "
                        "(sigma_1, sigma_2 and the angle), max_principal (sigma_1 only); "
                        "comma-separated (default sigma,principal)")
    g.add_argument("--layout", choices=LAYOUTS, default="per-particle",
                   help="HDF5 layout: per-particle (default: one group per particle) or "
                        "stacked (one group per dump and shape with (k, m, ...) arrays and "
                        "an id index; faster to write and read); read either with "
                        "pybsem.results.read_results")
    g.add_argument("--plot", action="store_true",
                   help="also draw sigma_xx, tau_xy, sigma_yy and the max principal stress "
                        "over the packing (global frame, trusted areas), one PNG each next to "
                        "the output file")
    g.add_argument("--require-quasistatic", action="store_true",
                   help="refuse a dump whose QUASISTATIC flag is 0 (default: warn)")
    g.add_argument("-q", "--quiet", action="store_true",
                   help="no progress and no summary on stderr (warnings and errors remain)")
    g = p.add_argument_group("BEM")
    g.add_argument("--scheme", default=None, metavar="NAME",
                   help="boundary displacement representation of the BEM: quadratic, linear "
                        "or constant (the paper's constant elements); default: the "
                        "library's default (quadratic)")
    g.add_argument("--shear-modulus", type=float, default=2e9, metavar="G",
                   help="shear modulus, Pa (default 2e9, the paper's)")
    g.add_argument("--poisson", type=float, default=0.2, metavar="NU",
                   help="Poisson's ratio (default 0.2)")
    g.add_argument("--plane", choices=("strain", "stress"), default="strain",
                   help="plane strain (default) or plane stress (nu -> nu/(1+nu)); the "
                        "stress of a traction-loaded particle depends on neither")
    g.add_argument("--element-length", type=float, default=None, metavar="L",
                   help="boundary element length, m (default: the sphero-radius, the "
                        "paper's rule; disks: --disk-elements)")
    g.add_argument("--disk-elements", type=int, default=300, metavar="N",
                   help="elements on a disk's inscribed polygon (default 300, the paper's)")
    g.add_argument("--max-memory", type=_parse_bytes, default=None, metavar="BYTES",
                   help="memory the dense BEM arrays of one shape may take, e.g. 4G, 500M "
                        "or inf (no check); default: what the process can still allocate. "
                        "A shape above it is an error (exit 1) naming the option to change")
    return p


def _parse_bytes(text):
    """``"4G"``, ``"500M"``, ``"1e9"``, ``"inf"`` -> bytes (float)."""
    t = str(text).strip().lower()
    mult = 1.0
    for suffix, m in (("k", 2**10), ("m", 2**20), ("g", 2**30), ("t", 2**40)):
        if t.endswith(suffix + "ib"):
            t, mult = t[:-3], float(m)
            break
        if t.endswith(suffix + "b") or t.endswith(suffix):
            t, mult = t[:-len(suffix + "b") if t.endswith(suffix + "b") else -1], float(m)
            break
    try:
        v = float(t) * mult
    except ValueError:
        raise argparse.ArgumentTypeError(f"bad size {text!r} (e.g. 4G, 500M, 1e9, inf)") \
            from None
    if not v > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return v


def _parse_quantities(spec):
    qs = [q.strip() for q in spec.split(",") if q.strip()]
    bad = [q for q in qs if q not in QUANTITIES]
    if bad or not qs:
        raise UsageError(f"--quantity: unknown {bad[0] if bad else spec!r} (choose from "
                         f"{', '.join(QUANTITIES)})")
    return [q for q in QUANTITIES if q in qs]


def _secs(t):
    return f"{t:.1f} s" if t >= 1.0 else f"{t:.3f} s"


def _say(args, rank, msg):
    if rank == 0 and not args.quiet:
        print(msg, file=sys.stderr, flush=True)


def _warn(rank, msg):
    if rank == 0:
        print(f"{PROG}: warning: {msg}", file=sys.stderr, flush=True)


def _prepare(args, rank):
    """Read the dumps, select particles, check options: (paths, dumps, tasks, quantities)."""
    if args.grid < 1:
        raise UsageError(f"--grid must be >= 1, got {args.grid}")
    if not args.shear_modulus > 0:
        raise UsageError(f"--shear-modulus must be > 0, got {args.shear_modulus}")
    if not -1.0 < args.poisson < 0.5:
        raise UsageError(f"--poisson must be in (-1, 0.5), got {args.poisson}")
    if args.element_length is not None and not args.element_length > 0:
        raise UsageError(f"--element-length must be > 0, got {args.element_length}")
    if args.disk_elements < 3:
        raise UsageError(f"--disk-elements must be >= 3, got {args.disk_elements}")
    quantities = _parse_quantities(args.quantity)
    out_dir = os.path.dirname(os.path.abspath(args.output))
    if not os.path.isdir(out_dir):
        raise UsageError(f"-o {args.output}: the directory {out_dir} does not exist")
    paths = _dump.expand_dump_paths(args.dumps)
    dumps = [_dump.read_dump(p) for p in paths]
    wanted = parse_particle_list(args.particles) if args.particles else None
    tasks = []
    for k, d in enumerate(dumps):
        if d.quasistatic["flag"] != 1:
            msg = (f"{paths[k]}: the dump is not quasi-static (QUASISTATIC flag 0: "
                   f"max |F| {d.quasistatic['max_force']:.3g} N, max |v| "
                   f"{d.quasistatic['max_velocity']:.3g} m/s); the BEM stress assumes "
                   "equilibrium")
            if args.require_quasistatic:
                raise UsageError(msg)
            _warn(rank, msg)
        ids = d.particles["id"]
        sel = ids if wanted is None else np.intersect1d(ids, wanted)
        for pid in sel.tolist():
            tasks.append((k, int(pid)))
    if wanted is not None:
        present = set(pid for _, pid in tasks)
        missing = [i for i in wanted if i not in present]
        if missing:
            raise UsageError(f"--particles: id {missing[0]} is in none of the dumps "
                             f"({len(missing)} missing)")
    return paths, dumps, tasks, quantities


def _shape_order(dumps, tasks):
    """Distinct shapes of the tasks in order of first appearance: {key: shape}, and the
    unsupported ones {key: reason} (the same on every rank)."""
    shapes, unsupported = {}, {}
    for k, pid in tasks:
        shape = dumps[k].shape_of(pid)
        key = shape_key(shape)
        if key in shapes or key in unsupported:
            continue
        if shape.n_vertices == 2:
            unsupported[key] = (f"shape {shape.name!r}: two-vertex shapes (rounded segments) "
                                "are not supported by the BEM")
        else:
            shapes[key] = shape
    return shapes, unsupported


def _build_operator(args, shape):
    return ShapeOperator(
        shape, shear_modulus=args.shear_modulus, poisson=args.poisson, plane=args.plane,
        scheme=args.scheme, element_length=args.element_length,
        disk_elements=args.disk_elements, points=args.points, grid=args.grid,
        line_angle=args.line_angle, trusted_only=args.trusted_only,
        max_memory=args.max_memory)


#: bytes of stress results one stress_many call may produce (the batch size follows)
BATCH_BYTES = 32 * 2**20
BATCH_MAX = 1024


def _batches(tasks, my_tasks, dumps, ops):
    """My tasks grouped by (dump, shape), in order of first appearance, each cut into
    batches of at most BATCH_MAX particles and BATCH_BYTES of results: a list of
    (dump index, shape key, [task indices]); and the tasks of shapes not built here."""
    groups, orphans = {}, []
    for i in my_tasks:
        k, pid = tasks[i]
        key = shape_key(dumps[k].shape_of(pid))
        if key not in ops:
            orphans.append(i)
            continue
        groups.setdefault((k, key), []).append(i)
    out = []
    for (k, key), idx in groups.items():
        m = ops[key].points.shape[0]
        budget = BATCH_BYTES
        limit = ops[key].solver.max_memory
        if limit is not None and math.isfinite(limit):
            budget = min(budget, 0.5 * limit)  # the solver refuses batches above it
        size = int(max(1, min(BATCH_MAX, budget // (24 * m))))
        for s in range(0, len(idx), size):
            out.append((k, key, idx[s:s + size]))
    return out, orphans


def _compute(tasks, batches, orphans, dumps, ops, progress, notes=None):
    """sigma and imbalance of the batched tasks (:func:`_batches`): {task index: (sigma,
    imbalance dict)}.

    The particles of one shape in one dump go to the BEM together
    (:meth:`ShapeOperator.stress_many`, batches of at most BATCH_MAX); if a batch fails,
    its particles are redone one by one to name the particle that fails."""
    notes = {} if notes is None else notes
    out = {}
    progress.update(len(orphans))
    for k, key, idx in batches:
        d = dumps[k]
        op = ops[key]
        thickness = d.material.get("thickness", 1.0)
        pids = [tasks[i][1] for i in idx]
        try:
            with shape_warnings(notes, key):
                res = op.stress_many(d, pids, thickness)
        except Exception:
            res = []
            for pid in pids:
                try:
                    with shape_warnings(notes, key):
                        res.append(op.stress(d.local_frame(pid), thickness))
                except Exception as exc:
                    raise ComputeError(f"{d.path}: particle {pid} (shape "
                                       f"{op.shape.name!r}): {type(exc).__name__}: "
                                       f"{one_line(exc)}") from exc
        out.update(zip(idx, res))
        progress.update(len(idx))
    return out


def _distribute(tasks, dumps, size):
    """Task indices per rank, deterministic: the tasks ordered by shape (first appearance),
    then cut into ``size`` contiguous runs of nearly equal cost, so that each rank builds
    the stress operators of as few shapes as possible."""
    if size == 1:
        return [list(range(len(tasks)))]
    first = {}
    keys = []
    for i, (k, pid) in enumerate(tasks):
        key = shape_key(dumps[k].shape_of(pid))
        first.setdefault(key, len(first))
        keys.append(first[key])
    order = sorted(range(len(tasks)), key=lambda i: (keys[i], i))
    cost = np.array([1.0 + 0.01 * float(dumps[tasks[i][0]].particles["ncontacts"][
        dumps[tasks[i][0]].particle_index(tasks[i][1])]) for i in order])
    edges = np.searchsorted(np.cumsum(cost), cost.sum() * np.arange(1, size) / size)
    bounds = [0] + [int(e) for e in edges] + [len(order)]
    return [sorted(order[bounds[r]:bounds[r + 1]]) for r in range(size)]


def run(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    comm = mpi_world()
    rank = comm.Get_rank() if comm is not None else 0
    size = comm.Get_size() if comm is not None else 1
    t0 = time.perf_counter()
    timing = {}

    status, message, code = 0, None, 0
    try:
        paths, dumps, tasks, quantities = _prepare(args, rank)
        if not tasks:
            raise UsageError("no particles to compute")
        shapes, skipped_shapes = _shape_order(dumps, tasks)
        for msg in skipped_shapes.values():
            _warn(rank, f"{msg}: its particles are skipped")
        if not shapes:
            raise ComputeError("no particle can be computed (every shape is unsupported)")
        mine = _distribute(tasks, dumps, size)[rank]
        my_keys = []
        for i in mine:
            key = shape_key(dumps[tasks[i][0]].shape_of(tasks[i][1]))
            if key in shapes and key not in my_keys:
                my_keys.append(key)
        if rank == 0 and not my_keys:
            # rank 0 always builds one shape: a bad option (e.g. --scheme) fails on it
            my_keys.append(next(iter(shapes)))
        label = "" if size == 1 else f" (rank 0 of {size})"
        prog = Progress(len(my_keys), label="BEM operators" + label, unit="shapes",
                        enabled=(rank == 0 and not args.quiet), interval=2.0)
        ops = {}
        notes = {}  # shape key -> {(warning class, text): None}: one line each, rank 0
        for key in my_keys:
            with shape_warnings(notes, key):
                ops[key] = _build_operator(args, shapes[key])
                ops[key].prepare()
            prog.update()
        prog.close()
        metas = {key: op.meta() for key, op in ops.items()}
        timing["operators"] = time.perf_counter() - t0
        batches, orphans = _batches(tasks, mine, dumps, ops)
        timing["batches"] = len(batches)
        n_my_shapes = len({key for _, key, _ in batches})
        prog = Progress(len(mine), label=(f"stress ({len(batches)} batch(es), "
                                          f"{n_my_shapes} shape(s))" + label),
                        enabled=(rank == 0 and not args.quiet), interval=2.0)
        local = _compute(tasks, batches, orphans, dumps, ops, prog, notes)
        prog.close()
        timing["particles"] = time.perf_counter() - t0 - timing["operators"]
    except (UsageError, _dump.DumpFormatError) as exc:
        status, message, code = 1, str(exc), 2
    except ComputeError as exc:
        status, message, code = 1, str(exc), 1
    except Exception as exc:  # a bug or an unexpected library failure
        status, message, code = 1, f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}", 1

    # agree on failure across ranks before any collective
    if comm is not None:
        allst = comm.allgather((status, message, code))
        bad = [s for s in allst if s[0]]
        if bad:
            status, message, code = bad[0]
    if status:
        if rank == 0:
            print(f"{PROG}: error: {message}", file=sys.stderr, flush=True)
        return code

    if comm is not None:
        gathered = comm.gather((local, metas, notes, timing["batches"]), root=0)
        if rank != 0:
            comm.Barrier()
            ok = comm.bcast(None, root=0)
            return 0 if ok else 1
        local, notes, timing["batches"] = {}, {}, 0
        for part, part_metas, part_notes, part_batches in gathered:
            local.update(part)
            for key, meta in part_metas.items():
                metas.setdefault(key, meta)
            for key, d in part_notes.items():
                for note in d:
                    notes.setdefault(key, {}).setdefault(note)
            timing["batches"] += part_batches
    _report_notes(rank, notes, shapes, args.element_length)
    # the shapes in their order of first appearance (as a 1-rank run has them)
    ops = {key: metas[key] for key in shapes if key in metas}
    try:
        results = {}
        worst = None
        n_unbalanced = 0
        for i, (sigma, imb) in sorted(local.items()):
            k, pid = tasks[i]
            d = dumps[k]
            op = ops[shape_key(d.shape_of(pid))]
            row_i = d.particle_index(pid)
            s = (float(d.particles["x"][row_i]), float(d.particles["y"][row_i]))
            der = derived(sigma, float(d.particles["theta"][row_i]), s, op.points,
                           quantities)
            results[i] = (sigma, imb, der)
            rel = imb["relative"]
            if rel > IMBALANCE_WARN:
                n_unbalanced += 1
                if worst is None or rel > worst[0]:
                    worst = (rel, pid, paths[k])
        if n_unbalanced:
            _warn(rank, f"{n_unbalanced} particle(s) with a load imbalance above "
                  f"{IMBALANCE_WARN:.0%} of their load (worst: particle {worst[1]} of "
                  f"{worst[2]}, {worst[0]:.1%}); their stress is that of the balanced part "
                  "(attribute imbalance_relative)")
        elapsed = time.perf_counter() - t0
        write_format1(args.output, args, " ".join([PROG] + sys.argv[1:]), paths, dumps, tasks, results, ops, skipped_shapes,
                    quantities, size, elapsed)
        t1 = time.perf_counter()
        pngs = plot(args.output, paths, dumps, tasks, results, ops) if args.plot else []
        t2 = time.perf_counter()
        npts = sorted({op.points.shape[0] for op in ops.values()})
        phases = (f"operators {_secs(timing['operators'])}, particles "
                  f"{_secs(timing['particles'])} in {timing['batches']} batch(es), "
                  f"writing {_secs(t1 - t0 - elapsed)}"
                  + (f", figures {_secs(t2 - t1)}" if args.plot else ""))
        _say(args, rank, f"wrote {args.output}: {len(results)} particles from {len(dumps)} "
             f"dump(s), {', '.join(map(str, npts))} points per particle, "
             f"{t2 - t0:.2f} s on {size} rank(s) ({phases})")
        for fn in pngs:
            _say(args, rank, f"wrote {fn}")
        ok = True
        code = 0
    except Exception as exc:
        print(f"{PROG}: error: {type(exc).__name__}: {exc}", file=sys.stderr, flush=True)
        ok = False
        code = 1
    if comm is not None:
        comm.Barrier()
        comm.bcast(ok, root=0)
    return code


def main(argv=None) -> int:
    try:
        return run(argv)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
