"""BEM matrices and interior operators for the three displacement schemes.

All schemes take the traction as **constant per element** (that is how contact forces
arrive, paper 2.3.1); they differ in how the unknown boundary displacement is represented.

``scheme="constant"`` (the paper, section 2.1.1)
    u constant per element, collocation at element midpoints. Singular diagonal terms in
    closed form: ``H_ll = I / 2`` (the principal value vanishes on a straight element) and
    ``G_ll = L / (8 pi G (1-nu)) [(3-4nu)(1 - ln(L/2)) I + s s]``. First order.

``scheme="linear"``
    u continuous and linear on each element, nodes at the element end points (so at the
    dilated polygon's corners too), collocation at the nodes. Same number of unknowns as
    the constant scheme. Second order.

``scheme="quadratic"`` (the default)
    u continuous and quadratic on each element, nodes at the element end points and
    midpoints (twice the unknowns), collocation at the nodes. About fourth order on the
    Brazilian disk (see ``docs/bem.md``).

Singular terms of the continuous schemes: on its own element the t* integrand is
``k (tau_i n_j - tau_j n_i) / (s - s_p)``, regular against every shape function that
vanishes at the collocation node (integrated in closed form); the diagonal blocks, free
term c_ij included (corners too), come from the rigid translation condition
``sum_k H_jk = 0``. ``int_e u* ds`` with the collocation point on ``e`` is in closed form.

Unknown layout: ``U = [u_x0, u_y0, u_x1, ...]`` over displacement nodes; traction layout
``T = [t_x0, t_y0, ...]`` over elements.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import kernels

__all__ = ["BemSystem", "assemble", "interior_operators", "displacement_operators",
           "displacement_nodes", "SCHEMES", "effective_poisson"]

SCHEMES = ("quadratic", "linear", "constant")

# shape functions per scheme: local node positions xi_a on the element and monomial
# coefficients C[a] with phi_a(xi) = C[a,0] + C[a,1] xi + C[a,2] xi^2, xi = s / L
_SCHEME_SHAPES = {
    "constant": (np.array([0.5]), np.array([[1.0, 0.0, 0.0]])),
    "linear": (np.array([0.0, 1.0]), np.array([[1.0, -1.0, 0.0], [0.0, 1.0, 0.0]])),
    "quadratic": (np.array([0.0, 0.5, 1.0]),
                  np.array([[1.0, -3.0, 2.0], [0.0, 4.0, -4.0], [0.0, -1.0, 2.0]])),
}


def effective_poisson(nu, plane="strain"):
    """Poisson's ratio to put in the plane-strain kernels: ``nu`` or ``nu / (1 + nu)``."""
    if plane == "strain":
        return float(nu)
    if plane == "stress":
        return float(nu) / (1.0 + float(nu))
    raise ValueError(f"plane must be 'strain' or 'stress', got {plane!r}")


def _check_scheme(scheme):
    if scheme not in SCHEMES:
        raise ValueError(f"scheme must be one of {SCHEMES}, got {scheme!r}")


def displacement_nodes(boundary, scheme):
    """Displacement nodes of a scheme and the element-to-node map.

    Returns
    -------
    nodes : (n, 2) ndarray
        Node positions (= collocation points), m. constant: midpoints; linear: element
        start points; quadratic: start point and midpoint of each element, interleaved.
    node_map : (N, n_local) ndarray of int
        Global node of each element's local node (local nodes ordered along the element).
    """
    _check_scheme(scheme)
    b = boundary
    N = b.n_elements
    e = np.arange(N)
    if scheme == "constant":
        return b.midpoints.copy(), e[:, None]
    if scheme == "linear":
        return b.starts.copy(), np.column_stack([e, (e + 1) % N])
    nodes = np.empty((2 * N, 2))
    nodes[0::2] = b.starts
    nodes[1::2] = b.midpoints
    return nodes, np.column_stack([2 * e, 2 * e + 1, (2 * e + 2) % (2 * N)])


@dataclass
class BemSystem:
    """The discrete boundary integral equation ``A U = B T``.

    Attributes
    ----------
    A : (2n, 2n) ndarray
        Displacement matrix (H with the free term), dimensionless.
    B : (2n, 2N) ndarray
        Traction matrix (G), m/Pa.
    points : (n, 2) ndarray
        Collocation points = displacement nodes, m (:func:`displacement_nodes`).
    node_map : (N, n_local) ndarray of int
        Element-to-node map.
    scheme : str
    """
    A: np.ndarray
    B: np.ndarray
    points: np.ndarray
    node_map: np.ndarray
    scheme: str
    B1: np.ndarray = None   # (2n, 2N) against the linear traction modes (linear=True)


