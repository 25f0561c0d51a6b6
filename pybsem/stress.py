"""``python -m pybsem.stress``: contact dumps -> sub-particle stress fields (HDF5, XDMF,
figures).

Reads the contact dumps (``docs/dump-format.md``) one at a time, computes the stress field
of every requested particle with the BEM (one :class:`pybsem.stress_operator.ShapeOperator`
per shape, from the operator cache or built once, reused for every particle of that shape
and every dump; the particles of one shape in one dump go to ``StressSolver.stress_many``
in batches) and writes each batch to the HDF5 file as it is computed
(``docs/hdf5-format.md``, format 2; ``--layout per-particle``: format 1, written at the
end), with an XDMF file next to it for ParaView. ``--plot`` draws the paper's figures
16-18 from the file. Under ``mpiexec -n K`` the dump is cut into K runs of particles of
about equal work (evaluation points), each rank parses the contacts of its own particles
only, computes them and writes their rows into the file, and the file is that of a
1-rank run.

This module is the command line and the scheduling; the command page is
``docs/stress-command.md``.
"""

from __future__ import annotations

import contextlib
import math
import os
import resource
import sys
import time
import traceback

import numpy as np

from . import dump as _dump
from ._files import atomic_output
from ._progress import Progress
from .results import read_results
from .results_stream import Format2Writer
from .results_writer import (unique_group_name, write_format1, write_root_attributes,
                             write_run_attributes, write_shape_group)
from .results_xdmf import xdmf_path, xdmf_text
from .stress_cache import OperatorCache, default_cache_dir, operator_key
from .stress_operator import (ComputeError, ShapeOperator, UsageError, for_the_command,
                              one_line, shape_key, shape_warnings)
from .stress_options import (LAYOUTS, PROG, QUANTITIES, build_parser, options_error,
                             parse_particle_list, parse_quantities)
from .stress_plot import plot

__all__ = ["main", "build_parser", "parse_particle_list", "ShapeOperator", "QUANTITIES",
           "LAYOUTS", "read_results"]

#: warn when a particle's relative load imbalance exceeds this (net force over the sum of
#: the element force magnitudes, or net moment over that sum times the radius)
IMBALANCE_WARN = 0.1
#: bytes of stress results one stress_many call may produce (the batch size follows)
BATCH_BYTES = 32 * 2**20
BATCH_MAX = 1024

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




def _secs(t):
    return f"{t:.1f} s" if t >= 1.0 else f"{t:.3f} s"


def _say(args, rank, msg):
    if rank == 0 and not args.quiet:
        print(msg, file=sys.stderr, flush=True)


def _warn(rank, msg):
    if rank == 0:
        print(f"{PROG}: warning: {msg}", file=sys.stderr, flush=True)


def _unsupported(shape):
    if shape.n_vertices == 2:
        return (f"shape {shape.name!r}: two-vertex shapes (rounded segments) are not "
                "supported by the BEM")
    return None


class _Stop(Exception):
    """A failure agreed on by every rank: exit ``code`` with ``message`` (rank 0 prints)."""

    def __init__(self, code, message):
        super().__init__(message)
        self.code, self.message = code, message


def _as_failure(exc):
    if isinstance(exc, _Stop):
        return exc.code, exc.message
    if isinstance(exc, (UsageError, _dump.DumpFormatError)):
        return 2, str(exc)
    if isinstance(exc, ComputeError):
        return 1, str(exc)
    return 1, f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}"


