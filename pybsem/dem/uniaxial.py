"""The paper's uniaxial test (section 4): layers of equal-area particles in a box of three
rigid walls (left, right, bottom) with a force-driven bar on top, no gravity."""

from __future__ import annotations

import math

import numpy as np

from .scene import Scene

__all__ = ["uniaxial_scene"]


def uniaxial_scene(shape, n_per_layer=8, layers=3, seed=0, gap=0.0, bar_force=-2e5,
                   bar_mass=None, bar_damping=None, damp_local=0.7, damp_normal=0.0, **kwargs):
    """A :class:`Scene` for the uniaxial test.

    ``shape``: one :class:`pybsem.shapes.Shape` (or a list: particle k gets
    ``shape[k % len]``). Particles on a square lattice of spacing ``2 r_b (1 + gap)`` (r_b
    the largest bounding radius: the bounding circles touch, so nothing overlaps), the
    lattice filling ``xlo = 0 .. xhi = n_per_layer * spacing`` from ``ylo = 0``, random
    orientations ``theta ~ U(0, 2 pi)`` from ``seed``, ids 1..N row by row from the bottom
    left. The bar starts at ``y = layers * spacing`` (touching the top bounding circles),
    at rest, pushed with ``bar_force`` (paper: -2e5 N).

    Defaults not in the paper (it gives neither the bar's mass nor any damping): the bar's
    mass is one layer's mass; its viscous damping is critical for the bar on the packing's
    stiffness ``k = n_per_layer kn / layers``, ``2 sqrt(k M)``; Cundall local damping
    ``damp_local = 0.7`` on the particles (see docs/reference-dem.md for what reaches the
    quasi-static criteria). Other keywords go to :class:`Scene` (kn, kt, mu, dt, ...).
    """
    shapes = list(shape) if isinstance(shape, (list, tuple)) else [shape]
    n = int(n_per_layer) * int(layers)
    rb = max(s.bounding_radius for s in shapes)
    sp = 2.0 * rb * (1.0 + float(gap))
    k = np.arange(n)
    col, row = k % n_per_layer, k // n_per_layer
    pos = np.column_stack([0.5 * sp + col * sp, 0.5 * sp + row * sp])
    rng = np.random.default_rng(seed)
    theta = rng.uniform(0.0, 2.0 * math.pi, n)
    shape_index = k % len(shapes)
    density = kwargs.get("density", 2500.0)
    thickness = kwargs.get("thickness", 1.0)
    kn = kwargs.get("kn", 6e8)
    masses = np.array([s.area for s in shapes])[shape_index] * density * thickness
    M = float(masses[:n_per_layer].sum()) if bar_mass is None else float(bar_mass)
    if bar_damping is None:
        bar_damping = 2.0 * math.sqrt(n_per_layer * kn / layers * M)
    walls = {"xlo": 0.0, "xhi": n_per_layer * sp, "ylo": 0.0}
    bar = dict(y=layers * sp, mass=M, force=float(bar_force), damping=float(bar_damping),
               velocity=0.0)
    return Scene(shapes, shape_index, pos, theta, walls=walls, bar=bar, damp_local=damp_local,
                 damp_normal=damp_normal, **kwargs)
