"""The scikit-fem P2 reference on a coarse mesh against Hondros: a second, independent method."""

import math

import numpy as np
import pytest

pytest.importorskip("skfem", reason="the FEM reference needs the 'fem' extra (scikit-fem)")
pytest.importorskip("triangle", reason="the FEM reference needs the 'fem' extra (triangle)")

from pybsem.validate import oracles  # noqa: E402
from pybsem.validate.fem import BrazilianFEM, _boundary_angles  # noqa: E402

R = 0.1
ALPHA = math.radians(7.5)
P = 1e6


def test_boundary_nodes_at_arc_ends():
    th = _boundary_angles(0.01, R, ALPHA)
    for a in (math.pi / 2 - ALPHA, math.pi / 2, math.pi / 2 + ALPHA,
              3 * math.pi / 2 - ALPHA, 3 * math.pi / 2 + ALPHA):
        assert np.min(np.abs(np.angle(np.exp(1j * (th - a))))) < 1e-12


def test_fem_coarse_mesh_against_hondros():
    f = BrazilianFEM(0.01, solver="splu")
    y = np.linspace(-0.5 * R, 0.5 * R, 11)
    pts = np.column_stack([0 * y, y])
    s, _, _ = f.run(P, pts)
    ex = oracles.hondros_diameter(y, P, R, ALPHA)
    sxx0, syy0 = oracles.hondros_centre(P, ALPHA)
    assert f.ndof > 1000
    assert abs(s[5, 0] - sxx0) / sxx0 < 1e-2        # measured 3.7e-3 at h = 0.01 m
    assert np.abs(s - ex).max() / abs(syy0) < 3e-2
    assert f.reaction < 1e-6 * P * R                  # the load is balanced
    # the load vector's resultant is zero and each arc carries 2 p R sin(alpha)
    fv = f.load_vector(P)
    fy = fv[f.basis.nodal_dofs[1]].sum() + fv[f.basis.facet_dofs[1]].sum()
    assert abs(fy) < 1e-9 * P * R
    top = f.basis.doflocs[1] > 0
    ydofs = np.zeros(f.ndof, bool)
    ydofs[f.basis.nodal_dofs[1]] = True
    ydofs[f.basis.facet_dofs[1]] = True
    assert fv[ydofs & top].sum() == pytest.approx(-2 * P * R * math.sin(ALPHA), rel=1e-6)


def test_fem_stress_scales_out_shear_modulus():
    """G scales K and u inversely: the discrete stress is exactly G-independent (nu is not:
    the discrete FEM stress depends on nu through the discretisation error only)."""
    y = np.array([0.0, 0.03])
    pts = np.column_stack([0 * y, y])
    a, _, _ = BrazilianFEM(0.02, solver="splu").run(P, pts)
    b, _, _ = BrazilianFEM(0.02, solver="splu", shear_modulus=5e10).run(P, pts)
    c, _, _ = BrazilianFEM(0.02, solver="splu", poisson=0.35).run(P, pts)
    assert np.allclose(a, b, rtol=1e-8, atol=1e-8 * P)
    assert np.abs(a - c).max() < 2e-3 * P
