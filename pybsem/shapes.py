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

The shape and its geometry are in :mod:`pybsem.shape_template`, the shape file in
:mod:`pybsem.shape_file`; this module is their public face and the command line
(``python -m pybsem.shapes --help``): it writes shape files (the paper's set, regular
polygons, disks and ellipse-like polygons of a given spheropolygon area) and prints the
properties of the shapes in a file.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import textwrap


from ._files import atomic_write_text  # noqa: F401  (public here since 0.1.0)
from .shape_file import (ShapeFileError, format_shape_file, parse_shape_text,
                         read_shape_file, write_shape_file)
from .shape_template import (CONVEX_TOL, NAME_RE, PAPER_AREA, PAPER_DISK_RADIUS,
                             PAPER_SPHERO_RADIUS, Shape, ShapeError, check_core, disk,
                             ellipse_polygon, make_shape, paper_shapes, regular_polygon,
                             signed_area, spheropolygon_properties)

__all__ = [
    "Shape",
    "ShapeError",
    "ShapeFileError",
    "make_shape",
    "read_shape_file",
    "write_shape_file",
    "format_shape_file",
    "parse_shape_text",
    "regular_polygon",
    "disk",
    "ellipse_polygon",
    "paper_shapes",
    "spheropolygon_properties",
    "check_core",
    "signed_area",
    "NAME_RE",
    "CONVEX_TOL",
    "PAPER_AREA",
    "PAPER_DISK_RADIUS",
    "PAPER_SPHERO_RADIUS",
    "main",
]


# ------------------------------------------------------------------------ command line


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
