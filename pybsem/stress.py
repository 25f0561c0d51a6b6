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
import contextlib
import inspect
import math
import os
import re
import sys
import textwrap
import time
import traceback
import warnings

import numpy as np

from . import dump as _dump
from ._files import atomic_output
from ._progress import Progress
from .results import read_results
from .shapes import Shape

__all__ = ["main", "build_parser", "parse_particle_list", "ShapeOperator",
           "principal_stresses", "rotate_stress", "QUANTITIES", "LAYOUTS",
           "read_results"]

PROG = "python -m pybsem.stress"
QUANTITIES = ("sigma", "principal", "max_principal")
POINT_MODES = ("grid", "line", "centre")
LAYOUTS = ("per-particle", "stacked")
HDF5_FORMAT_VERSION = 1
#: warn when a particle's relative load imbalance exceeds this (net force over the sum of
#: the element force magnitudes, or net moment over that sum times the radius)
IMBALANCE_WARN = 0.1


class UsageError(Exception):
    """A user error (bad option, bad dump): exit code 2."""


class ComputeError(Exception):
    """A failure while computing (solver): exit code 1."""


# ----------------------------------------------------------------------------- helpers


def pybsem_version() -> str:
    try:
        import pybsem  # noqa: F401

        v = getattr(pybsem, "__version__", None)
        if v:
            return str(v)
    except Exception:  # pragma: no cover - the package may be half-written
        pass
    try:
        from importlib.metadata import version

        return version("pybsem")
    except Exception:
        return "unknown"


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


def rotate_stress(sigma: np.ndarray, theta) -> np.ndarray:
    """Rotate (m, 3) [sxx, syy, sxy] from the local to the global frame: R s R^T,
    R = R(theta)."""
    c, s = math.cos(theta), math.sin(theta)
    sxx, syy, sxy = sigma[:, 0], sigma[:, 1], sigma[:, 2]
    c2, s2, cs = c * c, s * s, c * s
    out = np.empty_like(sigma)
    out[:, 0] = c2 * sxx + s2 * syy - 2.0 * cs * sxy
    out[:, 1] = s2 * sxx + c2 * syy + 2.0 * cs * sxy
    out[:, 2] = cs * (sxx - syy) + (c2 - s2) * sxy
    return out


def principal_stresses(sigma: np.ndarray):
    """(m, 2) [sigma_1, sigma_2] (sigma_1 >= sigma_2, tension positive) and the angle (rad,
    in (-pi/2, pi/2]) of the sigma_1 direction from the x axis of sigma's frame."""
    sxx, syy, sxy = sigma[:, 0], sigma[:, 1], sigma[:, 2]
    c = 0.5 * (sxx + syy)
    r = np.hypot(0.5 * (sxx - syy), sxy)
    pr = np.column_stack([c + r, c - r])
    ang = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    ang = np.where(ang <= -0.5 * np.pi, ang + np.pi, ang)
    return pr, ang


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


# ------------------------------------------------------------------ the per-shape operator


def _one_line(exc) -> str:
    return " ".join(str(exc).split())


def _is_memory_error(exc) -> bool:
    """The BEM library's memory refusal (a ValueError naming an estimate in GiB)."""
    return isinstance(exc, ValueError) and "GiB" in str(exc) and "limit" in str(exc)


#: how the library's advice reads in terms of the command's options
_OPTION_WORDS = (
    (re.compile(r"solver\.trusted\(points\)"), "the stored 'trusted' flag"),
    (re.compile(r"solver\.inside\(points\)"), "the BEM boundary"),
    (re.compile(r"\(?outside='raise' makes this an error; [^)]*\)?"), ""),
    (re.compile(r"scheme='(\w+)'"), r"--scheme \1"),
    (re.compile(r"trusted points only"), "--trusted-only"),
    (re.compile(r"shorter elements"), "a shorter --element-length"),
    (re.compile(r"element_length="), "--element-length"),
)


