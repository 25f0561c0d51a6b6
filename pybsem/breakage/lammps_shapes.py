"""LAMMPS commands that grow the shape library of ``fix bsem/shape`` at run time
(docs/commands/fix_bsem_shape.md, ``fix_modify ID add_shape``).

Public API::

    add_shape_command(fix_id, shape, density=None) -> str
"""

from __future__ import annotations

from ..shapes import Shape


def add_shape_command(fix_id: str, shape: Shape, density: float | None = None) -> str:
    """``fix_modify FIX_ID add_shape NAME sphero_radius A [density RHO] vertices N x1 y1 ...``.

    Full precision (%.17g): the template LAMMPS stores has the vertices of ``shape`` (already
    centred by :class:`pybsem.shapes.Shape` users such as the splitter, re-centred by the
    plugin to rounding). ``density`` (kg/m^3): the shape's own density (a fragment's,
    docs/breakage.md 4); None: the fix's.
    """
    if shape.n_vertices == 2:
        raise ValueError(f"shape {shape.name!r}: two-vertex shapes are not added at run time")
    words = [f"fix_modify {fix_id} add_shape {shape.name}",
             f"sphero_radius {shape.sphero_radius:.17g}"]
    if density is not None:
        if not float(density) > 0.0:
            raise ValueError(f"density must be > 0, got {density!r}")
        words.append(f"density {float(density):.17g}")
    words.append(f"vertices {shape.n_vertices}")
    words += [f"{x:.17g} {y:.17g}" for x, y in shape.vertices]
    return " ".join(words)
