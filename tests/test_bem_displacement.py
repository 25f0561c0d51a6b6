"""Displacements of contact-loaded particles with the point and hertz load models.

Oracles: Flamant's stress (its displacement's strains by Hooke's law, central differences)
and McEwen's strip stress (the same for the integrated strip), and the P4 finite element
solution of the same particle under the same loads (``pybsem.validate.fem_contacts``),
both compared after removing the best-fitting rigid-body motion (displacements are
defined up to one).
"""

import warnings

import numpy as np
import pytest

import pybsem
from pybsem.bem import halfplane as hp
from pybsem.bem import halfplane_displacement as hpu

G, NU = 2e9, 0.2
KAPPA, LAM = 3 - 4 * NU, 2 * G * NU / (1 - 2 * NU)


def _hooke(u, p, h=1e-7):
    """Plane-strain stress (m, 3) of the displacement field ``u`` at ``p`` (central
    differences)."""
    dx = (u(p + [h, 0]) - u(p - [h, 0])) / (2 * h)
    dy = (u(p + [0, h]) - u(p - [0, h])) / (2 * h)
    exx, eyy, exy = dx[:, 0], dy[:, 1], 0.5 * (dx[:, 1] + dy[:, 0])
    tr = LAM * (exx + eyy)
    return np.c_[tr + 2 * G * exx, tr + 2 * G * eyy, 2 * G * exy]


def test_half_plane_displacements_have_the_flamant_and_strip_stresses():
    rng = np.random.default_rng(3)
    for _ in range(3):
        a = rng.uniform(0, 2 * np.pi)
        v = np.array([np.cos(a), np.sin(a)])          # inward normal
        t = np.array([-v[1], v[0]])
        o = rng.normal(size=2) * 1e-3 + np.outer([0.0, 5e-4], t)
        f = rng.normal(size=(2, 2)) * 1e4
        p = o[0] + rng.uniform(1e-3, 2e-2, (40, 1)) * v + rng.uniform(-2e-2, 2e-2, (40, 1)) * t
        V = np.tile(v, (2, 1))
        ref = hp.flamant_stress(p, o, f)
        for be in ("numba", "numpy"):
            s = _hooke(lambda q: hpu.flamant_displacement(q, o, f, V, G, KAPPA, 0.02,
                                                          backend=be), p)
            assert np.abs(s - ref).max() < 1e-8 * np.abs(ref).max()
        np.testing.assert_allclose(
            hpu.flamant_displacement(p, o, f, V, G, KAPPA, 0.02, backend="numba"),
            hpu.flamant_displacement(p, o, f, V, G, KAPPA, 0.02, backend="numpy"),
            rtol=1e-12, atol=1e-20)
        w, p0, q0 = 1e-4, 1e8, 3e7                     # a strip, at depths >= 3 w
        q = o[0] + rng.uniform(3e-4, 3e-3, (40, 1)) * v + rng.uniform(-2e-3, 2e-3, (40, 1)) * t
        s = _hooke(lambda x: hpu.strip_displacement(x, o[0], t, v, w, p0, q0, G, KAPPA,
                                                    0.02), q)
        ref = hp.strip_stress(q, o[0], t, v, w, p0, q0)
        assert np.abs(s - ref).max() < 1e-7 * np.abs(ref).max()


def _fem_displacement(fem, pts):
    """The FEM's displacement at points (the mean over the elements containing each)."""
    idx, cells, X = fem.locate(pts)
    val = np.zeros((2, cells.size))
    for k in range(fem.basis.Nbfun):
        phi = fem.basis.elem.gbasis(fem.basis.mapping, X, k, tind=cells)[0]
        val += np.asarray(phi)[:, :, 0] * fem.u[fem.basis.element_dofs[k, cells]]
    m = int(idx.max()) + 1
    cnt = np.bincount(idx, minlength=m)
    return np.c_[np.bincount(idx, val[0], m) / cnt, np.bincount(idx, val[1], m) / cnt]


def _rigid_free(d, pts):
    """``d`` minus its least-squares rigid-body motion (translation and rotation)."""
    A = np.zeros((2 * len(pts), 3))
    A[0::2, 0] = A[1::2, 1] = 1.0
    A[0::2, 2], A[1::2, 2] = -pts[:, 1], pts[:, 0]
    c = np.linalg.lstsq(A, d.reshape(-1), rcond=None)[0]
    return (d.reshape(-1) - A @ c).reshape(-1, 2)


def test_contact_displacement_against_the_fem():
    """An active vertex contact and two passive ones with friction (the active_corner
    case), at points from 0.1 um below the surface (>= 1 mm from a contact along it) to
    the centre. Measured (after the rigid fit): point 6.7e-5 of the displacement scale
    (2.0e-5 >= 5 mm deep; with the point contacts on the true arcs, 5fb1edd: 6.6e-5 and
    2.0e-6 before), hertz 2.5e-5 (6.9e-6 deep); the paper rule 0.28 (1.7e-2 deep)."""
    pytest.importorskip("skfem", reason="the FEM reference needs scikit-fem (the fem extra)")
    pytest.importorskip("triangle", reason="the FEM reference meshes with triangle (fem extra)")
    from pybsem.validate import contact_cases as cc, contacts
    from pybsem.validate.fem_contacts import ContactFEM

    case = cc.make_case("active_corner")
    pts, band, _ = cc.sample_points(case, spacing=4e-3, n_stations=24)
    for model in ("point", "hertz"):
        fem = ContactFEM(case.outline, contacts.fem_patches(case, model), h=3e-3,
                         grading=0.3)
        fem.run(pts[:1])
        ref = _fem_displacement(fem, pts)
        solver = pybsem.StressSolver(case.shape, load_model=model, shear_modulus=G,
                                     poisson=NU)
        kw = dict(R_star=np.array([c.R_star for c in case.contacts]), mu=cc.MU) \
            if model == "hertz" else {}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            u = solver.displacement(pts, forces=case.forces, at=case.points,
                                    roles=case.roles, **kw)
        assert np.all(np.isfinite(u))
        scale = np.abs(_rigid_free(ref, pts)).max()
        err = np.abs(_rigid_free(u - ref, pts)).max(axis=1) / scale
        assert err.max() < 2e-4, (model, err.max())
        assert err[band == "deep"].max() < 5e-5, model
