"""Replace a particle by its two fragments in a running LAMMPS (docs/breakage.md 4-6).

The parent's atom becomes the ``minus`` fragment (its id kept), a new atom the ``plus``
fragment. Both get new shape templates (``fix_modify ID add_shape``, density rho A/(A- +
A+)), the parent's orientation, and the rigid-body motion of breakage.md eq. 8. Their
contact-history slots are cleared (the transfer of surviving contacts is not done yet).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..breakage.lammps_shapes import add_shape_command
from ..breakage.splitter import Split, fragment_motion
from ..frames import rotation
from ..lammps_input import num

__all__ = ["ParentState", "FragmentAtoms", "replace_by_fragments"]


@dataclass(frozen=True)
class ParentState:
    """The parent from a contact dump's PARTICLES row: id, x (2,), theta, v (2,), omega,
    mass, inertia."""

    atom_id: int
    x: np.ndarray
    theta: float
    v: np.ndarray
    omega: float
    mass: float
    inertia: float

    @classmethod
    def from_dump(cls, dump, atom_id):
        p = dump.particle(atom_id)
        return cls(int(atom_id), np.array([p["x"], p["y"]], float), float(p["theta"]),
                   np.array([p["vx"], p["vy"]], float), float(p["omega"]), float(p["mass"]),
                   float(p["inertia"]))


@dataclass(frozen=True)
class FragmentAtoms:
    """What was created: atom ids, shape indices, masses, positions (k, 2), velocities
    (k, 2), spins (k,), the fragments' density (kg/m^3)."""

    ids: tuple
    shape_index: tuple
    masses: np.ndarray
    x: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    density: float


def replace_by_fragments(lmp, split: Split, parent: ParentState, density: float,
                         thickness: float, next_shape_index: int, new_id: int,
                         names, fix_id: str = "shapes", history_values: int = 0):
    """Issue the LAMMPS commands that replace ``parent`` by the fragments of ``split``.

    ``density``/``thickness``: the parent's (kg/m^3, m); ``next_shape_index``: the index
    the first added shape gets (the fix's shape count + 1); ``new_id``: the atom id of the
    plus fragment (the largest id + 1: ``create_atoms`` numbers it so); ``names``: two new
    shape names; ``history_values``: columns of ``d2_bsem_history`` to clear (5 x slots).
    Returns :class:`FragmentAtoms`.
    """
    rho_f = density * split.density_factor
    masses = split.masses(parent.mass)
    inertias = split.inertias(parent.mass)
    R = rotation(parent.theta)
    xs = parent.x + np.array([split.minus.centroid, split.plus.centroid]) @ R.T
    vs, oms = fragment_motion(parent.mass, parent.inertia, parent.x, parent.v, parent.omega,
                              masses, xs, inertias)
    k1, k2 = next_shape_index, next_shape_index + 1
    for frag, name in ((split.minus, names[0]), (split.plus, names[1])):
        lmp.command(add_shape_command(fix_id, frag.shape.renamed(name), rho_f))
    lmp.command(f"create_atoms 1 single {num(float(xs[1, 0]))} {num(float(xs[1, 1]))} 0.0 "
                "units box")
    for aid, k, x, v, om in ((parent.atom_id, k1, xs[0], vs[0], oms[0]),
                             (new_id, k2, xs[1], vs[1], oms[1])):
        lmp.command(f"set atom {aid} i_shape {k} d_theta {num(parent.theta)} "
                    f"x {num(float(x[0]))} y {num(float(x[1]))} "
                    f"vx {num(float(v[0]))} vy {num(float(v[1]))} "
                    f"omega 0.0 0.0 {num(float(om))}")
        if history_values:
            lmp.command(f"set atom {aid} " + " ".join(
                f"d2_bsem_history[{c}] 0.0" for c in range(1, history_values + 1)))
    return FragmentAtoms((parent.atom_id, new_id), (k1, k2), masses, xs, vs, oms, rho_f)
