"""Spheropolygon shape templates: the shape file (``docs/shape-format.md``), geometry.

A shape is a convex polygon (its *core*, vertices counter-clockwise in the particle's local
frame) dilated by a disk of radius ``a`` (the sphero-radius). A one-vertex shape is a disk of
radius ``a``; a two-vertex shape is a rounded segment. ``docs/contact-model.md`` section 1
states the rules implemented here: area, centroid, moment of inertia (core polygon + one
rectangle per edge + one circular sector per vertex, exactly), bounding radius and validity.

Public API::

    Shape(name, vertices, sphero_radius)          # validated, NOT re-centred
    make_shape(name, vertices, sphero_radius)     # validated and centred (centroid -> origin)
    read_shape_file(path) -> list[Shape]
    write_shape_file(path, shapes)
    regular_polygon(n, area, sphero_radius, name=None) -> Shape
    disk(radius, name="disk") -> Shape
    ellipse_polygon(aspect_ratio, area, n_vertices, sphero_radius, name=None) -> Shape
    paper_shapes() -> list[Shape]                 # the paper's section 4 set
    spheropolygon_properties(vertices, a) -> dict  # area, centroid, polar second moment

Command line: ``python -m pybsem.shapes --help``.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import textwrap
from dataclasses import dataclass, field

import numpy as np

from ._files import atomic_write_text  # noqa: F401  (public here since 0.1.0)

__all__ = [
    "Shape",
    "ShapeError",
    "ShapeFileError",
    "make_shape",
    "read_shape_file",
    "write_shape_file",
    "format_shape_file",
    "regular_polygon",
    "disk",
    "ellipse_polygon",
    "paper_shapes",
    "spheropolygon_properties",
    "signed_area",
    "NAME_RE",
    "PAPER_AREA",
    "PAPER_SPHERO_RADIUS",
]

#: valid shape names (shape-format.md)
NAME_RE = re.compile(r"^[A-Za-z0-9_-]+$")

#: the paper's section 4: every particle has the area of a disk of radius 2 cm
PAPER_AREA = 4.0 * math.pi * 1e-4
PAPER_DISK_RADIUS = 0.02
PAPER_SPHERO_RADIUS = 1e-3

#: convexity tolerance of contact-model.md section 1: cross <= CONVEX_TOL * L^2 is rejected
CONVEX_TOL = 1e-12


class ShapeError(ValueError):
    """An invalid shape (too few vertices, non-positive sphero-radius, bad core)."""


class ShapeFileError(ShapeError):
    """An error in a shape file; the message names the file, the line and the value."""

    def __init__(self, path, line, message, value=None):
        self.path = None if path is None else str(path)
        self.line = line
        self.value = value
        self.reason = message
        where = f"{self.path or '<shape file>'}"
        if line is not None:
            where += f":{line}"
        super().__init__(f"{where}: {message}")


# --------------------------------------------------------------------------------------
# geometry
# --------------------------------------------------------------------------------------


def signed_area(v: np.ndarray) -> float:
    """Signed area of a polygon (n, 2), m^2: positive when counter-clockwise."""
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def check_core(vertices, sphero_radius) -> None:
    """Raise :class:`ShapeError` unless ``vertices`` and ``sphero_radius`` make a valid shape.

    Rules (contact-model.md section 1): at least one vertex, finite coordinates, a > 0;
    two vertices must be distinct; three or more must be a counter-clockwise,
    non-degenerate, convex polygon (every cross product of consecutive edges
    > 1e-12 L^2, L the longest edge).
    """
    v = np.asarray(vertices, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2:
        raise ShapeError(f"vertices must be an (n, 2) array, got shape {v.shape}")
    n = v.shape[0]
    if n < 1:
        raise ShapeError("a shape needs at least 1 vertex")
    if not np.all(np.isfinite(v)):
        raise ShapeError("vertex coordinates must be finite")
    a = float(sphero_radius)
    if not (math.isfinite(a) and a > 0.0):
        raise ShapeError(f"sphero_radius must be > 0, got {sphero_radius!r}")
    if n == 2:
        if float(np.hypot(*(v[1] - v[0]))) <= 0.0:
            raise ShapeError("degenerate two-vertex shape: the vertices coincide")
    elif n >= 3:
        area = signed_area(v)
        if area < 0.0:
            raise ShapeError(
                f"core polygon is clockwise (signed area {area:.6g}): list the vertices "
                "counter-clockwise"
            )
        e = np.roll(v, -1, axis=0) - v
        lengths = np.hypot(e[:, 0], e[:, 1])
        lmax = float(lengths.max())
        if area <= CONVEX_TOL * lmax * lmax or lmax == 0.0:
            raise ShapeError(f"degenerate core polygon (signed area {area:.6g})")
        en = np.roll(e, -1, axis=0)
        cross = e[:, 0] * en[:, 1] - e[:, 1] * en[:, 0]
        bad = np.nonzero(cross <= CONVEX_TOL * lmax * lmax)[0]
        if bad.size:
            k = int((bad[0] + 1) % n)
            raise ShapeError(
                f"core polygon is not strictly convex at vertex {k} "
                f"({v[k, 0]:.17g} {v[k, 1]:.17g}): cross product {cross[bad[0]]:.6g}"
            )


def spheropolygon_properties(vertices, sphero_radius) -> dict:
    """Exact area, centroid and polar second moment of a spheropolygon.

    The body is the union of the core polygon (n >= 3), one rectangle ``L_e x a`` outside
    each edge and one circular sector of radius ``a`` at each vertex (opening angle = the
    exterior angle). Returns a dict with ``area``, ``centroid`` (2,), ``polar`` (the integral
    of |x|^2 over the body about the *given* origin), ``polar_centroid`` (about the
    centroid), ``core_area``, ``core_perimeter``, ``perimeter`` (of the spheropolygon).
    No validity check: call :func:`check_core` first.
    """
    v = np.asarray(vertices, dtype=float)
    a = float(sphero_radius)
    n = v.shape[0]
    area = 0.0
    first = np.zeros(2)
    polar = 0.0

    # the disk / every vertex sector
    if n == 1:
        area = math.pi * a * a
        first = area * v[0]
        polar = area * float(v[0] @ v[0]) + 0.5 * math.pi * a**4
        core_area = 0.0
        core_perimeter = 0.0
    else:
        # core polygon (n >= 3); triangle fan about the origin, exact
        core_area = 0.0
        if n >= 3:
            x0, y0 = v[:, 0], v[:, 1]
            x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
            c = x0 * y1 - x1 * y0
            core_area = 0.5 * float(np.sum(c))
            area += core_area
            first = first + np.array(
                [float(np.sum((x0 + x1) * c)) / 6.0, float(np.sum((y0 + y1) * c)) / 6.0]
            )
            ixx = float(np.sum((y0 * y0 + y0 * y1 + y1 * y1) * c)) / 12.0  # int y^2
            iyy = float(np.sum((x0 * x0 + x0 * x1 + x1 * x1) * c)) / 12.0  # int x^2
            polar += ixx + iyy
        # edges: e goes from vertex e to e+1 (a two-vertex shape has 0->1 and 1->0)
        d = np.roll(v, -1, axis=0) - v
        lengths = np.hypot(d[:, 0], d[:, 1])
        core_perimeter = float(np.sum(lengths))
        t = d / lengths[:, None]
        nout = np.column_stack([t[:, 1], -t[:, 0]])  # outward normal of a CCW polygon
        for e in range(n):
            length = lengths[e]
            ra = length * a
            c = 0.5 * (v[e] + v[(e + 1) % n]) + 0.5 * a * nout[e]
            area += ra
            first = first + ra * c
            polar += ra * float(c @ c) + ra * (length * length + a * a) / 12.0
        # vertex sectors: from the incoming edge's normal to the outgoing edge's normal
        for k in range(n):
            n_in = nout[(k - 1) % n]
            n_out = nout[k]
            phi = math.atan2(
                float(n_in[0] * n_out[1] - n_in[1] * n_out[0]), float(n_in @ n_out)
            )
            if n == 2:
                phi = math.pi  # exactly antiparallel normals
            if phi <= 0.0:
                continue
            half = 0.5 * phi
            ca, sa = math.cos(half), math.sin(half)
            bis = np.array([ca * n_in[0] - sa * n_in[1], sa * n_in[0] + ca * n_in[1]])
            sect_area = 0.5 * a * a * phi
            rc = (2.0 * a * math.sin(half) / (3.0 * half)) * bis  # sector centroid - apex
            area += sect_area
            first = first + sect_area * (v[k] + rc)
            polar += (
                sect_area * float(v[k] @ v[k])
                + 2.0 * sect_area * float(v[k] @ rc)
                + 0.25 * phi * a**4
            )
    centroid = first / area
    polar_c = polar - area * float(centroid @ centroid)
    return {
        "area": area,
        "centroid": centroid,
        "polar": polar,
        "polar_centroid": polar_c,
        "core_area": core_area,
        "core_perimeter": core_perimeter,
        "perimeter": core_perimeter + 2.0 * math.pi * a,
    }


@dataclass(frozen=True, eq=False)
class Shape:
    """A spheropolygon shape template (immutable).

    ``vertices`` (n, 2) in the local frame (counter-clockwise), ``sphero_radius`` a > 0.
    The constructor validates but does not move the vertices: use :func:`make_shape` (or
    the file reader) to get them shifted so that the spheropolygon centroid is the origin.

    Derived (read-only): ``n_vertices``, ``is_disk``, ``area`` (m^2, per unit thickness),
    ``inertia`` (moment of inertia per unit mass about the centroid, m^2: multiply by the
    mass), ``centroid`` (of the spheropolygon, ~0 for a centred shape), ``bounding_radius``
    (max |v| + a), ``core_area``, ``core_perimeter``, ``perimeter`` (spheropolygon,
    B0 + 2 pi a), ``circularity`` (4 pi A / B^2), ``radius`` (disk radius; None otherwise).
    """

    name: str
    vertices: np.ndarray
    sphero_radius: float
    area: float = field(init=False)
    inertia: float = field(init=False)
    centroid: np.ndarray = field(init=False)
    bounding_radius: float = field(init=False)
    core_area: float = field(init=False)
    core_perimeter: float = field(init=False)
    perimeter: float = field(init=False)
    circularity: float = field(init=False)

    def __post_init__(self):
        name = str(self.name)
        if not NAME_RE.match(name):
            raise ShapeError(f"invalid shape name {name!r} (allowed: [A-Za-z0-9_-]+)")
        v = np.array(self.vertices, dtype=float, copy=True)
        if v.ndim == 1 and v.size == 2:
            v = v.reshape(1, 2)
        check_core(v, self.sphero_radius)
        v.setflags(write=False)
        a = float(self.sphero_radius)
        props = spheropolygon_properties(v, a)
        c = props["centroid"]
        c.setflags(write=False)
        s = object.__setattr__
        s(self, "name", name)
        s(self, "vertices", v)
        s(self, "sphero_radius", a)
        s(self, "area", props["area"])
        s(self, "centroid", c)
        if v.shape[0] == 1:
            s(self, "inertia", 0.5 * a * a + float(v[0] @ v[0]) - float(c @ c))
        else:
            s(self, "inertia", props["polar_centroid"] / props["area"])
        s(self, "bounding_radius", float(np.max(np.hypot(v[:, 0], v[:, 1]))) + a)
        s(self, "core_area", props["core_area"])
        s(self, "core_perimeter", props["core_perimeter"])
        s(self, "perimeter", props["perimeter"])
        s(self, "circularity", 4.0 * math.pi * props["area"] / props["perimeter"] ** 2)

    @property
    def n_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def is_disk(self) -> bool:
        return self.vertices.shape[0] == 1

    @property
    def radius(self):
        """The disk radius for a disk, else None."""
        return self.sphero_radius if self.is_disk else None

    @property
    def n_edges(self) -> int:
        n = self.n_vertices
        return 0 if n == 1 else n

    def mass(self, density: float, thickness: float = 1.0) -> float:
        return float(density) * self.area * float(thickness)

    def moment_of_inertia(self, density: float, thickness: float = 1.0) -> float:
        return self.mass(density, thickness) * self.inertia

    def centred(self) -> "Shape":
        """This shape with its vertices shifted so that the centroid is the origin."""
        return Shape(self.name, self.vertices - self.centroid, self.sphero_radius)

    def renamed(self, name: str) -> "Shape":
        return Shape(name, self.vertices, self.sphero_radius)

    def same_geometry(self, other: "Shape") -> bool:
        return (
            self.sphero_radius == other.sphero_radius
            and self.vertices.shape == other.vertices.shape
            and bool(np.array_equal(self.vertices, other.vertices))
        )

    def __eq__(self, other):
        if not isinstance(other, Shape):
            return NotImplemented
        return self.name == other.name and self.same_geometry(other)

    def __hash__(self):
        return hash((self.name, self.sphero_radius, self.vertices.tobytes()))

    def outline(self, n_arc: int = 16) -> np.ndarray:
        """Points (m, 2) on the spheropolygon boundary, counter-clockwise (for plots)."""
        v, a, n = self.vertices, self.sphero_radius, self.n_vertices
        if n == 1:
            t = np.linspace(0.0, 2.0 * math.pi, 8 * n_arc + 1)
            return v[0] + a * np.column_stack([np.cos(t), np.sin(t)])
        d = np.roll(v, -1, axis=0) - v
        t = d / np.hypot(d[:, 0], d[:, 1])[:, None]
        nout = np.column_stack([t[:, 1], -t[:, 0]])
        pts = []
        for k in range(n):
            a0 = math.atan2(nout[k - 1][1], nout[k - 1][0])
            a1 = math.atan2(nout[k][1], nout[k][0])
            if n == 2:
                a1 = a0 + math.pi
            while a1 < a0:
                a1 += 2.0 * math.pi
            ang = np.linspace(a0, a1, n_arc + 1)
            pts.append(v[k] + a * np.column_stack([np.cos(ang), np.sin(ang)]))
        pts.append(pts[0][:1])
        return np.vstack(pts)

    def __repr__(self):
        return (
            f"Shape(name={self.name!r}, n_vertices={self.n_vertices}, "
            f"sphero_radius={self.sphero_radius:.6g}, area={self.area:.6g})"
        )


def make_shape(name: str, vertices, sphero_radius: float) -> Shape:
    """A validated shape with its vertices shifted so that its centroid is the origin."""
    return Shape(name, vertices, sphero_radius).centred()


# --------------------------------------------------------------------------------------
# generators
# --------------------------------------------------------------------------------------


def _scale_for_area(unit_core: np.ndarray, area: float, a: float) -> float:
    """Scale s such that the spheropolygon of core s * unit_core, radius a, has ``area``.

    area = s^2 A0 + s B0 a + pi a^2 (A0, B0 of the unit core): the positive root.
    """
    props = spheropolygon_properties(unit_core, a)
    a0, b0 = props["core_area"], props["core_perimeter"]
    rest = float(area) - math.pi * a * a
    if not rest > 0.0:
        raise ShapeError(
            f"area {area:.6g} must exceed the area of the sphero-disk pi a^2 = "
            f"{math.pi * a * a:.6g}"
        )
    if a0 == 0.0:  # two-vertex core: linear in s
        return rest / (b0 * a)
    disc = (b0 * a) ** 2 + 4.0 * a0 * rest
    # numerically stable positive root of a0 s^2 + b0 a s - rest = 0
    return 2.0 * rest / (b0 * a + math.sqrt(disc))


_POLY_NAMES = {
    3: "triangle",
    4: "square",
    5: "pentagon",
    6: "hexagon",
    7: "heptagon",
    8: "octagon",
    9: "nonagon",
    10: "decagon",
    11: "hendecagon",
    12: "dodecagon",
}


def regular_polygon(n: int, area: float, sphero_radius: float, name: str | None = None,
                    rotation: float = 0.0) -> Shape:
    """A regular n-gon core (first vertex at polar angle ``rotation``) whose
    *spheropolygon* area (core dilated by ``sphero_radius``) is exactly ``area``."""
    n = int(n)
    if n < 3:
        raise ShapeError(f"a regular polygon needs n >= 3, got {n}")
    a = float(sphero_radius)
    if not a > 0.0:
        raise ShapeError(f"sphero_radius must be > 0, got {sphero_radius!r}")
    t = float(rotation) + 2.0 * math.pi * np.arange(n) / n
    unit = np.column_stack([np.cos(t), np.sin(t)])
    unit[np.abs(unit) < 1e-15] = 0.0  # exact zeros instead of cos(pi/2) round-off
    s = _scale_for_area(unit, area, a)
    return Shape(name or _POLY_NAMES.get(n, f"polygon{n}"), s * unit, a)


def disk(radius: float, name: str = "disk") -> Shape:
    """A disk of radius ``radius`` (one vertex at the origin, sphero-radius = radius)."""
    return Shape(name, np.zeros((1, 2)), float(radius))


def ellipse_polygon(aspect_ratio: float, area: float, n_vertices: int, sphero_radius: float,
                    name: str | None = None) -> Shape:
    """An ellipse-like convex polygon: ``n_vertices`` points at equal parametric angles on an
    ellipse of semi-axes (A, A / aspect_ratio) along the local x and y axes, scaled so that
    the spheropolygon area is ``area``."""
    ar = float(aspect_ratio)
    if not ar >= 1.0:
        raise ShapeError(f"aspect_ratio must be >= 1, got {aspect_ratio!r}")
    n = int(n_vertices)
    if n < 3:
        raise ShapeError(f"an ellipse polygon needs >= 3 vertices, got {n}")
    a = float(sphero_radius)
    if not a > 0.0:
        raise ShapeError(f"sphero_radius must be > 0, got {sphero_radius!r}")
    t = 2.0 * math.pi * np.arange(n) / n
    unit = np.column_stack([np.cos(t), np.sin(t) / ar])
    s = _scale_for_area(unit, area, a)
    if name is None:
        name = f"ellipse{n}_ar{ar:g}".replace(".", "p")
    return make_shape(name, s * unit, a)


def paper_shapes() -> list[Shape]:
    """The paper's section 4 set, in this order (LAMMPS shape index 1..4): ``disk``
    (R = 0.02 m), ``dodecagon``, ``decagon``, ``octagon``, all of spheropolygon area
    4 pi cm^2 and sphero-radius 1 mm."""
    return [
        disk(PAPER_DISK_RADIUS, "disk"),
        regular_polygon(12, PAPER_AREA, PAPER_SPHERO_RADIUS, "dodecagon"),
        regular_polygon(10, PAPER_AREA, PAPER_SPHERO_RADIUS, "decagon"),
        regular_polygon(8, PAPER_AREA, PAPER_SPHERO_RADIUS, "octagon"),
    ]


# --------------------------------------------------------------------------------------
# the shape file
# --------------------------------------------------------------------------------------


def _num(tok: str, path, line: int, what: str) -> float:
    try:
        val = float(tok)
    except ValueError:
        raise ShapeFileError(path, line, f"{what}: not a number: {tok!r}", tok) from None
    if not math.isfinite(val):
        raise ShapeFileError(path, line, f"{what}: not a finite number: {tok!r}", tok)
    return val


def _int(tok: str, path, line: int, what: str) -> int:
    try:
        return int(tok)
    except ValueError:
        raise ShapeFileError(path, line, f"{what}: not an integer: {tok!r}", tok) from None


def parse_shape_text(text: str, path=None) -> list[Shape]:
    """Parse the text of a shape file (see :func:`read_shape_file`)."""
    lines = []
    for no, raw in enumerate(text.splitlines(), start=1):
        s = raw.split("#", 1)[0].strip()
        if s:
            lines.append((no, s.split()))
    if not lines:
        raise ShapeFileError(path, None, "empty shape file: 'version 1' missing")
    no, toks = lines[0]
    if toks[0] != "version":
        raise ShapeFileError(
            path, no, f"the first line must be 'version 1', got {' '.join(toks)!r}", toks[0]
        )
    if len(toks) != 2:
        raise ShapeFileError(path, no, f"expected 'version 1', got {' '.join(toks)!r}")
    version = _int(toks[1], path, no, "version")
    if version != 1:
        raise ShapeFileError(path, no, f"unsupported shape file version {version}", toks[1])

    shapes: list[Shape] = []
    seen: dict[str, int] = {}
    cur = None  # dict(name, line, radius, radius_line, vertices, nvert, vert_line)

    def finish(cur, end_line):
        if cur is None:
            return
        if cur["radius"] is None:
            raise ShapeFileError(
                path, cur["line"], f"shape {cur['name']!r}: no 'sphero_radius' line"
            )
        if cur["nvert"] is None:
            raise ShapeFileError(path, cur["line"], f"shape {cur['name']!r}: no 'vertices' line")
        if len(cur["vertices"]) != cur["nvert"]:
            raise ShapeFileError(
                path,
                end_line,
                f"shape {cur['name']!r}: 'vertices {cur['nvert']}' (line {cur['vert_line']}) "
                f"but {len(cur['vertices'])} vertex lines follow",
                str(cur["nvert"]),
            )
        try:
            shp = make_shape(cur["name"], np.array(cur["vertices"], float).reshape(-1, 2),
                             cur["radius"])
        except ShapeError as exc:
            raise ShapeFileError(
                path, cur["line"], f"shape {cur['name']!r}: {exc}", cur["name"]
            ) from None
        shapes.append(shp)

    for no, toks in lines[1:]:
        key = toks[0]
        # vertex lines of the current shape
        if cur is not None and cur["nvert"] is not None and len(cur["vertices"]) < cur["nvert"]:
            if key in ("shape", "sphero_radius", "vertices", "version"):
                raise ShapeFileError(
                    path,
                    no,
                    f"shape {cur['name']!r}: 'vertices {cur['nvert']}' (line "
                    f"{cur['vert_line']}) but only {len(cur['vertices'])} vertex lines "
                    f"before {key!r}",
                    str(cur["nvert"]),
                )
            if len(toks) != 2:
                raise ShapeFileError(
                    path, no, f"a vertex line must be 'x y', got {' '.join(toks)!r}",
                    " ".join(toks),
                )
            cur["vertices"].append(
                (_num(toks[0], path, no, "vertex x"), _num(toks[1], path, no, "vertex y"))
            )
            continue
        if key == "shape":
            finish(cur, no)
            if len(toks) != 2:
                raise ShapeFileError(path, no, f"expected 'shape NAME', got {' '.join(toks)!r}")
            name = toks[1]
            if not NAME_RE.match(name):
                raise ShapeFileError(
                    path, no, f"invalid shape name {name!r} (allowed: [A-Za-z0-9_-]+)", name
                )
            if name in seen:
                raise ShapeFileError(
                    path, no, f"duplicate shape name {name!r} (first at line {seen[name]})", name
                )
            seen[name] = no
            cur = dict(name=name, line=no, radius=None, nvert=None, vertices=[], vert_line=None)
        elif key == "sphero_radius":
            if cur is None:
                raise ShapeFileError(path, no, "'sphero_radius' before any 'shape NAME'", key)
            if cur["radius"] is not None:
                raise ShapeFileError(path, no, f"shape {cur['name']!r}: second 'sphero_radius'")
            if cur["nvert"] is not None:
                raise ShapeFileError(
                    path, no, f"shape {cur['name']!r}: 'sphero_radius' must come before "
                    "'vertices'", key,
                )
            if len(toks) != 2:
                raise ShapeFileError(path, no, f"expected 'sphero_radius A', got {' '.join(toks)!r}")
            r = _num(toks[1], path, no, "sphero_radius")
            if not r > 0.0:
                raise ShapeFileError(
                    path, no, f"shape {cur['name']!r}: sphero_radius must be > 0, got {toks[1]}",
                    toks[1],
                )
            cur["radius"] = r
        elif key == "vertices":
            if cur is None:
                raise ShapeFileError(path, no, "'vertices' before any 'shape NAME'", key)
            if cur["radius"] is None:
                raise ShapeFileError(
                    path, no, f"shape {cur['name']!r}: 'vertices' before 'sphero_radius'", key
                )
            if cur["nvert"] is not None:
                raise ShapeFileError(path, no, f"shape {cur['name']!r}: second 'vertices' line")
            if len(toks) != 2:
                raise ShapeFileError(path, no, f"expected 'vertices N', got {' '.join(toks)!r}")
            nv = _int(toks[1], path, no, "vertex count")
            if nv < 1:
                raise ShapeFileError(
                    path, no, f"shape {cur['name']!r}: vertex count must be >= 1, got {nv}",
                    toks[1],
                )
            cur["nvert"] = nv
            cur["vert_line"] = no
        elif key == "version":
            raise ShapeFileError(path, no, "'version' may appear only once, on the first line", key)
        else:
            if cur is not None and cur["nvert"] is not None and len(toks) == 2:
                try:
                    float(toks[0]), float(toks[1])
                    looks_like_vertex = True
                except ValueError:
                    looks_like_vertex = False
                if looks_like_vertex:
                    raise ShapeFileError(
                        path, no, f"shape {cur['name']!r}: more vertex lines than "
                        f"'vertices {cur['nvert']}' (line {cur['vert_line']})",
                        " ".join(toks),
                    )
            raise ShapeFileError(path, no, f"unknown keyword {key!r}", key)
    finish(cur, lines[-1][0])
    if not shapes:
        raise ShapeFileError(path, lines[-1][0], "no shapes in the file")
    return shapes


def read_shape_file(path) -> list[Shape]:
    """Read a shape file (docs/shape-format.md, version 1).

    Returns the shapes in file order (index i in the file is ``shapes[i - 1]``), each with
    its vertices shifted so that the spheropolygon centroid is the origin. Raises
    :class:`ShapeFileError` naming the file, the line and the offending value.
    """
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except OSError as exc:
        raise ShapeFileError(path, None, f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ShapeFileError(path, None, f"not a text file: {exc}") from None
    return parse_shape_text(text, path)


def format_shape_file(shapes, header: str | None = None) -> str:
    """The text of a shape file holding ``shapes`` (full precision, %.17g)."""
    shapes = list(shapes)
    names = [s.name for s in shapes]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ShapeError(f"duplicate shape names: {sorted(dup)}")
    if not shapes:
        raise ShapeError("no shapes to write")
    out = ["# pybsem shape file (docs/shape-format.md)"]
    if header:
        out += ["# " + line for line in header.splitlines()]
    out.append("version 1")
    for i, s in enumerate(shapes, start=1):
        out.append("")
        out.append(
            f"# index {i}: area {s.area:.10g} m^2, circularity {s.circularity:.6g}, "
            f"inertia/mass {s.inertia:.10g} m^2"
        )
        out.append(f"shape {s.name}")
        out.append(f"sphero_radius {s.sphero_radius:.17g}")
        out.append(f"vertices {s.n_vertices}")
        for x, y in s.vertices:
            out.append(f"{x:.17g} {y:.17g}")
    return "\n".join(out) + "\n"




def write_shape_file(path, shapes, header: str | None = None) -> None:
    """Write ``shapes`` to ``path`` (version 1, %.17g), atomically."""
    atomic_write_text(path, format_shape_file(shapes, header))


# --------------------------------------------------------------------------------------
# command line
# --------------------------------------------------------------------------------------


def _describe(shapes, index0=1) -> str:
    rows = [f"{'idx':>3} {'name':<16} {'nv':>3} {'a (m)':>10} {'area (m^2)':>13} "
            f"{'I/m (m^2)':>13} {'R_bound (m)':>12} {'CR':>8}"]
    for i, s in enumerate(shapes, start=index0):
        rows.append(
            f"{i:>3} {s.name:<16} {s.n_vertices:>3} {s.sphero_radius:>10.4g} "
            f"{s.area:>13.7g} {s.inertia:>13.7g} {s.bounding_radius:>12.6g} "
            f"{s.circularity:>8.5f}"
        )
    return "\n".join(rows)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m pybsem.shapes",
        description=textwrap.fill(
            "Write and inspect pybsem shape files (docs/shape-format.md, version 1). "
            "Every generator takes the *spheropolygon* area (core dilated by the "
            "sphero-radius) and solves for the core size exactly. Lengths in metres. "
            "Vertices are counter-clockwise; on reading they are shifted so that the "
            "spheropolygon centroid is the origin.", 79),
        epilog=(
            "examples:\n"
            "  python -m pybsem.shapes paper -o inputs/shapes.txt\n"
            "  python -m pybsem.shapes regular 6 --area 1.2566e-3 --sphero-radius 1e-3 -o hex.txt\n"
            "  python -m pybsem.shapes ellipse 2.0 --area 1.2566e-3 --vertices 16 "
            "--sphero-radius 1e-3 -o shapes.txt --append\n"
            "  python -m pybsem.shapes info inputs/shapes.txt"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def out_opts(sp):
        sp.add_argument("-o", "--output", required=True, help="shape file to write")
        sp.add_argument("--append", action="store_true",
                        help="add to the shapes already in OUTPUT instead of replacing it")
        sp.add_argument("--quiet", action="store_true", help="do not print the shape table")

    sp = sub.add_parser("paper", help="the paper's section 4 set: disk, dodecagon, decagon, "
                        "octagon (area 4 pi cm^2, sphero-radius 1 mm), indices 1..4")
    out_opts(sp)

    sp = sub.add_parser("regular", help="a regular polygon of a given spheropolygon area")
    sp.add_argument("n", type=int, help="number of vertices (>= 3)")
    sp.add_argument("--area", type=float, required=True, help="spheropolygon area (m^2)")
    sp.add_argument("--sphero-radius", type=float, required=True, help="sphero-radius a (m)")
    sp.add_argument("--rotation", type=float, default=0.0,
                    help="polar angle of the first vertex (rad, default 0)")
    sp.add_argument("--name", help="shape name (default: octagon, decagon, ... or polygonN)")
    out_opts(sp)

    sp = sub.add_parser("disk", help="a disk (one vertex, sphero-radius = radius)")
    g = sp.add_mutually_exclusive_group(required=True)
    g.add_argument("--radius", type=float, help="radius (m)")
    g.add_argument("--area", type=float, help="area (m^2)")
    sp.add_argument("--name", default="disk", help="shape name (default disk)")
    out_opts(sp)

    sp = sub.add_parser("ellipse", help="an ellipse-like convex polygon of a given aspect ratio")
    sp.add_argument("aspect_ratio", type=float, help="major / minor semi-axis (>= 1)")
    sp.add_argument("--area", type=float, required=True, help="spheropolygon area (m^2)")
    sp.add_argument("--vertices", type=int, default=16, help="number of vertices (default 16)")
    sp.add_argument("--sphero-radius", type=float, required=True, help="sphero-radius a (m)")
    sp.add_argument("--name", help="shape name (default ellipseN_arX)")
    out_opts(sp)

    sp = sub.add_parser("info", help="validate a shape file and print each shape's properties")
    sp.add_argument("file")
    return p


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "info":
            shapes = read_shape_file(args.file)
            print(_describe(shapes))
            return 0
        if args.command == "paper":
            new = paper_shapes()
        elif args.command == "regular":
            new = [regular_polygon(args.n, args.area, args.sphero_radius, args.name,
                                   rotation=args.rotation)]
        elif args.command == "disk":
            r = args.radius if args.radius is not None else math.sqrt(args.area / math.pi)
            new = [disk(r, args.name)]
        elif args.command == "ellipse":
            new = [ellipse_polygon(args.aspect_ratio, args.area, args.vertices,
                                   args.sphero_radius, args.name)]
        else:  # pragma: no cover
            raise AssertionError(args.command)
        shapes = []
        if args.append and os.path.exists(args.output):
            shapes = read_shape_file(args.output)
        shapes += new
        write_shape_file(args.output, shapes)
        if not args.quiet:
            print(f"wrote {len(shapes)} shape(s) to {args.output}")
            print(_describe(shapes))
        return 0
    except ShapeError as exc:
        print(f"python -m pybsem.shapes: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