def _for_the_command(text: str, disk: bool = False) -> str:
    """A library message in the command's terms, on one line (``disk``: the element
    count of this shape is --disk-elements)."""
    text = " ".join(str(text).split())
    for pat, rep in _OPTION_WORDS:
        text = pat.sub(rep, text)
    if disk:
        text = re.sub(r"a (smaller|shorter) --element-length", "more --disk-elements", text)
    return " ".join(text.split()).replace(" :", ":").rstrip(" ;:")


def _warning_classes():
    """The BEM library's warning classes reported by the command (once per shape)."""
    try:
        from . import solver
    except ImportError:  # pragma: no cover
        return ()
    return tuple(c for c in (getattr(solver, "AccuracyWarning", None),
                             getattr(solver, "OutsideWarning", None)) if c is not None)


@contextlib.contextmanager
def _shape_warnings(notes, key):
    """Collect the BEM's AccuracyWarning / OutsideWarning raised inside the block into
    ``notes[key]`` (an ordered dict {(class name, text): None}: each distinct warning of a
    shape once, however many dumps and batches repeat it), instead of Python's warning
    display (a file:line prefix and the source line); other warnings pass unchanged."""
    ours = _warning_classes()
    log = []
    try:
        with warnings.catch_warnings(record=True) as log:
            warnings.simplefilter("always")
            yield
    finally:  # outside catch_warnings: the others reach the caller's filters
        _file_notes(notes, key, log, ours)


def _file_notes(notes, key, log, ours):
    for w in log:
        if ours and issubclass(w.category, ours):
            notes.setdefault(key, {}).setdefault((w.category.__name__, str(w.message)))
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


def _report_notes(rank, notes, shapes, element_length=None):
    """One warning line per shape and distinct warning, in the shapes' order."""
    for key in list(shapes) + [k for k in notes if k not in shapes]:
        shape = shapes.get(key)
        name = shape.name if shape is not None else key[0]
        disk = shape is not None and shape.is_disk and element_length is None
        for cls, text in notes.get(key, {}):
            _warn(rank, f"shape {name!r} ({cls}): {_for_the_command(text, disk)}")


def _import_bem():
    try:
        from . import geometry, solver
    except ImportError as exc:  # pragma: no cover - depends on the BEM library's state
        raise ComputeError(f"the BEM library (pybsem.solver, pybsem.geometry) cannot be "
                           f"imported: {exc}") from exc
    return geometry, solver


