"""The shape file (``docs/shape-format.md``, version 1): parser, reader and writer."""

from __future__ import annotations

import numpy as np

from ._files import atomic_write_text
from ._textformat import TextFormatError, TextSource, read_text
from .shape_template import NAME_RE, Shape, ShapeError, make_shape

__all__ = ["ShapeFileError", "parse_shape_text", "read_shape_file", "format_shape_file",
           "write_shape_file"]


class ShapeFileError(TextFormatError, ShapeError):
    """An error in a shape file; the message names the file, the line and the value."""

    unnamed = "<shape file>"


class _Entry:
    """A shape being read: its ``shape NAME`` line, sphero-radius and vertex lines."""

    def __init__(self, name, line):
        self.name, self.line = name, line
        self.radius = None
        self.nvert = None
        self.vert_line = None
        self.vertices = []

    def wants_vertices(self):
        return self.nvert is not None and len(self.vertices) < self.nvert


class _ShapeFileParser(TextSource):
    """The shape file's grammar (``docs/shape-format.md``), one keyword per method."""

    def __init__(self, path):
        super().__init__(path, ShapeFileError)
        self.shapes: list[Shape] = []
        self.seen: dict[str, int] = {}
        self.cur = None

    def version(self, no, toks):
        if toks[0] != "version":
            raise self.err(no, f"the first line must be 'version 1', got {' '.join(toks)!r}",
                           toks[0])
        if len(toks) != 2:
            raise self.err(no, f"expected 'version 1', got {' '.join(toks)!r}")
        version = self.integer(no, toks[1], "version")
        if version != 1:
            raise self.err(no, f"unsupported shape file version {version}", toks[1])

    def finish(self, end_line):
        cur = self.cur
        if cur is None:
            return
        if cur.radius is None:
            raise self.err(cur.line, f"shape {cur.name!r}: no 'sphero_radius' line")
        if cur.nvert is None:
            raise self.err(cur.line, f"shape {cur.name!r}: no 'vertices' line")
        if len(cur.vertices) != cur.nvert:
            raise self.err(end_line, f"shape {cur.name!r}: 'vertices {cur.nvert}' (line "
                           f"{cur.vert_line}) but {len(cur.vertices)} vertex lines follow",
                           str(cur.nvert))
        try:
            shp = make_shape(cur.name, np.array(cur.vertices, float).reshape(-1, 2),
                             cur.radius)
        except ShapeError as exc:
            raise self.err(cur.line, f"shape {cur.name!r}: {exc}", cur.name) from None
        self.shapes.append(shp)

    def vertex(self, no, toks):
        cur, key = self.cur, toks[0]
        if key in ("shape", "sphero_radius", "vertices", "version"):
            raise self.err(no, f"shape {cur.name!r}: 'vertices {cur.nvert}' (line "
                           f"{cur.vert_line}) but only {len(cur.vertices)} vertex lines "
                           f"before {key!r}", str(cur.nvert))
        if len(toks) != 2:
            raise self.err(no, f"a vertex line must be 'x y', got {' '.join(toks)!r}",
                           " ".join(toks))
        cur.vertices.append((self.number(no, toks[0], "vertex x"),
                             self.number(no, toks[1], "vertex y")))

    def shape(self, no, toks):
        self.finish(no)
        if len(toks) != 2:
            raise self.err(no, f"expected 'shape NAME', got {' '.join(toks)!r}")
        name = toks[1]
        if not NAME_RE.match(name):
            raise self.err(no, f"invalid shape name {name!r} (allowed: [A-Za-z0-9_-]+)", name)
        if name in self.seen:
            raise self.err(no, f"duplicate shape name {name!r} (first at line "
                           f"{self.seen[name]})", name)
        self.seen[name] = no
        self.cur = _Entry(name, no)

    def sphero_radius(self, no, toks):
        cur, key = self.cur, toks[0]
        if cur is None:
            raise self.err(no, "'sphero_radius' before any 'shape NAME'", key)
        if cur.radius is not None:
            raise self.err(no, f"shape {cur.name!r}: second 'sphero_radius'")
        if cur.nvert is not None:
            raise self.err(no, f"shape {cur.name!r}: 'sphero_radius' must come before "
                           "'vertices'", key)
        if len(toks) != 2:
            raise self.err(no, f"expected 'sphero_radius A', got {' '.join(toks)!r}")
        r = self.number(no, toks[1], "sphero_radius")
        if not r > 0.0:
            raise self.err(no, f"shape {cur.name!r}: sphero_radius must be > 0, got "
                           f"{toks[1]}", toks[1])
        cur.radius = r

    def vertices(self, no, toks):
        cur, key = self.cur, toks[0]
        if cur is None:
            raise self.err(no, "'vertices' before any 'shape NAME'", key)
        if cur.radius is None:
            raise self.err(no, f"shape {cur.name!r}: 'vertices' before 'sphero_radius'", key)
        if cur.nvert is not None:
            raise self.err(no, f"shape {cur.name!r}: second 'vertices' line")
        if len(toks) != 2:
            raise self.err(no, f"expected 'vertices N', got {' '.join(toks)!r}")
        nv = self.integer(no, toks[1], "vertex count")
        if nv < 1:
            raise self.err(no, f"shape {cur.name!r}: vertex count must be >= 1, got {nv}",
                           toks[1])
        cur.nvert = nv
        cur.vert_line = no

    def unknown(self, no, toks):
        cur, key = self.cur, toks[0]
        if key == "version":
            raise self.err(no, "'version' may appear only once, on the first line", key)
        if cur is not None and cur.nvert is not None and len(toks) == 2:
            try:
                float(toks[0]), float(toks[1])
                looks_like_vertex = True
            except ValueError:
                looks_like_vertex = False
            if looks_like_vertex:
                raise self.err(no, f"shape {cur.name!r}: more vertex lines than 'vertices "
                               f"{cur.nvert}' (line {cur.vert_line})", " ".join(toks))
        raise self.err(no, f"unknown keyword {key!r}", key)

    def parse(self, text):
        lines = []
        for no, raw in enumerate(text.splitlines(), start=1):
            s = raw.split("#", 1)[0].strip()
            if s:
                lines.append((no, s.split()))
        if not lines:
            raise self.err(None, "empty shape file: 'version 1' missing")
        self.version(*lines[0])
        keywords = {"shape": self.shape, "sphero_radius": self.sphero_radius,
                    "vertices": self.vertices}
        for no, toks in lines[1:]:
            if self.cur is not None and self.cur.wants_vertices():
                self.vertex(no, toks)
            else:
                keywords.get(toks[0], self.unknown)(no, toks)
        self.finish(lines[-1][0])
        if not self.shapes:
            raise self.err(lines[-1][0], "no shapes in the file")
        return self.shapes


def parse_shape_text(text: str, path=None) -> list[Shape]:
    """Parse the text of a shape file (see :func:`read_shape_file`)."""
    return _ShapeFileParser(path).parse(text)


def read_shape_file(path) -> list[Shape]:
    """Read a shape file (docs/shape-format.md, version 1).

    Returns the shapes in file order (index i in the file is ``shapes[i - 1]``), each with
    its vertices shifted so that the spheropolygon centroid is the origin. Raises
    :class:`ShapeFileError` naming the file, the line and the offending value.
    """
    return parse_shape_text(read_text(path, ShapeFileError), path)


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
