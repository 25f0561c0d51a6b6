"""Load imbalance: the net force and moment that keep a load from being self-equilibrated.

``v = E t`` (:func:`pybsem.bem.regularise.imbalance_operator`: net force and moment of the
element tractions about the local origin) and the sum of the element force magnitudes
``|t_k| l_k`` give the relative imbalances of :class:`LoadImbalance`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LoadImbalance", "make_imbalance", "traction_imbalance",
           "stacked_imbalances", "contact_imbalance", "contact_imbalances"]


@dataclass
class LoadImbalance:
    """Net force and moment of a load: what keeps it from being self-equilibrated.

    Attributes
    ----------
    force : (2,) ndarray
        Net force of the element tractions, N (``sum t l * thickness``).
    moment : float
        Net moment of the element tractions about the local origin, N m.
    relative_force : float
        ``|force|`` over the sum of the magnitudes of the element forces (0 if unloaded).
    relative_moment : float
        ``|moment|`` over that sum times the boundary's radius (0 if unloaded).
    contact_force, contact_moment : (2,) ndarray and float, or None
        The same for the contact forces at their contact points (when the load came from
        contacts). The two differ in the moment: an element carries its force at its
        midpoint, not at the contact point.
    """
    force: np.ndarray
    moment: float
    relative_force: float
    relative_moment: float
    contact_force: np.ndarray | None = None
    contact_moment: float | None = None

    @property
    def relative(self):
        """The larger of the two relative imbalances."""
        return max(self.relative_force, self.relative_moment)



def make_imbalance(v, mag, size, cf=None, cm=None):
    """:class:`LoadImbalance` of net (force x, force y, moment) ``v`` and force magnitude
    ``mag``; ``size`` is the boundary's radius (m)."""
    F = v[:2].copy()
    rf = float(np.hypot(*F) / mag) if mag > 0 else 0.0
    rm = float(abs(v[2]) / (mag * size)) if mag > 0 else 0.0
    return LoadImbalance(F, float(v[2]), rf, rm, cf, cm)


def traction_imbalance(E, tvec, boundary, thickness):
    """Imbalance of one per-element traction vector ``tvec`` (2N,), Pa."""
    v = E @ tvec * thickness
    mag = float(np.sum(np.hypot(tvec[0::2], tvec[1::2]) * boundary.lengths)) * thickness
    return make_imbalance(v, mag, boundary.size)


def stacked_imbalances(E, T, boundary, thickness):
    """Imbalances of k stacked per-element tractions ``T`` (k, N, 2), Pa: a list."""
    k = T.shape[0]
    v = T.reshape(k, -1) @ E.T * thickness                             # (k, 3)
    mag = (np.hypot(T[..., 0], T[..., 1]) @ boundary.lengths) * thickness
    return [make_imbalance(v[i], float(mag[i]), boundary.size) for i in range(k)]


def contact_imbalance(boundary, loads, f, p):
    """Imbalance of element loads (:class:`pybsem.bem.coupling.ElementLoads`) that came
    from contact forces ``f`` at points ``p`` (k, 2)."""
    m = boundary.midpoints[loads.elements]
    fe = loads.forces
    v = np.array([fe[:, 0].sum(), fe[:, 1].sum(),
                  float(np.sum(m[:, 0] * fe[:, 1] - m[:, 1] * fe[:, 0]))])
    # magnitude: per element, after summing the entries of one element
    t = np.zeros((boundary.n_elements, 2))
    np.add.at(t, loads.elements, fe)
    mag = float(np.sum(np.hypot(t[:, 0], t[:, 1])))
    cf = f.sum(axis=0)
    cm = float(np.sum(p[:, 0] * f[:, 1] - p[:, 1] * f[:, 0]))
    return make_imbalance(v, mag, boundary.size, cf, cm)


def net_load(f, q, group, k):
    """Net force (k, 2) and net moment about the origin (k,) of the forces ``f`` acting at
    ``q``, summed per ``group`` (0..k-1): ``sum F`` and ``sum q x F``."""
    cf = np.zeros((k, 2))
    np.add.at(cf, group, f)
    cm = np.zeros(k)
    np.add.at(cm, group, q[:, 0] * f[:, 1] - q[:, 1] * f[:, 0])
    return cf, cm


def contact_imbalances(boundary, k, pe, el, fe, pid, f, q):
    """Per-particle imbalances of the concatenated element loads of k particles: element
    ``el`` carries ``fe`` for particle ``pe``; contact forces ``f`` at ``q`` belong to
    particle ``pid``."""
    N = boundary.n_elements
    mid = boundary.midpoints[el]
    v = np.zeros((k, 3))
    np.add.at(v, pe, np.column_stack([fe[:, 0], fe[:, 1],
                                      mid[:, 0] * fe[:, 1] - mid[:, 1] * fe[:, 0]]))
    uk, inv = np.unique(pe * N + el, return_inverse=True)
    acc = np.zeros((uk.size, 2))
    np.add.at(acc, inv.reshape(-1), fe)
    mag = np.zeros(k)
    np.add.at(mag, uk // N, np.hypot(acc[:, 0], acc[:, 1]))
    cf, cm = net_load(f, q, pid, k)
    return [make_imbalance(v[i], float(mag[i]), boundary.size, cf[i].copy(), float(cm[i]))
            for i in range(k)]