class ShapeOperator:
    """One shape's BEM solver and its fixed evaluation points (local frame).

    ``points`` (m, 2), ``trusted`` (m,) bool; :meth:`stress` maps one particle's contacts
    (a :class:`pybsem.dump.LocalContacts`) to sigma (m, 3), local frame, Pa.
    """

    def __init__(self, shape: Shape, *, shear_modulus, poisson, plane="strain",
                 scheme=None, element_length=None, disk_elements=300, points="grid",
                 grid=41, line_angle=0.0, trusted_only=False, max_memory=None):
        geometry, solver_mod = _import_bem()
        self.shape = shape
        self.plane = plane
        self.element_length = element_length
        self.disk_elements = int(disk_elements)
        self.grid = int(grid)
        if shape.is_disk:
            geom = geometry.Disk(shape.sphero_radius, n_elements=int(disk_elements))
        elif shape.n_vertices == 2:
            raise ComputeError(f"shape {shape.name!r}: two-vertex shapes (rounded segments) "
                               "are not supported by the BEM")
        else:
            geom = geometry.Spheropolygon(shape.vertices, shape.sphero_radius)
        self.geometry = geom
        kwargs = dict(shear_modulus=float(shear_modulus), poisson=float(poisson),
                      element_length=element_length)
        params = inspect.signature(solver_mod.StressSolver).parameters
        if "plane" in params:
            kwargs["plane"] = plane
        elif plane == "stress":  # plane stress = plane strain with nu / (1 + nu)
            kwargs["poisson"] = float(poisson) / (1.0 + float(poisson))
        if "warn_imbalance" in params:
            kwargs["warn_imbalance"] = None  # reported once per run by the command
        if scheme is not None:
            if "scheme" not in params:
                raise UsageError("--scheme: this BEM library has no schemes")
            kwargs["scheme"] = scheme
        if max_memory is not None and "max_memory" in params:
            kwargs["max_memory"] = float(max_memory)
        try:
            self.solver = solver_mod.StressSolver(geom, **kwargs)
        except ValueError as exc:
            if _is_memory_error(exc):
                raise ComputeError(self._memory_message(exc, "setup")) from None
            if scheme is not None and "scheme" in str(exc):
                raise UsageError(f"--scheme: {exc}") from None
            raise ComputeError(f"shape {shape.name!r}: {_one_line(exc)}") from exc
        self.scheme = str(getattr(self.solver, "scheme", scheme or "default"))
        self.boundary = getattr(self.solver, "boundary", None)
        if self.boundary is None:
            self.boundary = geom.boundary(element_length)
        self.n_elements = int(np.asarray(self.solver.element_lengths).shape[0])
        self.points = self._make_points(points, int(grid), float(line_angle))
        self.trusted = np.asarray(self.solver.trusted(self.points), dtype=bool)
        if trusted_only:
            self.points = np.ascontiguousarray(self.points[self.trusted])
            self.trusted = np.ones(self.points.shape[0], bool)
        if self.points.shape[0] == 0:
            raise UsageError(f"shape {shape.name!r}: no evaluation point inside the BEM "
                             "boundary (increase --grid)")
        self.points.setflags(write=False)
        self.trusted.setflags(write=False)
        self.point_mode = points

    def prepare(self):
        """Build the traction-to-stress operator at the fixed points now (the solver caches
        it), so that every particle then costs the same. The library's memory refusal
        becomes a :class:`ComputeError` naming the shape and the options that help."""
        fn = getattr(self.solver, "operator", None)
        if callable(fn):
            try:
                fn(self.points)
            except ValueError as exc:
                if _is_memory_error(exc):
                    raise ComputeError(self._memory_message(exc, "operator")) from None
                raise ComputeError(f"shape {self.shape.name!r}: {_one_line(exc)}") from exc

    def _memory_message(self, exc, stage):
        """One line: the library's estimate and limit, then the command's options."""
        text = _one_line(exc)
        facts = text.split(";", 1)[0]
        disk = self.shape.is_disk
        if stage == "setup":
            m = re.search(r"about (\S+) m gives ~(\d+) elements", text)
            if disk and self.element_length is None:
                fit = f"; about {m.group(2)} fit" if m else ""
                advice = (f"use fewer --disk-elements (now {self.disk_elements}{fit}) or "
                          "an --element-length")
            else:
                now = ("the sphero-radius, "
                       f"{self.shape.sphero_radius:.3g} m" if self.element_length is None
                       else f"{self.element_length:.3g} m")
                fit = f"; about {m.group(1)} m gives ~{m.group(2)} elements" if m else ""
                advice = f"use a larger --element-length (now {now}{fit})"
        else:
            length = ("--disk-elements" if disk and self.element_length is None
                      else "a larger --element-length")
            advice = (f"use a smaller --grid (now {self.grid}), --points line|centre, "
                      f"--trusted-only or {'fewer ' if length.startswith('--') else ''}"
                      f"{length}")
        if "max_memory=" in facts:
            facts = facts.replace("the max_memory= limit", "the --max-memory limit")
            override = " (or a larger --max-memory)"
        else:
            override = " (or --max-memory BYTES to override)"
        return f"shape {self.shape.name!r}: {facts}; {advice}{override}"

    def _inside(self, pts):
        # strictly inside the BEM boundary, a hair away from it
        margin = 1e-9 * self.shape.bounding_radius
        return self.boundary.contains(pts, margin=margin)

    def _make_points(self, mode, n, line_angle_deg):
        rb = self.shape.bounding_radius
        if mode == "centre":
            return np.zeros((1, 2))
        if n < 2:
            raise UsageError(f"--grid must be >= 2, got {n}")
        if mode == "grid":
            g = np.linspace(-rb, rb, n)
            X, Y = np.meshgrid(g, g)
            pts = np.column_stack([X.ravel(), Y.ravel()])
            # plus a ring just inside the trusted outline, spaced like the grid, so that
            # the trusted area is covered up to its edge (smooth figures)
            ring = self._outline_ring(g[1] - g[0])
            pts = np.vstack([pts, ring])
        elif mode == "line":
            t = math.radians(line_angle_deg)
            s = np.linspace(-rb, rb, n)
            pts = np.column_stack([s * math.cos(t), s * math.sin(t)])
        else:  # pragma: no cover - argparse choices
            raise UsageError(f"--points: unknown mode {mode!r}")
        return np.ascontiguousarray(pts[self._inside(pts)])

    def _outline_ring(self, step):
        outline = self.trusted_outline()
        c = outline.mean(axis=0) * 0.0
        inset = 1.0 - 1e-9
        pts = []
        for a, b in zip(outline[:-1], outline[1:]):
            k = max(1, int(math.ceil(float(np.hypot(*(b - a))) / step)))
            t = np.arange(k)[:, None] / k
            pts.append(a + t * (b - a))
        ring = np.vstack(pts)
        return c + inset * (ring - c)

    def stress(self, lc, thickness: float = 1.0):
        """sigma (m, 3) local frame, Pa, and the load imbalance of what the BEM was given
        (per unit thickness): a dict with force (2,) local frame, moment (about the
        centroid), relative, contact_force (2,), contact_moment."""
        f = np.asarray(lc.forces, dtype=float) / float(thickness)
        p = np.asarray(lc.points, dtype=float)
        m = self.points.shape[0]
        if len(lc) == 0:
            z = np.zeros(2)
            return np.zeros((m, 3)), dict(force=z, moment=0.0, relative=0.0,
                                          contact_force=z, contact_moment=0.0)
        sigma, info = self.solver.stress(self.points, forces=f, at=p, roles=list(lc.role),
                                         vertices=np.asarray(lc.vertex),
                                         edges=np.asarray(lc.edge), return_info=True)
        sigma = np.asarray(sigma, dtype=float).reshape(m, 3)
        cf = getattr(info, "contact_force", None)
        cm = getattr(info, "contact_moment", None)
        imb = dict(force=np.asarray(info.force, float).reshape(2), moment=float(info.moment),
                   relative=float(getattr(info, "relative", float("nan"))),
                   contact_force=(f.sum(axis=0) if cf is None else np.asarray(cf, float)),
                   contact_moment=(float(np.sum(p[:, 0] * f[:, 1] - p[:, 1] * f[:, 0]))
                                   if cm is None else float(cm)))
        return sigma, imb

    def stress_many(self, d, pids, thickness: float = 1.0):
        """The stresses of the particles ``pids`` of dump ``d`` (all of this shape) in one
        :meth:`StressSolver.stress_many` call: a list of ``(sigma, imbalance dict)`` as
        :meth:`stress` returns them (equal to it to rounding)."""
        k = len(pids)
        m = self.points.shape[0]
        rows = np.fromiter((d.particle_index(pid) for pid in pids), np.int64, k)
        sls = [d.contact_slice(pid) for pid in pids]
        start = np.fromiter((sl.start for sl in sls), np.int64, k)
        count = np.fromiter((sl.stop - sl.start for sl in sls), np.int64, k)
        total = int(count.sum())
        if total == 0:
            z = np.zeros(2)
            return [(np.zeros((m, 3)), dict(force=z, moment=0.0, relative=0.0,
                                            contact_force=z, contact_moment=0.0))
                    for _ in range(k)]
        part = np.repeat(np.arange(k), count)
        offset = np.concatenate([[0], np.cumsum(count)[:-1]])
        idx = np.repeat(start - offset, count) + np.arange(total)
        c = d.contacts
        P = d.particles
        # the transform of ContactDump.local_frame, per contact (the same operations)
        th = P["theta"][rows]
        co = np.array([math.cos(t) for t in th.tolist()])[part]
        si = np.array([math.sin(t) for t in th.tolist()])[part]
        dx = c["px"][idx] - P["x"][rows][part]
        dy = c["py"][idx] - P["y"][rows][part]
        fx, fy = c["fx"][idx], c["fy"][idx]
        pts = np.column_stack([co * dx + si * dy, -si * dx + co * dy])
        frc = np.column_stack([co * fx + si * fy, -si * fx + co * fy]) / float(thickness)
        sigma, infos = self.solver.stress_many(
            self.points, forces=frc, at=pts, roles=list(c["role"][idx]),
            vertices=np.asarray(c["vertex"][idx]), edges=np.asarray(c["edge"][idx]),
            particle=part, n_particles=k, return_info=True)
        sigma = np.asarray(sigma, dtype=float).reshape(k, m, 3)
        out = []
        for j, info in enumerate(infos):
            imb = dict(force=np.asarray(info.force, float).reshape(2),
                       moment=float(info.moment),
                       relative=float(getattr(info, "relative", float("nan"))),
                       contact_force=np.asarray(info.contact_force, float).reshape(2),
                       contact_moment=float(info.contact_moment))
            out.append((sigma[j], imb))
        return out

    def meta(self) -> "ShapeMeta":
        """What rank 0 needs to write and draw this shape's particles (picklable)."""
        return ShapeMeta(self.shape, self.points, self.trusted,
                         np.asarray(self.solver.element_midpoints, float),
                         np.asarray(self.solver.element_normals, float),
                         np.asarray(self.solver.element_lengths, float),
                         self.scheme, self.point_mode)

    def trusted_outline(self) -> np.ndarray:
        return _trusted_outline(self.shape, np.asarray(self.solver.element_lengths))


