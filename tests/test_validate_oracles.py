"""The closed-form oracles against known values and against each other (no BEM code)."""

import math

import numpy as np
import pytest

from pybsem.validate import oracles as o

R = 0.1
ALPHA = math.radians(7.5)
P = 1e6


def test_hondros_centre_known_values():
    sxx, syy = o.hondros_centre(P, ALPHA)
    assert sxx == pytest.approx(2 * P / math.pi * (math.sin(2 * ALPHA) - ALPHA), rel=1e-14)
    assert syy == pytest.approx(-2 * P / math.pi * (math.sin(2 * ALPHA) + ALPHA), rel=1e-14)
    assert sxx > 0 > syy  # tension across the loaded diameter, compression along it
    d = o.hondros_diameter([0.0], P, R, ALPHA)[0]
    assert d[0] == pytest.approx(sxx, rel=1e-14)
    assert d[1] == pytest.approx(syy, rel=1e-14)


def test_hondros_small_arc_tends_to_point_loads():
    """alpha -> 0 with total force P = 2 p R sin(alpha) fixed: Hondros -> the Flamant pair."""
    a = 1e-4
    Pf = 2e5
    p = Pf / (2 * R * math.sin(a))
    y = np.linspace(-0.5 * R, 0.5 * R, 11)
    h = o.hondros_diameter(y, p, R, a)
    f = o.diametral_point_loads(np.column_stack([0 * y, y]), Pf, R)
    assert np.allclose(h, f, rtol=0, atol=1e-6 * Pf / R)


def test_flamant_centre_and_signs():
    Pf = 1.0
    s = o.diametral_point_loads([[0.0, 0.0]], Pf, R)[0]
    assert s[0] == pytest.approx(Pf / (math.pi * R), rel=1e-14)       # tension 2P/(pi D)
    assert s[1] == pytest.approx(-3 * Pf / (math.pi * R), rel=1e-14)  # compression 6P/(pi D)
    assert s[2] == pytest.approx(0.0, abs=1e-14)


def test_flamant_free_boundary_and_balance():
    th = np.linspace(0.1, math.pi / 2 - 0.1, 7)
    th = np.concatenate([th, th + math.pi / 2 + 0.05, -th])
    pts = R * np.column_stack([np.cos(th), np.sin(th)])
    s = o.diametral_point_loads(pts, 1.0, R)
    n = pts / R
    t = np.column_stack([s[:, 0] * n[:, 0] + s[:, 2] * n[:, 1],
                         s[:, 2] * n[:, 0] + s[:, 1] * n[:, 1]])
    assert np.abs(t).max() < 1e-12 / R
    # the horizontal section y = 0 carries the load P (integral of sigma_yy = -P)
    x, w = np.polynomial.legendre.leggauss(200)
    pts0 = np.column_stack([R * x, 0 * x])
    Fy = np.sum(w * R * o.diametral_point_loads(pts0, 1.0, R)[:, 1])
    assert Fy == pytest.approx(-1.0, rel=1e-10)


def test_hondros_field_matches_closed_form_on_diameter():
    y = np.linspace(-0.95 * R, 0.95 * R, 21)
    pts = np.column_stack([0 * y, y])
    assert np.allclose(o.hondros_field(pts, P, R, ALPHA), o.hondros_diameter(y, P, R, ALPHA),
                       rtol=0, atol=1e-9 * P)


def test_hondros_field_section_balance_and_symmetry():
    # the section y = 0 carries the total arc force 2 p R sin(alpha)
    x, w = np.polynomial.legendre.leggauss(200)
    pts0 = np.column_stack([R * x, 0 * x])
    s = o.hondros_field(pts0, P, R, ALPHA)
    assert np.sum(w * R * s[:, 1]) == pytest.approx(-2 * P * R * math.sin(ALPHA), rel=1e-9)
    # symmetric about both axes: sigma_xy odd in x
    q = np.array([[0.03, 0.02], [-0.03, 0.02], [0.03, -0.02]])
    sq = o.hondros_field(q, P, R, ALPHA)
    assert np.allclose(sq[0, :2], sq[1, :2]) and np.allclose(sq[0, :2], sq[2, :2])
    assert sq[0, 2] == pytest.approx(-sq[1, 2]) and sq[0, 2] == pytest.approx(-sq[2, 2])


def test_rotation_of_point_load_pair():
    pts = np.array([[0.01, 0.02], [-0.03, 0.04]])
    # a pair rotated by pi/2 is the x-axis pair: swap roles of x and y
    s = o.rotated_diametral_point_loads(pts, 1.0, R, math.pi / 2)
    swapped = o.diametral_point_loads(pts[:, ::-1], 1.0, R)
    assert np.allclose(s[:, 0], swapped[:, 1]) and np.allclose(s[:, 1], swapped[:, 0])
    assert np.allclose(s[:, 2], swapped[:, 2])


def test_patch_tractions():
    n = np.array([[1.0, 0.0], [0.0, 1.0], [math.sqrt(0.5), math.sqrt(0.5)]])
    t = o.patch_tractions(n, (1.0, 2.0, 3.0))
    assert np.allclose(t[0], [1.0, 3.0]) and np.allclose(t[1], [3.0, 2.0])
    assert np.allclose(t[2], [4 * math.sqrt(0.5), 5 * math.sqrt(0.5)])
    assert np.allclose(o.patch_field(np.zeros((4, 2)), (1, 2, 3)), [[1, 2, 3]] * 4)
