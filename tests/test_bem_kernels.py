"""BEM kernels and assembly: numba == numpy twins, kernel formulas against independent
derivations, quadrature against adaptive scipy quadrature, singular terms in closed form."""

import math

import numpy as np
import pytest
from scipy import integrate

from pybsem.bem import assembly, kernels
from pybsem.bem.regularise import rigid_modes
from pybsem.bem.boundary import Disk, Spheropolygon

NU, G = 0.23, 3.0e9


def _octagon(r=0.02, a=1e-3, rot=0.1):
    ang = np.arange(8) * np.pi / 4 + rot
    return Spheropolygon(r * np.c_[np.cos(ang), np.sin(ang)], a)


def _probe_points(b, rng):
    """Points at several distances (in element lengths) inside the boundary."""
    k = rng.integers(0, b.n_elements, 12)
    xi = rng.uniform(0, 1, 12)
    d = np.array([3.0, 1.5, 1.0, 0.6, 0.3, 0.1, 3e-2, 1e-2, 1e-3, 2.0, 0.5, 5e-2])
    foot = b.starts[k] + (xi * b.lengths[k])[:, None] * b.tangents[k]
    return foot - (d * b.lengths[k])[:, None] * b.normals[k]


def _rel(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


def test_numba_twin_equals_numpy_twin():
    b = _octagon().boundary(element_length=2.5e-3)
    pts = _probe_points(b, np.random.default_rng(3))
    args = (b.starts, b.tangents, b.normals, b.lengths, NU, G)
    U1, T1, on1 = kernels.boundary_integrals_numba(pts, *args)
    U2, T2, on2 = kernels.boundary_integrals_numpy(pts, *args)
    assert np.array_equal(on1, on2) and not on1.any()
    assert _rel(U1, U2) < 1e-13 and _rel(T1, T2) < 1e-13
    D1, S1, _ = kernels.interior_integrals_numba(pts, *args)
    D2, S2, _ = kernels.interior_integrals_numpy(pts, *args)
    # S ~ 1/r^2 integrated down to 1e-3 element lengths: rounding of cancelling terms
    assert _rel(D1, D2) < 1e-13 and _rel(S1, S2) < 1e-11


@pytest.mark.parametrize("scheme", ["constant", "linear", "quadratic"])
def test_assembly_twins(scheme):
    b = Disk(0.05, 24).boundary()
    s1 = assembly.assemble(b, NU, G, scheme, backend="numba")
    s2 = assembly.assemble(b, NU, G, scheme, backend="numpy")
    assert _rel(s1.A, s2.A) < 1e-12 and _rel(s1.B, s2.B) < 1e-12


def test_traction_kernel_is_the_traction_of_the_displacement_kernel():
    """t*_ij = sigma(u*_i.) . n, by finite differences of u* and Hooke's law."""
    rng = np.random.default_rng(0)
    lam = 2 * G * NU / (1 - 2 * NU)
    h = 1e-6
    for _ in range(5):
        r = rng.normal(size=2)
        n = rng.normal(size=2)
        n /= np.linalg.norm(n)
        grad = np.zeros((2, 2, 2))  # [load i, component j, derivative l]
        for l in range(2):
            dr = np.zeros(2)
            dr[l] = h
            grad[:, :, l] = (kernels.kelvin_u(r + dr, NU, G) - kernels.kelvin_u(r - dr, NU, G)) / (2 * h)
        t = np.zeros((2, 2))
        for i in range(2):
            eps = 0.5 * (grad[i] + grad[i].T)
            sig = lam * np.trace(eps) * np.eye(2) + 2 * G * eps
            t[i] = sig @ n
        assert np.allclose(kernels.kelvin_t(r, n, NU), t, rtol=1e-6, atol=1e-8)


def test_stress_kernels_are_derivatives_of_the_displacement_kernels():
    """D_kij is the stress at p from a unit force at q (derivative of u* w.r.t. p), and
    S_kij the stress at p of the t*-field, both by finite differences and Hooke."""
    rng = np.random.default_rng(1)
    lam = 2 * G * NU / (1 - 2 * NU)
    h = 1e-6
    for _ in range(4):
        q = rng.normal(size=2)
        p = rng.normal(size=2)
        n = rng.normal(size=2)
        n /= np.linalg.norm(n)
        gu = np.zeros((2, 2, 2))   # d u*_kj(p, q) / d p_l : [k, j, l]
        gt = np.zeros((2, 2, 2))   # d t*_kj(p, q) / d p_l
        for l in range(2):
            dp = np.zeros(2)
            dp[l] = h
            gu[:, :, l] = (kernels.kelvin_u(q - (p + dp), NU, G)
                           - kernels.kelvin_u(q - (p - dp), NU, G)) / (2 * h)
            gt[:, :, l] = (kernels.kelvin_t(q - (p + dp), n, NU)
                           - kernels.kelvin_t(q - (p - dp), n, NU)) / (2 * h)
        D = kernels.kernel_D(q - p, NU)
        S = kernels.kernel_S(q - p, n, NU, G)
        for k in range(2):
            # field component i at p, for a unit density of component k at q
            for grad, K in ((gu[:, k, :], D), (gt[:, k, :], S)):
                eps = 0.5 * (grad + grad.T)
                sig = lam * np.trace(eps) * np.eye(2) + 2 * G * eps
                assert np.allclose(K[k], sig, rtol=1e-5, atol=1e-6 * np.abs(K).max())


def test_near_singular_quadrature_against_scipy_quad():
    """One element, points down to 1e-4 element lengths away: S and D integrals."""
    A = np.array([[0.0, 0.0]])
    tau = np.array([[1.0, 0.0]])
    nrm = np.array([[0.0, -1.0]])
    L = np.array([1.0])
    ii = [c[0] for c in kernels.STRESS_COMPONENTS]
    jj = [c[1] for c in kernels.STRESS_COMPONENTS]
    for x0, d in [(0.3, 1e-4), (0.5, 1e-2), (0.9, 0.3), (1.2, 0.05), (-0.1, 1e-3)]:
        p = np.array([[x0, d]])
        Dm, S, on = kernels.interior_integrals(p, A, tau, nrm, L, NU, G)

        def f(s):
            r = np.array([s - x0, -d])
            Sk = kernels.kernel_S(r, nrm[0], NU, G)[:, ii, jj].T       # (c, k)
            Dk = kernels.kernel_D(r, NU)[:, ii, jj].T
            return np.concatenate([Dk.ravel()] + [(Sk * s ** mom).ravel() for mom in range(3)])

        foot = min(max(x0, 0.0), 1.0)
        ref = np.zeros(24)
        for a, b_ in ((0.0, foot), (foot, 1.0)):
            if b_ > a:
                ref += integrate.quad_vec(f, a, b_, epsabs=0, epsrel=1e-14, limit=2000)[0]
        dist = d if 0 <= x0 <= 1 else math.hypot(d, min(abs(x0), abs(x0 - 1)))
        assert np.abs(Dm.ravel() - ref[:6]).max() <= 1e-11
        # default shape functions: the moments 1, xi, xi^2 as three "nodes" of the element
        Sm = S.reshape(3, 3, 2).transpose(1, 0, 2).reshape(3, 6)   # [moment, (c, k)]
        assert np.abs(Sm - ref[6:].reshape(3, 6)).max() <= 1e-11 * G / dist


def test_singular_g_in_closed_form():
    """int_e u* ds with the source at the midpoint / an end: closed form vs quadrature."""
    L = 0.7
    tau = np.array([0.6, 0.8])
    for sp in (0.5 * L, 0.0, L):
        ref = np.zeros((2, 2))
        for a, b_ in ((0.0, sp), (sp, L)):
            if b_ > a:
                ref += integrate.quad_vec(
                    lambda s: kernels.kelvin_u((s - sp) * tau if s != sp else 1e-300 * tau, NU, G),
                    a, b_, epsrel=1e-12)[0]
        assert np.allclose(assembly._g_on_element(L, tau, sp, NU, G), ref, rtol=1e-9)


@pytest.mark.parametrize("scheme", ["linear", "quadratic"])
def test_rigid_modes_are_in_the_null_space(scheme):
    b = _octagon().boundary()
    s = assembly.assemble(b, NU, G, scheme)
    eta = rigid_modes(s.points, orthonormal=False)
    res = np.abs(s.A @ eta).max(axis=0) / np.abs(s.A).max()
    assert res[0] < 1e-13 and res[1] < 1e-13   # translations: by construction
    assert res[2] < 1e-10                       # rotation: to quadrature accuracy


def test_constant_scheme_diagonal_is_one_half():
    b = Disk(0.05, 16).boundary()
    s = assembly.assemble(b, NU, G, "constant")
    for e in range(16):
        assert np.allclose(s.A[2 * e:2 * e + 2, 2 * e:2 * e + 2], 0.5 * np.eye(2))


def test_plane_stress_poisson():
    assert assembly.effective_poisson(0.25, "stress") == pytest.approx(0.2)
    assert assembly.effective_poisson(0.25, "strain") == 0.25
    with pytest.raises(ValueError):
        assembly.effective_poisson(0.25, "membrane")


def test_displacement_operators_of_the_linear_modes():
    """assembly.displacement_operators(linear=True): the u* integrals of the linear traction
    modes beside Gi, Hi (unchanged), the same in both back ends."""
    import pybsem
    from pybsem.bem import assembly

    b = pybsem.StressSolver(pybsem.Disk(0.02, 40)).boundary
    p = np.array([[0.001, 0.002], [0.015, -0.003], [-0.012, 0.01]])
    G0, H0 = assembly.displacement_operators(b, p, 0.2, 2e9)
    G1, H1, U1 = assembly.displacement_operators(b, p, 0.2, 2e9, linear=True)
    assert np.array_equal(G0, G1) and np.array_equal(H0, H1)
    _, _, U1n = assembly.displacement_operators(b, p, 0.2, 2e9, backend="numpy", linear=True)
    assert np.abs(U1 - U1n).max() <= 1e-12 * np.abs(U1).max()
    assert U1.shape == G0.shape and np.abs(U1).max() > 0