def _trusted_outline(shape, element_lengths) -> np.ndarray:
    """The boundary of the trusted area (closed polygon, local frame): the core polygon,
    or for a disk the circle of radius R - l/2."""
    if shape.is_disk:
        r = shape.sphero_radius - 0.5 * float(np.max(element_lengths))
        t = np.linspace(0.0, 2.0 * math.pi, 181)
        return r * np.column_stack([np.cos(t), np.sin(t)])
    v = shape.vertices
    return np.vstack([v, v[:1]])


class ShapeMeta:
    """A shape's evaluation points and BEM elements, without the solver (for writing and
    plotting on rank 0, which may not have built the solver itself)."""

    def __init__(self, shape, points, trusted, element_midpoints, element_normals,
                 element_lengths, scheme, point_mode):
        self.shape = shape
        self.points = points
        self.trusted = trusted
        self.element_midpoints = element_midpoints
        self.element_normals = element_normals
        self.element_lengths = element_lengths
        self.n_elements = int(element_lengths.shape[0])
        self.scheme = scheme
        self.point_mode = point_mode
        self._tri = None

    def __getstate__(self):
        d = dict(self.__dict__)
        d["_tri"] = None
        return d

    def __setstate__(self, d):
        self.__dict__.update(d)

    def trusted_outline(self) -> np.ndarray:
        return _trusted_outline(self.shape, self.element_lengths)

    def triangles(self):
        """Triangles (t, 3) of the grid points with at least one trusted corner (for plots,
        drawn clipped to :meth:`trusted_outline`)."""
        if self._tri is None:
            if self.point_mode != "grid" or self.points.shape[0] < 3:
                self._tri = np.zeros((0, 3), np.int64)
            else:
                from matplotlib.tri import Triangulation

                t = Triangulation(self.points[:, 0], self.points[:, 1]).triangles
                self._tri = t[np.any(self.trusted[t], axis=1)]
        return self._tri