class _DumpPlan:
    """The particles of one dump to compute: per supported shape (first appearance) their
    ids in selection order (the dump's order) and their PARTICLES rows, and the skipped
    ids (unsupported shapes). ``head``: a :class:`pybsem.dump.DumpHead`."""

    def __init__(self, head, wanted):
        ids = head.particles["id"]
        rows = (np.arange(ids.shape[0]) if wanted is None
                else np.nonzero(np.isin(ids, wanted))[0])
        self.n_rows = int(ids.shape[0])
        self.selected = [int(p) for p in ids[rows].tolist()]
        self.groups, self.rows, self.shapes, self.skipped, self.unsupported = \
            {}, {}, {}, [], {}
        index = head.particles["shape"][rows]
        of_index = {}
        for i in np.unique(index).tolist():
            shape = head.shapes[i - 1]
            of_index[i] = (shape_key(shape), shape, _unsupported(shape))
        for row, pid, i in zip(rows.tolist(), self.selected, index.tolist()):
            key, shape, why = of_index[i]
            if why:
                self.unsupported.setdefault(key, why)
                self.skipped.append(pid)
                continue
            self.shapes.setdefault(key, shape)
            self.groups.setdefault(key, []).append(pid)
            self.rows.setdefault(key, []).append(row)
        self.rows = {key: np.asarray(r, np.int64) for key, r in self.rows.items()}

    def split(self, points, rank, size):
        """This rank's PARTICLES rows ``(lo, hi)``: the dump cut into ``size`` runs of
        about equal work (``points[key]`` evaluation points per particle of a shape)."""
        if size == 1:
            return 0, self.n_rows
        w = np.zeros(self.n_rows)
        for key, r in self.rows.items():
            w[r] = points[key]
        cum = np.cumsum(w)
        total = float(cum[-1]) if cum.size else 0.0
        cut = [0] + [int(np.searchsorted(cum, total * j / size, side="right"))
                     for j in range(1, size)] + [self.n_rows]
        return cut[rank], cut[rank + 1]

    def runs(self, lo, hi):
        """{shape key: (s, e)}: the members s:e of each group whose rows are in lo:hi."""
        return {key: (int(np.searchsorted(r, lo)), int(np.searchsorted(r, hi)))
                for key, r in self.rows.items()}


