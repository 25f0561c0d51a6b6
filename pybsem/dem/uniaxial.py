"""The paper's uniaxial test (section 4): layers of equal-area particles in a box of three
rigid walls (left, right, bottom) with a force-driven bar on top, no gravity."""

from __future__ import annotations

import math

import numpy as np

from .scene import Scene

__all__ = ["uniaxial_scene"]


def uniaxial_scene(shape, n_per_layer=8, layers=3, seed=0, gap=0.0, bar_force=-2e5,
                   bar_mass=None, bar_damping=None, damp_local=0.7, damp_normal=0.3,
                   arrangement="staggered", **kwargs):
    """A :class:`Scene` for the uniaxial test.

    ``shape``: one :class:`pybsem.shapes.Shape` (or a list: particle k gets
    ``shape[k % len]``). ``n_per_layer`` particles per row, spacing ``s = 2 r_b (1 + gap)``
    (r_b the largest bounding radius: the bounding circles touch, so nothing overlaps),
    from ``ylo = 0``, random orientations ``theta ~ U(0, 2 pi)`` from ``seed``, ids 1..N
    row by row from the bottom left. ``arrangement``:

    - ``"staggered"`` (default): odd rows shifted by s/2, rows sqrt(3)/2 s apart (each
      particle rests on two below, so the bar's load reaches every particle); box
      ``xlo = 0 .. xhi = (n_per_layer + 1/2) s``;
    - ``"square"``: columns, rows s apart, box ``0 .. n_per_layer s`` (columns that come
      out shorter than their neighbours carry nothing: rattlers).

    The bar starts touching the top row's bounding circles, at rest, pushed with
    ``bar_force`` (paper: -2e5 N).

    Defaults not in the paper (it gives neither the bar's mass nor any damping): the bar's
    mass is one layer's mass; its viscous damping is critical for the bar on the packing's
    stiffness ``k = n_per_layer kn / layers``, ``2 sqrt(k M)``; ``damp_local = 0.7``,
    ``damp_normal = 0.3`` (docs/reference-dem.md: what reaches the quasi-static criteria;
    pass ``damp_viscous`` too, or rattlers never stop). Other keywords go to
    :class:`Scene` (kn, kt, mu, dt, damp_viscous, ...).
    """
    shapes = list(shape) if isinstance(shape, (list, tuple)) else [shape]
    n = int(n_per_layer) * int(layers)
    rb = max(s.bounding_radius for s in shapes)
    sp = 2.0 * rb * (1.0 + float(gap))
    k = np.arange(n)
    col, row = k % n_per_layer, k // n_per_layer
    if arrangement == "staggered":
        dy = 0.5 * math.sqrt(3.0) * sp
        pos = np.column_stack([0.5 * sp + col * sp + 0.5 * sp * (row % 2), 0.5 * sp + row * dy])
        width = (n_per_layer + 0.5) * sp
        top = sp + (layers - 1) * dy
    elif arrangement == "square":
        pos = np.column_stack([0.5 * sp + col * sp, 0.5 * sp + row * sp])
        width = n_per_layer * sp
        top = layers * sp
    else:
        raise ValueError(f"arrangement must be 'staggered' or 'square', got {arrangement!r}")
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
    walls = {"xlo": 0.0, "xhi": width, "ylo": 0.0}
    bar = dict(y=top, mass=M, force=float(bar_force), damping=float(bar_damping),
               velocity=0.0)
    return Scene(shapes, shape_index, pos, theta, walls=walls, bar=bar, damp_local=damp_local,
                 damp_normal=damp_normal, **kwargs)


def main(argv=None):
    """``python -m pybsem.dem``: run the uniaxial test to the quasi-static state."""
    import argparse
    import warnings

    from ..shapes import paper_shapes
    from .quasistatic import run_to_quasistatic

    shapes = {s.name: s for s in paper_shapes()}
    ap = argparse.ArgumentParser(prog="python -m pybsem.dem", description=main.__doc__)
    ap.add_argument("--shape", default="octagon", choices=sorted(shapes))
    ap.add_argument("--per-layer", type=int, default=8)
    ap.add_argument("--layers", type=int, default=3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--arrangement", default="staggered", choices=["staggered", "square"])
    ap.add_argument("--damp-local", type=float, default=0.7)
    ap.add_argument("--damp-normal", type=float, default=0.3)
    ap.add_argument("--damp-viscous", type=float, default=50.0)
    ap.add_argument("--rules", default="continuous", choices=["continuous", "v1"])
    ap.add_argument("--max-steps", type=int, default=300_000)
    ap.add_argument("--check-every", type=int, default=1000)
    ap.add_argument("--dump", help="write a contact dump of the final state here")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args(argv)
    warnings.simplefilter("default")
    sc = uniaxial_scene(shapes[a.shape], n_per_layer=a.per_layer, layers=a.layers, seed=a.seed,
                        arrangement=a.arrangement, damp_local=a.damp_local,
                        damp_normal=a.damp_normal, damp_viscous=a.damp_viscous, rules=a.rules)
    r = run_to_quasistatic(sc, max_steps=a.max_steps, check_every=a.check_every,
                           progress=not a.quiet)
    print(f"{a.shape} {a.per_layer}x{a.layers} seed {a.seed}: quasi-static {r.reached} after "
          f"{r.steps} steps ({r.wall_seconds:.1f} s); F/e_f {r.max_F / r.tolerances[0]:.3g}, "
          f"tau/e_tau {r.max_tau / r.tolerances[1]:.3g}, v/e_v {r.max_v / r.tolerances[2]:.3g}, "
          f"w/e_w {r.max_omega / r.tolerances[3]:.3g}")
    if a.dump:
        sc.to_dump(a.dump)
    return 0 if r.reached else 1