def shape_key(shape: Shape):
    return (shape.name, shape.sphero_radius, shape.vertices.shape, shape.vertices.tobytes())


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
        limit = getattr(ops[key].solver, "max_memory", None)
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
            with _shape_warnings(notes, key):
                res = op.stress_many(d, pids, thickness)
        except Exception:
            res = []
            for pid in pids:
                try:
                    with _shape_warnings(notes, key):
                        res.append(op.stress(d.local_frame(pid), thickness))
                except Exception as exc:
                    raise ComputeError(f"{d.path}: particle {pid} (shape "
                                       f"{op.shape.name!r}): {type(exc).__name__}: "
                                       f"{_one_line(exc)}") from exc
        out.update(zip(idx, res))
        progress.update(len(idx))
    return out


def _derived(sigma, theta, s, points, quantities):
    """Everything that is stored for one particle (computed on rank 0 only)."""
    sg = rotate_stress(sigma, theta)
    res = {"points_global": _to_global(points, theta, s), "_sigma_global": sg}
    if "sigma" in quantities:
        res["sigma"] = sigma
        res["sigma_global"] = sg
    if "principal" in quantities or "max_principal" in quantities:
        pr, ang = principal_stresses(sg)
        if "principal" in quantities:
            res["principal"] = pr
            res["angle"] = ang
        if "max_principal" in quantities:
            res["max_principal"] = np.ascontiguousarray(pr[:, 0])
    return res


