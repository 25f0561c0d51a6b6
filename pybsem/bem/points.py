"""Where a :class:`~pybsem.bem.solver.StressSolver` gives a stress, and how far it is
trusted: the masks of a point set (:meth:`PointChecks.inside`, :meth:`PointChecks.trusted`),
cached per point set, and the ``outside=`` policy and the constant scheme's
near-boundary warning of every stress call."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from . import assembly
from .boundary import Disk, _as_points

__all__ = ["AccuracyWarning", "OutsideWarning", "PointChecks"]


class AccuracyWarning(RuntimeWarning):
    """The paper's constant scheme used where it is known to be inaccurate."""


class OutsideWarning(RuntimeWarning):
    """Evaluation points outside the BEM boundary (or on it): NaN rows."""


@dataclass
class _PointInfo:
    inside: np.ndarray
    n_outside: int
    n_untrusted: int


class PointChecks:
    """Point masks and checks of a :class:`~pybsem.bem.solver.StressSolver` (a mixin:
    ``self.boundary``, ``shape``, ``load_model``, ``scheme``, ``element_length``,
    ``cache_size``, ``_pinfo`` and :meth:`evaluation_points` are the solver's)."""

    def inside(self, points):
        """Bool mask: where the stress is defined.

        ``load_model="paper"``: strictly inside the BEM boundary (points within ``1e-10``
        element lengths of it count as outside). ``"point"``, ``"hertz"``: inside the true
        particle or on its boundary; points between a vertex arc and its chords, or on
        the boundary, are evaluated on the BEM boundary (:meth:`evaluation_points`).
        """
        p = _as_points(points)
        strict = self.boundary.contains(p, margin=1e-10 * self.element_length)
        if self.load_model == "paper":
            return strict
        if isinstance(self.shape, Disk):
            body = np.hypot(p[:, 0], p[:, 1]) <= self.shape.radius * (1 + 1e-12)
        else:
            body = self.shape.distance_to_core(p) <= self.shape.sphero_radius * (1 + 1e-12)
        # and the BEM boundary itself (the arcs' inner nodes lie ~a dphi^2/12 outside)
        on = self.boundary.signed_distance(p) <= 1e-10 * self.element_length
        return strict | body | on

    def trusted(self, points):
        """Bool mask: where the stress is trusted.

        ``load_model="paper"`` or ``scheme="constant"``: the paper's rule (section
        2.3.2): inside the core polygon (boundary included) for a spheropolygon, inside
        the radius ``R - l/2`` (``l`` the element length) for a disk. ``"point"`` and
        ``"hertz"`` with a continuous scheme: wherever the stress is defined
        (:meth:`inside`, the whole particle with its boundary; accuracy by depth in
        ``docs/bem.md``, section 10).

        Parameters
        ----------
        points : (m, 2) array_like
            Local frame, m.
        """
        p = _as_points(points)
        if self.load_model != "paper" and self.scheme != "constant":
            return self.inside(p)
        if isinstance(self.shape, Disk):
            return np.hypot(p[:, 0], p[:, 1]) <= self.shape.radius - 0.5 * self.element_length
        return self.shape.in_core(p)

    def _point_info(self, p, key):
        """Cached masks of a point set: inside the BEM boundary, trusted."""
        info = self._pinfo.get(key)
        if info is None:
            inside = self.inside(p)
            untrusted = int(np.count_nonzero(inside & ~self._accurate(p))) \
                if self.scheme == "constant" else 0
            info = _PointInfo(inside, int(inside.size - np.count_nonzero(inside)),
                              untrusted)
            self._pinfo[key] = info
            while len(self._pinfo) > max(self.cache_size, 1):
                self._pinfo.popitem(last=False)
        else:
            self._pinfo.move_to_end(key)
        return info

    def _accurate(self, p, chunk=1024):
        """Where the constant scheme is within its ~1 % accuracy: trusted, and at least
        one element length (of the closest element) from the BEM boundary (the two agree
        at the paper's element length; a coarser element_length= puts core points
        closer than that)."""
        ok = self.trusted(p)
        b = self.boundary
        for s in range(0, p.shape[0], chunk):
            q = p[s:s + chunk]
            e, xi = assembly.closest_boundary_point(b, q)
            foot = b.starts[e] + (xi * b.lengths[e])[:, None] * b.tangents[e]
            ok[s:s + chunk] &= np.hypot(*(q - foot).T) >= (1 - 1e-9) * b.lengths[e]
        return ok

    def _check_points(self, p, key, outside, accuracy=True):
        """outside= policy, and the constant scheme's near-boundary warning."""
        if outside not in ("nan", "raise"):
            raise ValueError(f"outside must be 'nan' or 'raise', got {outside!r}")
        info = self._point_info(p, key)
        m = p.shape[0]
        if info.n_outside:
            i = int(np.argmin(info.inside))
            txt = (f"{info.n_outside} of {m} evaluation points are outside the BEM "
                   f"boundary or on it (the first: point {i} at ({p[i, 0]:.6g}, "
                   f"{p[i, 1]:.6g}) m)")
            if outside == "raise":
                raise ValueError(txt + "; solver.inside(points) is the mask of the valid "
                                 "ones")
            warnings.warn(txt + ": their rows are NaN (outside='raise' makes this an "
                          "error; solver.inside(points) is the mask)", OutsideWarning,
                          stacklevel=3)
        if accuracy and info.n_untrusted:
            warnings.warn(
                f"scheme='constant': {info.n_untrusted} of {m} evaluation points are "
                "outside the trusted core (solver.trusted(points)) or closer than one "
                "element length to the boundary, where the constant scheme's error grows "
                "(patch test: ~1 % at one element length from it, 14 % at 0.5, 90 % at "
                "0.1, ~1000x at 1e-4 element lengths); use scheme='quadratic' (accurate "
                "to the boundary), trusted points only or shorter elements",
                AccuracyWarning, stacklevel=3)