class _Run:
    """One run of the command: the dumps read one at a time, the particles of each shape
    split over the ranks in contiguous runs, computed in batches and written as computed
    (format 2) or kept for the end (format 1)."""

    def __init__(self, args, comm):
        self.args, self.comm = args, comm
        self.rank = comm.Get_rank() if comm is not None else 0
        self.size = comm.Get_size() if comm is not None else 1
        self.t0 = time.perf_counter()
        self.timing = dict(reading=0.0, operators=0.0, particles=0.0, writing=0.0)
        self.batches = 0
        self.ops, self.shapes, self.notes, self.messages = {}, {}, {}, []
        self.unsupported = {}
        self.stats = dict(n=0, unbalanced=0, worst=None)
        self.present = set()
        self.dumps_info = []   # (path, timestep, time) per dump
        self.legacy = {}       # --layout per-particle: {(k, pid): (sigma, imbalance)}
        self.legacy_dumps = []

    # -- collective steps ---------------------------------------------------------------
    def wait_all(self):
        """Wait for every rank, sleeping rather than polling (an MPI collective spins a
        core while it waits: on a busy machine that core is the other rank's)."""
        if self.comm is None:
            return
        req = self.comm.Ibarrier()
        while not req.Test():
            time.sleep(0.002)

    def agree(self, exc=None):
        """Every rank learns the first failure of any rank (raises :class:`_Stop`)."""
        fail = None if exc is None else _as_failure(exc)
        if self.comm is not None:
            self.wait_all()
            fails = [x for x in self.comm.allgather(fail) if x is not None]
            fail = fails[0] if fails else None
        if fail is not None:
            raise _Stop(*fail)

    def step(self, fn, *a):
        """``fn(*a)`` on this rank, then :meth:`agree`."""
        try:
            out = fn(*a)
        except _Stop:
            raise
        except Exception as exc:
            self.agree(exc)
            raise  # pragma: no cover - agree raised
        self.agree()
        return out

    def bcast(self, obj, root=0):
        if self.comm is None:
            return obj
        self.wait_all()
        return self.comm.bcast(obj, root=root)

    # -- set-up --------------------------------------------------------------------------
    def setup(self):
        args = self.args
        err = options_error(args)
        if err is not None:
            raise err
        self.quantities = parse_quantities(args.quantity, args.layout)
        self.paths = _dump.expand_dump_paths(args.dumps)
        self.wanted = parse_particle_list(args.particles) if args.particles else None
        cdir = args.operator_cache
        if cdir is None:
            cdir = default_cache_dir()
        self.cache = None if str(cdir).lower() == "none" else OperatorCache(cdir)
        self.op_options = dict(
            shear_modulus=float(args.shear_modulus), poisson=float(args.poisson),
            plane=args.plane, scheme=args.scheme, element_length=args.element_length,
            disk_elements=int(args.disk_elements), points=args.points, grid=int(args.grid),
            line_angle=float(args.line_angle), trusted_only=bool(args.trusted_only),
            max_memory=float(args.max_memory),  # a smaller limit must refuse, not hit
            load_model=args.load_model, mu=args.mu, R_star=args.R_star)
        self.fields = ["sigma_global", "points_global"]
        extra = {"sigma": ["sigma"], "principal": ["principal", "angle"],
                 "max_principal": ["max_principal"]}
        for q in self.quantities:
            self.fields += extra[q]

    # -- operators -----------------------------------------------------------------------
    def _operator(self, key, shape):
        """Load ``shape``'s operator from the cache, or build (and store) it."""
        ckey = operator_key(shape, self.op_options) if self.cache is not None else None
        if ckey is not None:
            op, why = self.cache.load(ckey)
            if op is not None:
                for note in op.build_notes:
                    self.notes.setdefault(key, {}).setdefault(note)
                return op
            if why is not None:
                self.messages.append(f"operator cache entry {self.cache.path(ckey)}: {why}; "
                                     "rebuilt")
        a = self.args
        with shape_warnings(self.notes, key):
            op = ShapeOperator(
                shape, shear_modulus=a.shear_modulus, poisson=a.poisson, plane=a.plane,
                scheme=a.scheme, element_length=a.element_length,
                disk_elements=a.disk_elements, points=a.points, grid=a.grid,
                line_angle=a.line_angle, trusted_only=a.trusted_only,
                max_memory=a.max_memory, load_model=a.load_model, mu=a.mu,
                R_star=a.R_star)
            op.prepare()
        op.build_notes = list(self.notes.get(key, {}))
        if ckey is not None:
            err = self.cache.store(ckey, op)
            if err:
                self.messages.append(f"operator cache not written: {err}")
        return op

    def ensure_operators(self, shapes):
        """The operators of the new shapes: shape j is loaded or built by rank j % size
        and broadcast to the others (built once per run, whatever the ranks)."""
        t = time.perf_counter()
        new = [key for key in shapes if key not in self.ops]
        mine = {}
        prog = Progress(len(new), label="BEM operators", unit="shapes",
                        enabled=(self.rank == 0 and not self.args.quiet), interval=2.0)

        def build():
            for j, key in enumerate(new):
                if j % self.size == self.rank:
                    mine[key] = self._operator(key, shapes[key])
                    prog.update()
        self.step(build)
        prog.close()
        for j, key in enumerate(new):
            self.ops[key] = self.bcast(mine.get(key), root=j % self.size)
            self.shapes.setdefault(key, shapes[key])
        self.timing["operators"] += time.perf_counter() - t

    # -- one dump ------------------------------------------------------------------------
    def read(self, k, path):
        """The dump up to its contacts, and its plan."""
        t = time.perf_counter()
        head = _dump.read_dump_head(path)
        if head.quasistatic["flag"] != 1:
            msg = (f"{path}: the dump is not quasi-static (QUASISTATIC flag 0: "
                   f"max |F| {head.quasistatic['max_force']:.3g} N, max |v| "
                   f"{head.quasistatic['max_velocity']:.3g} m/s); the BEM stress assumes "
                   "equilibrium")
            if self.args.require_quasistatic:
                raise UsageError(msg)
            _warn(self.rank, msg)
        plan = _DumpPlan(head, self.wanted)
        self.timing["reading"] += time.perf_counter() - t
        return head, plan

    def read_contacts(self, head, rows):
        """The dump with the contacts of this rank's particles (PARTICLES rows ``rows``;
        on one rank every contact)."""
        t = time.perf_counter()
        d = head.contacts(None if self.size == 1 else rows)
        self.timing["reading"] += time.perf_counter() - t
        return d

    def batch_size(self, op):
        m = op.points.shape[0]
        budget = BATCH_BYTES
        limit = op.solver.max_memory
        if limit is not None and math.isfinite(limit):
            budget = min(budget, 0.5 * limit)  # the solver refuses batches above it
        return int(max(1, min(BATCH_MAX, budget // (24 * m))))

    def compute(self, d, key, pids):
        """(sigma (k, m, 3), [imbalance dict]) of the particles ``pids`` (of shape
        ``key``): one stress_many call; if it fails, one stress() call per particle, to
        name the one that fails."""
        op = self.ops[key]
        thickness = d.material.get("thickness", 1.0)
        try:
            with shape_warnings(self.notes, key):
                return op.stress_batch(d, pids, thickness)
        except Exception:
            res = []
            for pid in pids:
                try:
                    with shape_warnings(self.notes, key):
                        res.append(op.stress(d.local_frame(pid), thickness))
                except Exception as exc:
                    raise ComputeError(f"{d.path}: particle {pid} (shape "
                                       f"{op.shape.name!r}): {type(exc).__name__}: "
                                       f"{one_line(exc)}") from exc
            return np.stack([r[0] for r in res]), [r[1] for r in res]

    def one_dump(self, k, path, writer):
        head, plan = self.step(self.read, k, path)
        for key, why in plan.unsupported.items():
            if key not in self.unsupported:
                self.unsupported[key] = why
                _warn(self.rank, f"{why}: its particles are skipped")
        self.present.update(plan.selected)
        self.dumps_info.append((path, head.timestep, head.time))
        self.ensure_operators(plan.shapes)
        rows = plan.split({key: self.ops[key].points.shape[0] for key in plan.groups},
                          self.rank, self.size)
        runs = plan.runs(*rows)
        d = self.step(self.read_contacts, head, rows)
        layout = writer.begin_dump(self, k, path, d, plan) if writer is not None else None
        n_mine = sum(e - s for s, e in runs.values())
        label = f"stress, dump {k + 1}/{len(self.paths)}" + (
            "" if self.size == 1 else f" (rank 0 of {self.size})")
        prog = Progress(int(n_mine), label=label, enabled=(self.rank == 0 and not
                                                           self.args.quiet), interval=2.0)

        def work():
            for key, pids in plan.groups.items():
                lo, hi = runs[key]
                size = self.batch_size(self.ops[key])
                for s in range(lo, hi, size):
                    e = min(hi, s + size)
                    t = time.perf_counter()
                    res = self.compute(d, key, pids[s:e])
                    self.batches += 1
                    self._imbalance(res, pids[s:e], path)
                    t1 = time.perf_counter()
                    self.timing["particles"] += t1 - t
                    if layout is not None:
                        writer.write_rows(self, layout, d, key, s, pids[s:e], res)
                    else:
                        self.legacy.update(((k, pid), r) for pid, r in
                                           zip(pids[s:e], zip(*res)))
                    self.timing["writing"] += time.perf_counter() - t1
                    prog.update(e - s)
        self.step(work)
        prog.close()
        if writer is None and self.rank == 0:
            self.legacy_dumps.append((k, d, plan))

    def _imbalance(self, res, pids, path):
        for pid, imb in zip(pids, res[1]):
            rel = imb["relative"]
            self.stats["n"] += 1
            if rel > IMBALANCE_WARN:
                self.stats["unbalanced"] += 1
                w = self.stats["worst"]
                if w is None or rel > w[0]:
                    self.stats["worst"] = (rel, pid, path)

    # -- the whole run -------------------------------------------------------------------
    def metas(self, keys):
        return {key: self.ops[key].meta() for key in keys}

    def main(self):
        args = self.args
        self.step(self.setup)
        with contextlib.ExitStack() as stack:
            files = [None, None]   # the temporary HDF5 and XDMF files (rank 0)

            def open_outputs():
                if self.rank == 0:
                    files[0] = stack.enter_context(atomic_output(args.output))
                    if args.layout == "stacked":
                        files[1] = stack.enter_context(atomic_output(xdmf_path(args.output)))
            self.step(open_outputs)
            tmp, xtmp = self.bcast(files[0]), files[1]
            writer = None
            if args.layout == "stacked":
                writer = _Writer(self, Format2Writer(tmp, self.fields, args.precision,
                                                     direct_io=args.direct_io == "on"))
            self.step(self.create, tmp)
            try:
                for k, path in enumerate(self.paths):
                    self.one_dump(k, path, writer)
            finally:
                if writer is not None:
                    writer.fmt.close()
            self.step(self.check_selection)
            self.gather()
            if self.rank == 0:
                self.step(self.finish, tmp, xtmp)
            elif self.comm is not None:
                self.agree()
        written = []
        if args.plot:
            written = self.step(self.figures)
        self.summary(written)
        return 0

    def create(self, tmp):
        if self.rank != 0:
            return
        import h5py

        fmt = 2 if self.args.layout == "stacked" else 1
        with h5py.File(tmp, "w") as f:
            q = self.fields if fmt == 2 else self.quantities
            write_root_attributes(f, self.args, fmt, q, " ".join([PROG] + sys.argv[1:]),
                                  self.size)
            if fmt == 2:
                f.attrs["layout"] = "stacked"
                f.attrs["precision"] = self.args.precision

    def check_selection(self):
        if not self.present:
            raise UsageError("no particles to compute")
        if not self.shapes:
            raise ComputeError("no particle can be computed (every shape is unsupported)")
        if self.wanted is not None:
            missing = [i for i in self.wanted if i not in self.present]
            if missing:
                raise UsageError(f"--particles: id {missing[0]} is in none of the dumps "
                                 f"({len(missing)} missing)")

    def gather(self):
        """Rank 0 collects the other ranks' notes, messages, counts (and format 1's
        results)."""
        mine = (self.notes, self.messages, self.stats, self.batches, self.legacy,
                dict(self.timing, cpu=time.process_time()))
        self.wait_all()
        parts = [mine] if self.comm is None else self.comm.gather(mine, root=0)
        if self.rank != 0:
            return
        self.notes, self.messages, self.batches, self.legacy = {}, [], 0, {}
        self.stats = dict(n=0, unbalanced=0, worst=None)
        self.rank_timing = [p[5] for p in parts]
        for notes, messages, stats, batches, legacy, _ in parts:
            for key, d in notes.items():
                for note in d:
                    self.notes.setdefault(key, {}).setdefault(note)
            self.messages += [m for m in messages if m not in self.messages]
            self.batches += batches
            self.legacy.update(legacy)
            self.stats["n"] += stats["n"]
            self.stats["unbalanced"] += stats["unbalanced"]
            w = stats["worst"]
            if w is not None and (self.stats["worst"] is None or w[0] > self.stats["worst"][0]):
                self.stats["worst"] = w

    def finish(self, tmp, xtmp):
        """Rank 0: the warnings, format 1's particles, the run's attributes, the XDMF."""
        import h5py

        for msg in self.messages:
            _warn(0, msg)
        _report_notes(0, self.notes, self.shapes, self.args.element_length)
        st = self.stats
        if st["unbalanced"]:
            w = st["worst"]
            _warn(0, f"{st['unbalanced']} particle(s) with a load imbalance above "
                  f"{IMBALANCE_WARN:.0%} of their load (worst: particle {w[1]} of "
                  f"{w[2]}, {w[0]:.1%}); their stress is that of the balanced part "
                  "(attribute imbalance_relative)")
        t = time.perf_counter()
        solver = next(iter(self.ops.values())).solver
        with h5py.File(tmp, "a") as f:
            if self.args.layout == "per-particle":
                root = f.create_group("shapes")
                used, spaths = set(), {}
                for key, meta in self.metas(self.shapes).items():
                    spaths[key] = write_shape_group(root, unique_group_name(
                        meta.shape.name, used), meta)
                dumps = [(k, self.paths[k], d, plan.selected)
                         for k, d, plan in self.legacy_dumps]
                write_format1(f, dumps, self.legacy, lambda d, pid: spaths[shape_key(
                    d.shape_of(pid))], self.quantities)
            write_run_attributes(f, self.dumps_info, solver, st["n"],
                                 time.perf_counter() - self.t0, self.args.R_star)
            if xtmp is not None:
                atomic_text = xdmf_text(f, os.path.basename(self.args.output))
                with open(xtmp, "w", encoding="utf-8") as fh:
                    fh.write(atomic_text)
        self.timing["writing"] += time.perf_counter() - t

    def figures(self):
        if self.rank != 0:
            return []
        t = time.perf_counter()
        written = plot(self.args.output, self.args.output)
        self.timing["figures"] = time.perf_counter() - t
        return written

    def summary(self, pngs):
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # MiB (Linux: KiB)
        if self.comm is not None:
            self.wait_all()
            rss = max(self.comm.gather(rss, root=0) or [rss])
        if self.rank != 0 or self.args.quiet:
            return
        tm = self.timing
        npts = sorted({op.points.shape[0] for op in self.ops.values()})
        phases = (f"reading {_secs(tm['reading'])}, operators {_secs(tm['operators'])}, "
                  f"particles {_secs(tm['particles'])} in {self.batches} batch(es), "
                  f"writing {_secs(tm['writing'])}"
                  + (f", figures {_secs(tm['figures'])}" if "figures" in tm else ""))
        _say(self.args, 0, f"wrote {self.args.output}: {self.stats['n']} particles from "
             f"{len(self.paths)} dump(s), {', '.join(map(str, npts))} points per particle, "
             f"{time.perf_counter() - self.t0:.2f} s on {self.size} rank(s) ({phases}); "
             f"peak memory {rss:.0f} MiB per rank")
        if self.size > 1:   # the phases of every rank (up to the gathering)
            _say(self.args, 0, "phases per rank (rank 0, 1, ...): " + ", ".join(
                f"{ph} " + "/".join(f"{t[ph]:.2f}" for t in self.rank_timing) + " s"
                for ph in ("reading", "operators", "particles", "writing", "cpu")))
        for fn in pngs:
            _say(self.args, 0, f"wrote {fn}")


class _Writer:
    """The format-2 writer as one dump's steps of a :class:`_Run` (collective)."""

    def __init__(self, run, fmt):
        self.run, self.fmt = run, fmt

    def begin_dump(self, run, k, path, d, plan):
        t = time.perf_counter()
        lay = None
        if run.rank == 0:
            lay = run.step(self.fmt.begin_dump, k, path, d, plan.groups, plan.skipped,
                           run.metas(plan.groups))
        else:
            run.agree()
        lay = run.bcast(lay)
        run.timing["writing"] += time.perf_counter() - t
        return lay

    def write_rows(self, run, layout, d, key, row0, pids, res):
        self.fmt.write_rows(layout, d, key, row0, pids, res, run.ops[key].points)


def run(argv=None) -> int:
    args = build_parser().parse_args(argv)
    r = _Run(args, mpi_world())
    try:
        return r.main()
    except _Stop as stop:
        if r.rank == 0:
            print(f"{PROG}: error: {stop.message}", file=sys.stderr, flush=True)
        return stop.code


def main(argv=None) -> int:
    try:
        return run(argv)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