def _write_hdf5(path, args, paths, dumps, tasks, results, ops, skipped, quantities,
                nranks, elapsed):
    import h5py

    with atomic_output(path) as tmp:
        with h5py.File(tmp, "w") as f:
            A = f.attrs
            A["format"] = "pybsem stress results"
            A["format_version"] = HDF5_FORMAT_VERSION
            A["pybsem_version"] = pybsem_version()
            A["dump_format_version"] = _dump.FORMAT_VERSION
            A["shear_modulus"] = float(args.shear_modulus)
            A["poisson"] = float(args.poisson)
            A["plane"] = args.plane
            any_op = next(iter(ops.values()), None)
            A["scheme"] = any_op.scheme if any_op is not None else (args.scheme or "default")
            A["units"] = "SI (Pa, m)"
            A["sign_convention"] = "tension positive"
            A["stress_components"] = np.array(["sigma_xx", "sigma_yy", "sigma_xy"], dtype="S")
            A["sources"] = np.array([os.path.abspath(p) for p in paths], dtype=h5py.string_dtype())
            A["timesteps"] = np.array([d.timestep for d in dumps], dtype=np.int64)
            A["times"] = np.array([d.time for d in dumps], dtype=np.float64)
            A["quantities"] = ",".join(quantities)
            A["points"] = args.points
            A["grid"] = int(args.grid)
            A["line_angle_deg"] = float(args.line_angle)
            A["trusted_only"] = bool(args.trusted_only)
            if args.element_length:
                A["element_length"] = float(args.element_length)
            A["element_length_rule"] = ("sphero_radius" if args.element_length is None
                                        else "fixed")
            A["disk_elements"] = int(args.disk_elements)
            A["n_particles"] = len(results)
            A["mpi_ranks"] = int(nranks)
            A["elapsed_s"] = float(elapsed)
            A["command"] = " ".join([PROG] + sys.argv[1:])
            if getattr(args, "layout", "per-particle") == "stacked":
                A["layout"] = "stacked"  # absent: the per-particle layout

            # shapes: the fixed evaluation points, once per distinct shape
            sg_root = f.create_group("shapes")
            shape_paths = {}
            used = set()
            for key, op in ops.items():
                name = op.shape.name
                gname, j = name, 2
                while gname in used:
                    gname, j = f"{name}_{j}", j + 1
                used.add(gname)
                g = sg_root.create_group(gname)
                g["vertices"] = op.shape.vertices
                g["points"] = op.points
                g["trusted"] = op.trusted
                g["element_midpoints"] = op.element_midpoints
                g["element_normals"] = op.element_normals
                g["element_lengths"] = op.element_lengths
                g.attrs["name"] = name
                g.attrs["sphero_radius"] = op.shape.sphero_radius
                g.attrs["is_disk"] = op.shape.is_disk
                g.attrs["n_elements"] = op.n_elements
                g.attrs["area"] = op.shape.area
                g.attrs["bounding_radius"] = op.shape.bounding_radius
                g.attrs["circularity"] = op.shape.circularity
                shape_paths[key] = g.name

            dg_root = f.create_group("dumps")
            by_dump = {}
            for i, (k, pid) in enumerate(tasks):
                by_dump.setdefault(k, []).append((i, pid))
            for k, d in enumerate(dumps):
                dg = dg_root.create_group(str(k))
                dg.attrs["path"] = os.path.abspath(paths[k])
                dg.attrs["timestep"] = d.timestep
                dg.attrs["time"] = d.time
                dg.attrs["dump_format_version"] = d.version
                for q, v in d.quasistatic.items():
                    dg.attrs[f"quasistatic_{q}"] = v
                for m, v in d.material.items():
                    dg.attrs[f"material_{m}"] = v
                dg.attrs["thickness"] = d.material.get("thickness", 1.0)
                dg.attrs["walls"] = np.array(
                    [f"{pt} {nm} {pos!r}" for pt, (nm, pos) in sorted(d.walls.items(),
                                                                     reverse=True)],
                    dtype=h5py.string_dtype())
                if getattr(args, "layout", "per-particle") == "stacked":
                    _write_stacked(dg, d, by_dump.get(k, []), results, shape_paths, f)
                    continue
                pg = dg.create_group("particles")
                done_ids, skipped_ids = [], []
                for i, pid in by_dump.get(k, []):
                    shape = d.shape_of(pid)
                    key = shape_key(shape)
                    if i not in results:
                        skipped_ids.append(pid)
                        continue
                    sigma, imb, derived = results[i]
                    row = d.particle(pid)
                    theta = row["theta"]
                    g = pg.create_group(str(pid))
                    sp = f[shape_paths[key]]
                    g["points"] = sp["points"]  # hard links: same data for a shape
                    g["trusted"] = sp["trusted"]
                    for name in ("points_global", "sigma", "sigma_global", "principal",
                                 "angle", "max_principal"):
                        if name in derived:
                            g[name] = derived[name]
                    c, s = math.cos(theta), math.sin(theta)

                    def glob(v):
                        return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])

                    g.attrs["imbalance_force"] = glob(imb["force"])
                    g.attrs["imbalance_force_local"] = np.asarray(imb["force"], float)
                    g.attrs["imbalance_moment"] = float(imb["moment"])
                    g.attrs["imbalance_relative"] = float(imb["relative"])
                    g.attrs["contact_force_sum"] = glob(imb["contact_force"])
                    g.attrs["contact_moment_sum"] = float(imb["contact_moment"])
                    g.attrs["shape"] = shape.name
                    g.attrs["shape_index"] = int(row["shape"])
                    g.attrs["shape_group"] = shape_paths[key]
                    g.attrs["position"] = np.array([row["x"], row["y"]])
                    g.attrs["theta"] = theta
                    g.attrs["ncontacts"] = int(row["ncontacts"])
                    g.attrs["dump_force"] = np.array([row["fx"], row["fy"]])
                    g.attrs["dump_torque"] = row["torque"]
                    done_ids.append(pid)
                dg["ids"] = np.array(done_ids, dtype=np.int64)
                dg["skipped_ids"] = np.array(skipped_ids, dtype=np.int64)


