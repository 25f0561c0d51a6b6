"""The point-force model next to an active vertex contact, against the P4 FEM reference.

The boundary and the first millimetres below it, 1-2 mm along the boundary from a contact
on a rounded vertex (the active_corner case of ``pybsem.validate.contact_cases``): there
the remainder traction varies on the scale of the vertex arc along the next edge. Before
the remainder had a linear part per element (and the graded edge elements scaled with the
element length) the boundary error there was 8-12 % of S at every element length.
The full study is ``python -m pybsem.validate contacts``.
"""

import warnings

import numpy as np
import pytest

import pybsem


def _needs_fem():
    pytest.importorskip("skfem", reason="the FEM reference needs scikit-fem (the fem extra)")
    pytest.importorskip("triangle", reason="the FEM reference meshes with triangle (fem extra)")


def test_stress_next_to_an_active_vertex_contact_converges():
    _needs_fem()
    from pybsem.validate import contact_cases as cc, contacts
    from pybsem.validate.fem_contacts import ContactFEM

    case = cc.make_case("active_corner")
    o = case.outline
    s0 = o.project(case.points[:1])[0]
    st = np.mod(s0 + np.array([-2e-3, -1.5e-3, -1e-3, 1e-3, 1.5e-3, 2e-3]), o.length)
    X, N, _ = o.frame(st)
    depths = (cc.BOUNDARY_DEPTH, 5e-4, 1e-3)
    pts = np.concatenate([X + d * N for d in depths])
    grid, band, _ = cc.sample_points(case, spacing=4e-3, n_stations=24)
    deep = grid[band == "deep"]                     # for S, the peak deep stress
    # P4, h = 3 mm graded 0.3 to the loads: within 7e-4 of S of the converged reference
    # at these stations (1.4e-3 at one 1 mm point), measured against h = 1.4 mm
    fem = ContactFEM(o, contacts.fem_patches(case, "point"), h=3e-3, grading=0.3)
    ref = fem.run(np.concatenate([pts, deep]))
    k = len(deep)
    S = contacts.normaliser(ref[-k:], np.full(k, "deep"))
    err = {}
    for h in (1e-3, 5e-4):
        solver = pybsem.StressSolver(case.shape, element_length=h)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            bem = solver.stress(pts, forces=case.forces, at=case.points, roles=case.roles)
        e = np.abs(bem - ref[:-k]).max(axis=1) / S
        err[h] = (e[:6].max(), e[6:].max())        # on the boundary, 0.5-1 mm below it
    # measured: boundary 1.6e-2 / 5.6e-3 (1.5e-2 / 5.1e-3 before the forces were put on
    # the true arcs, 5fb1edd; 0.10 / 0.08 before the linear remainder modes); below it
    # 1.6e-3 / 1.5e-3, the coarse reference's own error there
    assert err[1e-3][0] < 2.5e-2
    assert err[5e-4][0] < 0.5 * err[1e-3][0]
    assert err[5e-4][0] < 1e-2
    assert err[1e-3][1] < 3e-3
    assert err[5e-4][1] < 3e-3
