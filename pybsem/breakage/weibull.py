"""Weibull strength with 2D area scaling (docs/breakage.md section 1).

Survival of a particle of area ``A`` under a characteristic stress ``sigma``::

    P_s = exp(-(A / A0) (sigma / sigma0)^m),   A0 = pi d0^2 / 4          (breakage.md 1)

Public API::

    Weibull(m, sigma0, d0)            # .sample(area, rng), .survival(sigma, area),
                                      # .sigma_37(diameter)
    Deterministic(strength)           # the same interface, one strength for all
    fit_modulus(strengths, method="mle") -> (m, sigma_e)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

__all__ = ["Weibull", "Deterministic", "fit_modulus", "plotting_positions"]


def _positive(name, value):
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return v


def _areas(area):
    a = np.asarray(area, dtype=float)
    if not np.all(np.isfinite(a)) or np.any(a <= 0.0):
        bad = a[~(np.isfinite(a) & (a > 0.0))].ravel()[0]
        raise ValueError(f"particle area must be a finite number > 0, got {bad!r}")
    return a


@dataclass(frozen=True)
class Weibull:
    """Weibull strength: modulus ``m``, strength ``sigma0`` (Pa) at reference diameter ``d0`` (m)."""

    m: float
    sigma0: float
    d0: float

    def __post_init__(self):
        object.__setattr__(self, "m", _positive("Weibull modulus m", self.m))
        object.__setattr__(self, "sigma0", _positive("sigma0", self.sigma0))
        object.__setattr__(self, "d0", _positive("reference diameter d0", self.d0))

    @property
    def area0(self) -> float:
        """Reference area A0 = pi d0^2 / 4 (m^2)."""
        return 0.25 * math.pi * self.d0 * self.d0

    def survival(self, sigma, area):
        """P_s = exp(-(A/A0) (sigma/sigma0)^m); sigma <= 0 survives (P_s = 1)."""
        s = np.maximum(np.asarray(sigma, dtype=float), 0.0)
        return np.exp(-(_areas(area) / self.area0) * (s / self.sigma0) ** self.m)

    def sample(self, area, rng):
        """Strengths S = sigma0 (A0/A)^(1/m) (-ln U)^(1/m), U uniform in (0, 1] (eq. 2).

        ``area`` a number or an array; ``rng`` a ``numpy.random.Generator``.
        """
        a = _areas(area)
        u = 1.0 - rng.random(a.shape)          # (0, 1]
        return self.sigma0 * (self.area0 / a) ** (1.0 / self.m) * (-np.log(u)) ** (1.0 / self.m)

    def sigma_37(self, diameter):
        """Stress at 37 % survival (P_s = 1/e) of area-equivalent diameter d: sigma0 (d0/d)^(2/m)."""
        d = np.asarray(diameter, dtype=float)
        return self.sigma0 * (self.d0 / d) ** (2.0 / self.m)


@dataclass(frozen=True)
class Deterministic:
    """One strength ``strength`` (Pa) for every particle and fragment, no size effect."""

    strength: float

    def __post_init__(self):
        object.__setattr__(self, "strength", _positive("strength", self.strength))

    def survival(self, sigma, area):
        _areas(area)
        return np.where(np.asarray(sigma, dtype=float) < self.strength, 1.0, 0.0)

    def sample(self, area, rng=None):
        return np.full(_areas(area).shape, self.strength)


def plotting_positions(n: int) -> np.ndarray:
    """Survival plotting positions P_i = 1 - (i - 1/2)/n of the sorted strengths (i = 1..n)."""
    return 1.0 - (np.arange(1, n + 1) - 0.5) / n


def fit_modulus(strengths, method: str = "mle"):
    """Weibull modulus m and characteristic strength sigma_e of strengths of one area.

    ``mle``: the root of sum S^m ln S / sum S^m - 1/m - mean(ln S) = 0 (breakage.md eq. 3),
    sigma_e = mean(S^m)^(1/m). ``regression``: least squares of ln(-ln P_i) = m ln S_i -
    m ln sigma_e with P_i = :func:`plotting_positions`. Strengths are scaled by their
    geometric mean first (m does not depend on the unit).
    """
    s = np.sort(np.asarray(strengths, dtype=float).ravel())
    if s.size < 3:
        raise ValueError(f"fit_modulus needs at least 3 strengths, got {s.size}")
    if not np.all(np.isfinite(s)) or s[0] <= 0.0:
        raise ValueError("strengths must be finite and > 0")
    if s[-1] == s[0]:
        raise ValueError("all strengths are equal: no Weibull modulus to fit")
    g = math.exp(float(np.mean(np.log(s))))
    x = np.log(s / g)                       # mean(x) = 0
    if method == "mle":
        def h(m):
            w = np.exp(m * (x - x.max()))
            return float(np.sum(w * x) / np.sum(w)) - 1.0 / m
        lo, hi = 1e-3, 1.0
        while h(hi) < 0.0:
            hi *= 2.0
            if hi > 1e6:
                raise ValueError("Weibull modulus above 1e6: strengths nearly equal")
        m = brentq(h, lo, hi, xtol=1e-12, rtol=1e-12)
        sigma_e = g * float(np.mean(np.exp(m * x))) ** (1.0 / m)
    elif method == "regression":
        y = np.log(-np.log(plotting_positions(s.size)))
        m, c = np.polyfit(x, y, 1)
        sigma_e = g * math.exp(-c / m)
    else:
        raise ValueError(f"unknown fit method {method!r} (use 'mle' or 'regression')")
    return float(m), float(sigma_e)