#: the per-particle datasets, stacked (k, m, ...) in the stacked layout when present
_STACKED_FIELDS = ("points_global", "sigma", "sigma_global", "principal", "angle",
                   "max_principal")


def _write_stacked(dg, d, items, results, shape_paths, f):
    """The stacked layout of one dump (docs/hdf5-format.md): ``dg/stacked/<shape group>``
    with (k, ...) arrays, rows in the order of ``dg/ids``, and the index ``dg/group``,
    ``dg/row`` (per id of ``dg/ids``) into ``dg.attrs["groups"]``."""
    import h5py

    done, skipped = [], []
    per_shape = {}  # shape key -> [(pid, result, dump row)]
    for i, pid in items:
        if i not in results:
            skipped.append(pid)
            continue
        key = shape_key(d.shape_of(pid))
        per_shape.setdefault(key, []).append((pid, results[i], d.particle(pid)))
        done.append(pid)
    sroot = dg.create_group("stacked")
    names = []
    loc = {}
    for key, rows in per_shape.items():
        spath = shape_paths[key]
        gname = spath.rsplit("/", 1)[-1]
        g = sroot.create_group(gname)
        names.append(gname)
        sp = f[spath]
        g["points"] = sp["points"]  # hard links, as in the per-particle layout
        g["trusted"] = sp["trusted"]
        ids = np.array([r[0] for r in rows], dtype=np.int64)
        g["ids"] = ids
        for j, pid in enumerate(ids.tolist()):
            loc[pid] = (len(names) - 1, j)
        ders = [r[1][2] for r in rows]
        for name in _STACKED_FIELDS:
            if name in ders[0]:
                g[name] = np.stack([der[name] for der in ders])
        th = np.array([r[2]["theta"] for r in rows], dtype=float)
        # math.cos / math.sin per particle: bit for bit the per-particle layout's numbers
        c = np.array([math.cos(t) for t in th.tolist()])
        s = np.array([math.sin(t) for t in th.tolist()])

        def glob(v):  # (k, 2) local -> global, as the per-particle layout does it
            v = np.asarray(v, float)
            return np.column_stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]])

        imbs = [r[1][1] for r in rows]
        f_loc = np.array([np.asarray(m["force"], float) for m in imbs]).reshape(-1, 2)
        cf_loc = np.array([np.asarray(m["contact_force"], float) for m in imbs]).reshape(-1, 2)
        g["imbalance_force"] = glob(f_loc)
        g["imbalance_force_local"] = f_loc
        g["imbalance_moment"] = np.array([float(m["moment"]) for m in imbs])
        g["imbalance_relative"] = np.array([float(m["relative"]) for m in imbs])
        g["contact_force_sum"] = glob(cf_loc)
        g["contact_moment_sum"] = np.array([float(m["contact_moment"]) for m in imbs])
        g["shape_index"] = np.array([int(r[2]["shape"]) for r in rows], dtype=np.int64)
        g["positions"] = np.array([[r[2]["x"], r[2]["y"]] for r in rows], dtype=float)
        g["theta"] = th
        g["ncontacts"] = np.array([int(r[2]["ncontacts"]) for r in rows], dtype=np.int64)
        g["dump_force"] = np.array([[r[2]["fx"], r[2]["fy"]] for r in rows], dtype=float)
        g["dump_torque"] = np.array([r[2]["torque"] for r in rows], dtype=float)
        g.attrs["shape"] = d.shape_of(rows[0][0]).name
        g.attrs["shape_group"] = spath
    order = sorted(done)
    dg["ids"] = np.array(order, dtype=np.int64)
    dg["skipped_ids"] = np.array(skipped, dtype=np.int64)
    dg["group"] = np.array([loc[p][0] for p in order], dtype=np.int32)
    dg["row"] = np.array([loc[p][1] for p in order], dtype=np.int64)
    dg.attrs["groups"] = np.array(names, dtype=h5py.string_dtype())