def _log_integral(L, sp):
    """int_0^L ln(1 / |s - sp|) ds for 0 <= sp <= L."""
    out = L
    for x in (sp, L - sp):
        if x > 0:
            out -= x * math.log(x)
    return out


def _g_on_element(L, tau, sp, nu, G):
    """int_e u* ds for a source point on element e at arc length sp (2x2)."""
    c = 1.0 / (8 * math.pi * G * (1 - nu))
    return c * ((3 - 4 * nu) * _log_integral(L, sp) * np.eye(2) + L * np.outer(tau, tau))


def _g1_on_element(L, sp, nu, G):
    """int_e u* (2 s/L - 1) ds for a source point on element e at arc length sp (2x2).

    With ``2 s/L - 1 = 2 (s - sp)/L + (2 sp/L - 1)``: ``int_0^L ln(1/|s - sp|) (s - sp) ds
    = -[x^2 ln|x| / 2 - x^2 / 4]_{-sp}^{L-sp}``; the ``dr dr = tau tau`` part integrates the
    zero-mean mode to zero."""
    c = 1.0 / (8 * math.pi * G * (1 - nu))
    i1 = 0.0
    for x, sg in ((L - sp, 1.0), (sp, -1.0)):
        i1 -= sg * ((0.5 * x * x * math.log(x) if x > 0 else 0.0) - 0.25 * x * x)
    val = 2.0 / L * i1 + (2.0 * sp / L - 1.0) * _log_integral(L, sp)
    return c * (3 - 4 * nu) * val * np.eye(2)


def _divided_integral(c, xp):
    """int_0^1 phi(xi) / (xi - xp) d xi for phi = c0 + c1 xi + c2 xi^2 with phi(xp) = 0."""
    q1 = c[2]
    q0 = c[1] + xp * c[2]
    return q0 + 0.5 * q1


def assemble(boundary, nu, G, scheme="quadratic", backend="numba", linear=False):
    """Assemble ``A`` and ``B`` of the boundary integral equation.

    Parameters
    ----------
    boundary : pybsem.bem.boundary.Boundary
    nu : float
        Poisson's ratio in the plane-strain kernels (see :func:`effective_poisson`).
    G : float
        Shear modulus, Pa.
    scheme : {"quadratic", "linear", "constant"}
    backend : {"numba", "numpy"}
    linear : bool, optional
        Also ``B1``: the traction matrix of the zero-mean linear traction mode
        ``2 xi - 1`` of every element (the load models' remainder, :mod:`.loads`).

    Returns
    -------
    BemSystem
    """
    _check_scheme(scheme)
    b = boundary
    N = b.n_elements
    xi_nodes, C = _SCHEME_SHAPES[scheme]
    pts, node_map = displacement_nodes(b, scheme)
    n = pts.shape[0]
    U, H, on, *U1 = kernels.boundary_integrals(pts, b.starts, b.tangents, b.normals,
                                               b.lengths, nu, G, C, node_map, n,
                                               backend=backend, linear=linear)
    expected = np.zeros((n, N), bool)
    for a in range(node_map.shape[1]):
        expected[node_map[:, a], np.arange(N)] = True
    if not np.array_equal(on, expected):
        raise RuntimeError("a collocation point lies on a non-adjacent element: the "
                           "boundary polygon is degenerate")
    Hb = H.reshape(n, 2, n, 2)
    k = (1 - 2 * nu) / (4 * math.pi * (1 - nu))
    for e in range(N):
        tau, nrm, L = b.tangents[e], b.normals[e], b.lengths[e]
        W = k * (np.outer(tau, nrm) - np.outer(nrm, tau))   # tau_i n_j - tau_j n_i
        for a in range(node_map.shape[1]):
            c = node_map[e, a]
            xp = xi_nodes[a]
            U[2 * c:2 * c + 2, 2 * e:2 * e + 2] = _g_on_element(L, tau, xp * L, nu, G)
            if linear:
                U1[0][2 * c:2 * c + 2, 2 * e:2 * e + 2] = _g1_on_element(L, xp * L, nu, G)
            # on its own element the t* integrand is k W / (s - s_p): regular against
            # every shape function that vanishes at the collocation node
            for b_ in range(node_map.shape[1]):
                if b_ != a:
                    Hb[c, :, node_map[e, b_], :] += W * _divided_integral(C[b_], xp)
    if scheme == "constant":
        for c in range(n):
            Hb[c, :, c, :] = 0.5 * np.eye(2)
    else:
        # rigid translation: every block row sums to zero -> diagonal blocks (free term
        # and the singular own-node parts, corners included)
        idx = np.arange(n)
        Hb[idx, :, idx, :] = 0.0
        Hb[idx, :, idx, :] = -Hb.sum(axis=2)
    return BemSystem(H, U, pts, node_map, scheme, U1[0] if linear else None)


