"""Density scaling of small fragments (``--density-scaling``, docs/breakage.md 6c).

The time step of a crushing run follows the shortest rotational time scale of its bodies,
``T = sqrt(m/kn) rho_g/r_b = sqrt(I/kn)/r_b`` (packing.rotational_time_scale). Each
generation of fragments shortens it (half an octagon: x0.55), so a low comminution limit
makes every later level dearer. With density scaling a fragment whose ``T`` would fall below
``MARGIN T0``, ``T0`` the shortest of the packing before any split, gets mass and moment of
inertia multiplied by one factor

    s = max(1, (MARGIN T0 / T)^2)    so that sqrt(s I / kn) / r_b >= MARGIN T0 > T0,

and the time step stays the input's. MARGIN = 2: with the fragments exactly at ``T0``,
fragments wedged among several neighbours (up to 12 contacts, against 4-6 of a grain at
``T0``) kept spinning on the 196-grain 1D compression at 1 MPa (|omega| 1.7 rad/s, |sum tau|
279 N m after 1e5 steps) and the level never became quasi-static; with 2 T0 the programme
ran through (docs/breakage.md 6c). The factor changes the dynamics only: the contact
forces of a quasi-static state (the criteria of fix bsem/quasistatic) do not depend on the
masses, and the inputs it is meant for have no gravity. Everything physical is kept in the
true masses ``m = rmass / s``: the fragments' masses (exact, breakage.md 4), the void
ratio, the gradings, the mass balance and the rigid-body motion of a split (eq. 8, linear
and angular momentum conserved in the true masses).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["DensityScaling"]

MARGIN = 2.0      # the scaled fragments' time scale, in units of the packing's first


class DensityScaling:
    """Per-particle factors ``s >= 1`` (id -> s; absent: 1). ``t_floor``: the rotational
    time scale fragments are kept at (MARGIN times the packing's first); None: no scaling
    (every factor 1)."""

    def __init__(self, t_floor: float | None = None, factors: dict | None = None):
        if t_floor is not None and not t_floor > 0:
            raise ValueError(f"the time scale of density scaling must be > 0, got {t_floor!r}")
        self.t_floor = t_floor
        self.factors = dict(factors or {})

    def factor(self, pid) -> float:
        return self.factors.get(int(pid), 1.0)

    def true_masses(self, dump) -> np.ndarray:
        """The dump's particle masses divided by their factors, in the dump's order."""
        m = np.asarray(dump.particles["mass"], float)
        if not self.factors:
            return m
        return m / np.array([self.factor(i) for i in dump.ids])

    def new_factor(self, inertia, bounding_radius, kn) -> float:
        """s = max(1, (t_floor / T)^2), T = sqrt(I/kn)/r_b of a body with true inertia I
        (t_floor = MARGIN T0: a rounding of s leaves the body far above T0, which sets the
        step)."""
        if self.t_floor is None:
            return 1.0
        t = math.sqrt(inertia / kn) / bounding_radius
        return max(1.0, (self.t_floor / t) ** 2)

    def set(self, pid, s):
        if s == 1.0:
            self.factors.pop(int(pid), None)
        else:
            self.factors[int(pid)] = float(s)

    def as_dict(self) -> dict:
        return {"t_floor": self.t_floor, "factors": {str(k): v for k, v in self.factors.items()}}

    @classmethod
    def from_dict(cls, doc) -> "DensityScaling":
        return cls(doc["t_floor"], {int(k): v for k, v in doc["factors"].items()})