def _plot_paths(output, n_dumps):
    stem = os.path.splitext(os.path.abspath(output))[0]
    names = ("sigma_xx", "tau_xy", "sigma_yy", "max_principal")
    out = []
    for k in range(n_dumps):
        pre = stem if n_dumps == 1 else f"{stem}_{k:03d}"
        out.append({q: f"{pre}_{q}.png" for q in names})
    return out


def _to_global(pts, theta, s):
    c, sn = math.cos(theta), math.sin(theta)
    return np.column_stack([s[0] + c * pts[:, 0] - sn * pts[:, 1],
                            s[1] + sn * pts[:, 0] + c * pts[:, 1]])


PLOT_QUANTITIES = {"sigma_xx": r"$\sigma_{xx}$", "tau_xy": r"$\tau_{xy}$",
                   "sigma_yy": r"$\sigma_{yy}$",
                   "max_principal": r"maximum principal stress $\sigma_1$"}


def _plot(args, paths, dumps, tasks, results, ops):
    """One PNG per quantity and dump: each particle's global-frame field on its global
    points, clipped to its trusted area, particle outlines and walls drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon
    from matplotlib.tri import Triangulation

    written = []
    files = _plot_paths(args.output, len(dumps))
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
                          _to_global(shape.outline(), th, s),
                          _to_global(op.trusted_outline(), th, s)))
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
            with _shape_warnings(notes, key):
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
            der = _derived(sigma, float(d.particles["theta"][row_i]), s, op.points,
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
        _write_hdf5(args.output, args, paths, dumps, tasks, results, ops, skipped_shapes,
                    quantities, size, elapsed)
        t1 = time.perf_counter()
        pngs = _plot(args, paths, dumps, tasks, results, ops) if args.plot else []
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