def closest_boundary_point(boundary, points):
    """Closest element and the foot parameter ``xi`` in [0, 1] on it, for each point."""
    b = boundary
    p = np.asarray(points, float)
    rel = p[:, None, :] - b.starts[None, :, :]
    s = np.clip((rel * b.tangents[None]).sum(-1), 0.0, b.lengths[None, :])
    foot = b.starts[None] + s[..., None] * b.tangents[None]
    d2 = ((p[:, None, :] - foot) ** 2).sum(-1)
    e = np.argmin(d2, axis=1)
    xi = s[np.arange(p.shape[0]), e] / b.lengths[e]
    return e, xi


def _translation_correction(Sm, boundary, points, scheme, node_map, n):
    xi_nodes, C = _SCHEME_SHAPES[scheme]
    m = Sm.shape[0] // 3
    e, xi = closest_boundary_point(boundary, points)
    Sb = Sm.reshape(m, 3, n, 2)
    tsum = Sb.sum(axis=2)                                   # (m, 3, 2): int S over all
    phi = C @ np.vstack([np.ones_like(xi), xi, xi * xi])    # (n_local, m)
    rows = np.arange(m)
    for a in range(C.shape[0]):
        Sb[rows, :, node_map[e, a], :] -= phi[a][:, None, None] * tsum


def interior_operators(boundary, points, nu, G, scheme="quadratic", backend="numba",
                       linear=False):
    """Stress operators at interior points: ``sigma = Dm T - Sm U``.

    Parameters
    ----------
    boundary : pybsem.bem.boundary.Boundary
    points : (m, 2) ndarray
        Interior points, m (not on the boundary).
    nu, G, scheme, backend
        As in :func:`assemble`.

    Returns
    -------
    Dm : (3m, 2N) ndarray
        Traction to stress (dimensionless). Rows ``3a + c``, c = xx, yy, xy.
    Sm : (3m, 2n) ndarray
        Boundary displacement to stress (Pa/m).
    Dm1 : (3m, 2N) ndarray
        Only with ``linear=True``: the linear traction modes ``2 xi - 1`` to stress.
    """
    _check_scheme(scheme)
    b = boundary
    nodes, node_map = displacement_nodes(b, scheme)
    n = nodes.shape[0]
    Dm, Sm, on, *Dm1 = kernels.interior_integrals(points, b.starts, b.tangents, b.normals,
                                                  b.lengths, nu, G,
                                                  _SCHEME_SHAPES[scheme][1], node_map, n,
                                                  backend=backend, linear=linear)
    if on.any():
        raise ValueError("an evaluation point lies on the boundary")
    # A rigid translation gives no stress, so sigma = int D t - int S (u - u(x_c)) for
    # any boundary point x_c: taking x_c closest to the point (u(x_c) interpolated with
    # the scheme's shape functions) removes the cancellation error of the near-singular
    # S integrals, which otherwise grows like |u| / distance.
    _translation_correction(Sm, b, points, scheme, node_map, n)
    return (Dm, Sm, Dm1[0]) if linear else (Dm, Sm)


def displacement_operators(boundary, points, nu, G, scheme="quadratic", backend="numba",
                           linear=False):
    """Displacement operators at interior points: ``u = Gi T - Hi U`` (Somigliana, c = I).

    Returns
    -------
    Gi : (2m, 2N) ndarray (m/Pa)
    Hi : (2m, 2n) ndarray (dimensionless)
    Gi1 : (2m, 2N) ndarray
        Only with ``linear=True``: the linear traction modes ``2 xi - 1`` to displacement.
    """
    _check_scheme(scheme)
    b = boundary
    _, node_map = displacement_nodes(b, scheme)
    n = int(node_map.max()) + 1
    U, T, on, *U1 = kernels.boundary_integrals(points, b.starts, b.tangents, b.normals,
                                               b.lengths, nu, G, _SCHEME_SHAPES[scheme][1],
                                               node_map, n, backend=backend, linear=linear)
    if on.any():
        raise ValueError("an evaluation point lies on the boundary")
    return (U, T, U1[0]) if linear else (U, T)
