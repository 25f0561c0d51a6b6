"""The shape template: a convex core polygon dilated by a sphero-radius (``Shape``), its
validity rules and its exact area, centroid and moment of inertia (``docs/contact-model.md``
section 1: core polygon + one rectangle per edge + one circular sector per vertex), and the
generators of shapes of a given *spheropolygon* area (regular polygons, disks, ellipse-like
polygons, the paper's section 4 set)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Shape", "ShapeError", "make_shape", "check_core", "signed_area",
           "spheropolygon_properties", "regular_polygon", "disk", "ellipse_polygon",
           "paper_shapes", "NAME_RE", "CONVEX_TOL", "PAPER_AREA", "PAPER_DISK_RADIUS",
           "PAPER_SPHERO_RADIUS"]

#: valid shape names (shape-format.md)
NAME_RE = re.compile(r"^[A-Za-z0-9_-]+$")

#: convexity tolerance of contact-model.md section 1: cross <= CONVEX_TOL * L^2 is rejected
CONVEX_TOL = 1e-12


class ShapeError(ValueError):
    """An invalid shape (too few vertices, non-positive sphero-radius, bad core)."""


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


# ------------------------------------------------------------------------ generators

#: the paper's section 4: every particle has the area of a disk of radius 2 cm
PAPER_AREA = 4.0 * math.pi * 1e-4
PAPER_DISK_RADIUS = 0.02
PAPER_SPHERO_RADIUS = 1e-3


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
