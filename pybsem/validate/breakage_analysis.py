"""Numbers of the breakage validation (docs/breakage-validation.md): the yield stress and
normal compression line of a compression curve, the fractal dimension of a grading, the
Weibull statistics of single-particle tests. numpy/scipy only; no LAMMPS.

Public API::

    bilinear_fit(x, y) -> Bilinear          # two straight parts, continuous at the break
    yield_stress(stress, void_ratio) -> Bilinear   # the fit in (ln sigma, ln e)
    straight_line(x, y) -> (slope, r2, largest |residual|)   # how straight the NCL is
    fractal_dimension(d, at, weights=None, method="number"|"mass") -> (D_f, r2)
    survival_statistics(stresses, n_tested) -> dict  # m (MLE, regression), sigma_37
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from ..breakage.weibull import fit_modulus

__all__ = ["Bilinear", "bilinear_fit", "yield_stress", "straight_line", "fractal_dimension",
           "survival_statistics", "mcdowell_slope"]


@dataclass(frozen=True)
class Bilinear:
    """y = c + k1 (x - b) for x < b, c + k2 (x - b) for x >= b: break ``b``, value ``c``
    there, slopes ``k1`` and ``k2``, residual sum of squares ``sse``; for a compression
    curve (x = ln sigma, y = ln e) ``stress = exp(b)`` is the yield stress and ``k2`` the
    slope of the normal compression line."""

    b: float
    c: float
    k1: float
    k2: float
    sse: float
    n_after: int          # data points at x >= b

    @property
    def stress(self) -> float:
        return math.exp(self.b)

    @property
    def void_ratio(self) -> float:
        return math.exp(self.c)


def _fit_at(x, y, b):
    a = np.stack([np.ones_like(x), np.minimum(x - b, 0.0), np.maximum(x - b, 0.0)], axis=1)
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    r = y - a @ coef
    return coef, float(r @ r)


def bilinear_fit(x, y) -> Bilinear:
    """Least-squares fit of two straight lines that meet at the break ``b`` (the
    intersection of the two straight parts), b searched over the whole interior: in every
    interval between data points (at least two points on each side) the residual is a
    smooth function of b, minimised by a bounded Brent search; the best interval wins.
    For data on two such lines b is found to ~1e-8 relative (the residual is flat, ~(b - b*)^2)."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    if x.shape != y.shape or x.ndim != 1 or x.size < 4:
        raise ValueError(f"bilinear_fit needs >= 4 points (x, y of one length), got {x.shape}, {y.shape}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("bilinear_fit: non-finite data")
    order = np.argsort(x, kind="stable")
    x, y = x[order], y[order]
    if np.any(np.diff(x) <= 0):
        raise ValueError("bilinear_fit: the x values must be distinct")
    best = None
    for i in range(1, x.size - 2):          # b in [x_i, x_{i+1}]: >= 2 points either side
        res = minimize_scalar(lambda b: _fit_at(x, y, b)[1], bounds=(x[i], x[i + 1]),
                              method="bounded", options={"xatol": 1e-12 * (1 + abs(x[i]))})
        for b in (res.x, x[i], x[i + 1]):
            sse = _fit_at(x, y, b)[1]
            if best is None or sse < best[1]:
                best = (b, sse)
    b, _ = best
    (c, k1, k2), sse = _fit_at(x, y, b)
    return Bilinear(float(b), float(c), float(k1), float(k2), sse, int(np.sum(x >= b)))


def yield_stress(stress, void_ratio) -> Bilinear:
    """The bilinear fit of ln e against ln sigma (levels with sigma > 0, e > 0): the yield
    stress is where the two straight parts meet, the second slope that of the normal
    compression line (d ln e / d ln sigma)."""
    s = np.asarray(stress, float)
    e = np.asarray(void_ratio, float)
    if np.any(s <= 0) or np.any(e <= 0):
        raise ValueError("yield_stress: stresses and void ratios must be > 0")
    return bilinear_fit(np.log(s), np.log(e))


def straight_line(x, y):
    """Least-squares line y = c + k x through >= 3 points: (k, r^2, max |y - c - k x|).
    Through the normal compression line's levels (x = ln sigma, y = ln e) it says how
    straight the line is: the largest residual is a relative deviation of e."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    if x.shape != y.shape or x.ndim != 1 or x.size < 3 or np.ptp(x) == 0.0:
        raise ValueError(f"straight_line needs >= 3 points with distinct x, got {x.size}")
    k, c = np.polyfit(x, y, 1)
    r = y - (c + k * x)
    ss = float(((y - y.mean()) ** 2).sum())
    return float(k), (1.0 - float(r @ r) / ss if ss > 0 else 1.0), float(np.max(np.abs(r)))


def mcdowell_slope(fractal_dim: float, m: float) -> float:
    """The normal compression line's slope d ln e / d ln sigma of McDowell's argument in
    2D: the smallest grains carry the load, sigma ~ their strength ~ d_min^(-2/m) (area
    scaling), and a fractal grading of dimension D_f leaves e ~ d_min^(2 - D_f), so the
    slope is -(2 - D_f) m / 2 (3D: -(3 - D_f) m / 3, -1/(2b) with b = 3/m at D_f = 2.5)."""
    return -(2.0 - fractal_dim) * m / 2.0


def fractal_dimension(diameters, at, weights=None, method: str = "number"):
    """Fractal dimension ``D_f`` of a grading and the r^2 of its log-log line.

    ``method="number"``: the count ``N(d >= D)`` at the sizes ``at`` is fitted to
    ``N ~ D^(-D_f)``; ``weights`` (optional) are multiplicities of the rows.
    ``method="mass"``: the mass fraction passing ``M(d < D)/M`` (``weights`` the masses;
    default the areas, ``d^2``) is fitted to ``(D/d_max)^(2 - D_f)`` (2D: mass ~ d^2).
    """
    d = np.asarray(diameters, float)
    at = np.asarray(at, float)
    if at.size < 2 or np.any(at <= 0):
        raise ValueError("fractal_dimension: need >= 2 sizes > 0 to fit at")
    if method == "number":
        w = np.ones_like(d) if weights is None else np.asarray(weights, float)
        y = np.array([w[d >= D].sum() for D in at])
    elif method == "mass":
        w = d * d if weights is None else np.asarray(weights, float)
        y = np.array([w[d < D].sum() for D in at]) / w.sum()
    else:
        raise ValueError(f"fractal_dimension: method must be 'number' or 'mass', got {method!r}")
    if np.any(y <= 0):
        raise ValueError("fractal_dimension: a size to fit at has no particle on its side")
    lx, ly = np.log(at), np.log(y)
    if np.ptp(ly) == 0.0:
        raise ValueError("fractal_dimension: the grading does not change over the sizes fitted")
    k, c = np.polyfit(lx, ly, 1)
    r = ly - (k * lx + c)
    r2 = 1.0 - float(r @ r) / float(((ly - ly.mean()) ** 2).sum())
    return (float(-k) if method == "number" else float(2.0 - k)), r2


def survival_statistics(stresses, n_tested: int) -> dict:
    """Weibull statistics of single-particle tests of one size: ``stresses`` the breaking
    stresses of the broken particles, ``n_tested`` how many were tested. m by the maximum
    likelihood (breakage.md eq. 3) and by the regression of ln(-ln P) on ln sigma;
    ``sigma_37`` the stress at 37 % survival (the 63 % quantile of all tested: unbroken
    ones count as stronger than every breaking stress)."""
    s = np.sort(np.asarray(stresses, float))
    if s.size < 3:
        raise ValueError(f"survival_statistics needs >= 3 broken particles, got {s.size}")
    m_mle, sig_e = fit_modulus(s, "mle")
    m_reg, _ = fit_modulus(s, "regression")
    q = 1.0 - math.exp(-1.0)                 # 63 % broken
    k = q * n_tested
    if k > s.size:
        raise ValueError("survival_statistics: fewer than 63 % of the tested broke")
    sigma_37 = float(np.interp(k, np.arange(1, s.size + 1) - 0.5, s))
    return {"tested": int(n_tested), "broken": int(s.size), "m_mle": m_mle, "m_regression": m_reg,
            "sigma_e": sig_e, "sigma_37": sigma_37}
