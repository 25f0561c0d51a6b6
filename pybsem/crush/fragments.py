"""Replace a particle by its two fragments in a running LAMMPS (docs/breakage.md 4-6).

The parent's atom becomes the ``minus`` fragment (its id kept), a new atom the ``plus``
fragment, both with the parent's orientation and the rigid-body motion of breakage.md eq.
8. Shape templates come from a :class:`ShapeRegistry`, the Python mirror of fix
bsem/shape's library: a fragment shape equal (same bits) to one added before reuses its
index, else ``fix_modify ID add_shape`` adds it with the fragments' density rho A/(A- + A+).
The fragments' contact-history slots are cleared here; :mod:`pybsem.crush.history`
continues the parent's surviving contacts on them after the splits of a cycle.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..breakage.lammps_shapes import add_shape_command
from ..breakage.splitter import Split, fragment_motion
from ..frames import rotation
from ..lammps_input import num

__all__ = ["ParentState", "FragmentAtoms", "ShapeRegistry", "replace_by_fragments"]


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

    def unscaled(self, s: float) -> "ParentState":
        """The true mass and inertia of a parent whose density was scaled by ``s``
        (pybsem.crush.scaling)."""
        return self if s == 1.0 else dataclasses.replace(self, mass=self.mass / s,
                                                          inertia=self.inertia / s)

    @classmethod
    def from_dump(cls, dump, atom_id):
        p = dump.particle(atom_id)
        return cls(int(atom_id), np.array([p["x"], p["y"]], float), float(p["theta"]),
                   np.array([p["vx"], p["vy"]], float), float(p["omega"]), float(p["mass"]),
                   float(p["inertia"]))


@dataclass(frozen=True)
class FragmentAtoms:
    """What was created: atom ids, shape indices, masses, positions (2, 2), velocities
    (2, 2), spins (2,), the fragments' density (kg/m^3)."""

    ids: tuple
    shape_index: tuple
    masses: np.ndarray
    x: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    density: float


class ShapeRegistry:
    """Shape indices of fix bsem/shape ``fix_id``: the ``count`` templates it holds, and
    the fragment shapes added through :meth:`index` (reused when the same bits recur)."""

    def __init__(self, fix_id: str, count: int):
        self.fix_id = fix_id
        self.count = self.initial = int(count)
        self._added = {}
        self.reused = 0

    def index(self, lmp, shape, density) -> int:
        """The 1-based index of ``shape`` with ``density``, adding it to LAMMPS if new."""
        key = (shape.vertices.tobytes(), shape.sphero_radius, float(density))
        k = self._added.get(key)
        if k is not None:
            self.reused += 1
            return k
        self.count += 1
        lmp.command(add_shape_command(self.fix_id, shape.renamed(f"frag{self.count}"), density))
        self._added[key] = self.count
        return self.count

    def as_dict(self) -> dict:
        """A JSON-able copy (pybsem.crush.checkpoint): the counts and each added shape's
        (flat vertices, sphero-radius, density, index)."""
        return {"fix_id": self.fix_id, "count": self.count, "initial": self.initial,
                "reused": self.reused,
                "added": [[np.frombuffer(k[0]).tolist(), k[1], k[2], v]
                          for k, v in self._added.items()]}

    @classmethod
    def from_dict(cls, doc) -> "ShapeRegistry":
        reg = cls(doc["fix_id"], doc["initial"])
        reg.count, reg.reused = int(doc["count"]), int(doc["reused"])
        reg._added = {(np.array(v, float).tobytes(), a, rho): int(k)
                      for v, a, rho, k in doc["added"]}
        return reg


def replace_by_fragments(lmp, split: Split, parent: ParentState, density: float,
                         registry: ShapeRegistry, new_id: int, history_values: int = 0,
                         scales=(1.0, 1.0)):
    """Issue the LAMMPS commands that replace ``parent`` by the fragments of ``split``.

    ``density``: the parent's (kg/m^3); ``new_id``: the atom id the plus fragment gets
    (the largest id + 1: ``create_atoms`` numbers it so); ``history_values``: columns of
    ``d2_bsem_history`` to clear (5 x history slots); ``scales``: the (minus, plus)
    fragments' density scaling factors (pybsem.crush.scaling: their shape entries get
    ``s rho'``; masses and motion here are the true ones). Returns :class:`FragmentAtoms`.
    """
    rho_f = density * split.density_factor
    masses = split.masses(parent.mass)
    xs = parent.x + np.array([split.minus.centroid, split.plus.centroid]) @ rotation(parent.theta).T
    vs, oms = fragment_motion(parent.mass, parent.inertia, parent.x, parent.v, parent.omega,
                              masses, xs, split.inertias(parent.mass))
    ks = tuple(registry.index(lmp, f.shape, s * rho_f)
               for f, s in zip((split.minus, split.plus), scales))
    lmp.command(f"create_atoms 1 single {num(float(xs[1, 0]))} {num(float(xs[1, 1]))} 0.0 "
                "units box")
    for aid, k, x, v, om in ((parent.atom_id, ks[0], xs[0], vs[0], oms[0]),
                             (new_id, ks[1], xs[1], vs[1], oms[1])):
        lmp.command(f"set atom {aid} i_shape {k} d_theta {num(parent.theta)} "
                    f"x {num(float(x[0]))} y {num(float(x[1]))} "
                    f"vx {num(float(v[0]))} vy {num(float(v[1]))} "
                    f"omega 0.0 0.0 {num(float(om))}")
        if history_values:
            lmp.command(f"set atom {aid} " + " ".join(
                f"d2_bsem_history[{c}] 0.0" for c in range(1, history_values + 1)))
    return FragmentAtoms((parent.atom_id, new_id), ks, masses, xs, vs, oms, rho_f)
