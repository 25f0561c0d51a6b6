"""Stress right up to the boundary with the point and hertz load models.

Points on the boundary, or between a vertex arc and its chords (inside the true particle,
outside the polygonal BEM boundary), are evaluated 1e-6 element lengths inside their
closest boundary point; the graded near-singular quadrature of pybsem.bem.kernels and the
translation correction of the S integrals keep every depth as accurate as deep points.
Oracles: the patch test (a constant stress) and the diametral point loads on a disk.
"""

import math
import warnings

import numpy as np
import pytest

import pybsem
from pybsem.bem.solver import OutsideWarning

SIG0 = np.array([2e6, -1e6, 7e5])


def octagon():
    ang = np.arange(8) * np.pi / 4 + np.pi / 8
    return pybsem.Spheropolygon(0.0195 * np.c_[np.cos(ang), np.sin(ang)], 1e-3)


def _patch_traction(b):
    S = np.array([[SIG0[0], SIG0[2]], [SIG0[2], SIG0[1]]])
    return b.normals @ S


@pytest.mark.parametrize("shape", [octagon(), pybsem.Disk(0.02, 120)],
                         ids=["octagon", "disk"])
def test_patch_test_on_and_near_the_boundary(shape):
    s = pybsem.StressSolver(shape, load_model="point")
    b = s.boundary
    rng = np.random.default_rng(0)
    j = rng.integers(b.n_elements, size=200)
    x = np.r_[0.0, 0.5, rng.uniform(size=198)]
    foot = b.starts[j] + (x * b.lengths[j])[:, None] * b.tangents[j]
    for d in (0.0, 1e-6, 1e-4, 1e-2, 0.3):
        p = foot - d * s.element_length * b.normals[j]
        sig = s.stress(p, traction=_patch_traction(b), outside="raise")
        assert np.abs(sig - SIG0).max() < 1e-8 * np.abs(SIG0).max()


def test_points_between_an_arc_and_its_chords_are_evaluated():
    oc = octagon()
    s = pybsem.StressSolver(oc, load_model="point")
    v = oc.vertices[1]
    n0, n1 = oc.edge_normals[0], oc.edge_normals[1]
    a0, a1 = math.atan2(n0[1], n0[0]), math.atan2(n1[1], n1[0])
    phi = np.linspace(a0, a1, 41)[1:-1]
    on_arc = v + oc.sphero_radius * np.c_[np.cos(phi), np.sin(phi)]
    assert not s.boundary.contains(on_arc).all()          # some lie outside the chords
    assert s.inside(on_arc).all()
    sig = s.stress(on_arc, traction=_patch_traction(s.boundary), outside="raise")
    assert np.abs(sig - SIG0).max() < 1e-8 * np.abs(SIG0).max()
    # outside the true particle: NaN, as before
    out = v + 1.01 * oc.sphero_radius * np.c_[np.cos(phi), np.sin(phi)]
    assert not s.inside(out).any()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OutsideWarning)
        assert np.isnan(s.stress(out, traction=_patch_traction(s.boundary))).all()
    # the paper's model keeps its strict boundary: its own nodes are outside
    paper = pybsem.StressSolver(oc, load_model="paper")
    assert not paper.inside(paper.boundary.nodes).any()
    assert s.inside(s.boundary.nodes).all()


def test_disk_boundary_stress_equals_the_closed_form():
    R, P, n = 0.02, 1e4, 200
    s = pybsem.StressSolver(pybsem.Disk(R, n, rotation=np.pi / 2), load_model="point")
    th = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    gap = np.minimum(np.abs(np.angle(np.exp(1j * (th - np.pi / 2)))),
                     np.abs(np.angle(np.exp(1j * (th + np.pi / 2))))) * R
    th = th[gap > 2e-3]
    e_r = np.c_[np.cos(th), np.sin(th)]
    scale = P / (np.pi * R)
    for depth in (0.0, 1e-5, 5e-4, 2e-3):
        p = (R - depth) * e_r
        sig = s.stress(p, forces=[[0, -P], [0, P]], at=[[0, R], [0, -R]], roles="disk",
                       outside="raise")
        # the closed form where the stress is evaluated (on the polygon for depth 0)
        x, y = s.evaluation_points(p).T
        r1 = x ** 2 + (R - y) ** 2
        r2 = x ** 2 + (R + y) ** 2
        ex = np.c_[-(2 * P / np.pi) * (x ** 2 * (R - y) / r1 ** 2 + x ** 2 * (R + y) / r2 ** 2
                                       - 1 / (2 * R)),
                   -(2 * P / np.pi) * ((R - y) ** 3 / r1 ** 2 + (R + y) ** 3 / r2 ** 2
                                       - 1 / (2 * R)),
                   (2 * P / np.pi) * (x * (R - y) ** 2 / r1 ** 2 - x * (R + y) ** 2 / r2 ** 2)]
        assert np.abs(sig - ex).max() < 2e-3 * scale, depth
        if depth == 0.0:
            # traction-free: sigma . e_r = 0 on the boundary away from the loads
            tr = np.c_[sig[:, 0] * e_r[:, 0] + sig[:, 2] * e_r[:, 1],
                       sig[:, 2] * e_r[:, 0] + sig[:, 1] * e_r[:, 1]]
            assert np.abs(tr).max() < 2e-3 * scale
