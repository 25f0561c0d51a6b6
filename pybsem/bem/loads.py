"""Contact loads with exact point forces or Hertz patches (singularity subtraction).

The stress of a particle loaded by contact forces ``F_c`` at boundary points ``O_c`` is
written as (``contact-loads.md`` section 1)

    sigma = sum_c sigma_c  +  sigma_R

``sigma_c`` the particular field of contact ``c`` on the half-plane tangent to the
boundary at ``O_c`` (:mod:`pybsem.bem.halfplane`: Flamant-Cerruti for a point force, the
McEwen strip fields for a Hertz/Mindlin patch), ``sigma_R`` the BEM solution of the
*remainder*: the traction ``t_R = t_contact - sum_c sigma_c . n`` on the whole boundary.
``t_R`` vanishes on the loaded element's line (the half-plane's own boundary) and is
smooth elsewhere; it enters the BEM as its exact mean and its exact first Legendre moment
over every element (``t_mean + t_lin (2 s/L - 1)``, :func:`element_tractions`), so it
carries the exact resultant and moment of every element, and the traction it leaves on
the boundary is continuous to second order (the element means alone jump from element to
element where ``t_R`` varies, next to a vertex arc).

Boundary. For these models the BEM boundary follows the true spheropolygon (the Minkowski
sum of the core and a disk of radius ``a``): the core edges offset by ``a`` joined by
arcs of radius ``a`` around the vertices, the arcs split into straight chords whose inner
nodes lie on the radius of equal area (:func:`rounded_boundary`). A convex body lies in the half-plane
of each of its elements, so each particular field is regular inside it.

Placement. A contact force enters at the point ``O_c`` where its line of action, through
the given contact point, meets the boundary (the intersection closest to the contact
point): moving a force along its line of action leaves its resultant and moment
unchanged. A force almost tangent to the boundary (no intersection within ten times the
contact point's distance to the boundary) is put at the closest boundary point instead;
the moment this moves is reported in the load imbalance.

Element integrals of a point force (exact). On a straight element with unit tangent
``tau`` and outward normal ``n``, a source at ``O`` has ``x = q - O = d n + u tau`` with
``d`` constant along the element, so ``-int sigma . n ds = (2/pi) int (F.x) d x / r^4 du``
is, with ``F_n = F.n``, ``F_t = F.tau``, ``theta = atan(u/d)``,

    (2/pi) [ F_n n J0 + (F_n tau + F_t n) J1 + F_t tau J2 ]  between the element's ends
    J0 = (d u/(d^2+u^2) + theta)/2,  J1 = -d^2/(2 (d^2+u^2)),  J2 = (theta - d u/(d^2+u^2))/2

(zero on elements whose line passes through the source, ``d = 0``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import halfplane
from .kernels import _backend

__all__ = ["LOAD_MODELS", "rounded_boundary", "place_contacts", "point_element_forces",
           "element_tractions", "remainder_table", "strip_element_forces", "hertz_strips"]

LOAD_MODELS = ("point", "hertz", "paper")

#: a force enters on its line of action when that meets the boundary within this many
#: times the contact point's distance to the boundary (else: the closest point)
_LINE_REACH = 10.0

#: Gauss-Legendre points per sub-interval of a patch (in the angle u = sin(phi))
_PATCH_GAUSS = 12
_XG, _WG = np.polynomial.legendre.leggauss(_PATCH_GAUSS)


# ---------------------------------------------------------------------------------------
# boundary
# ---------------------------------------------------------------------------------------
def _graded_edge(L, h, h0, scale):
    """Start positions (fractions of L) of the elements of an edge of length L: from both
    ends, sizes ``h0 + x h / scale`` at distance ``x`` from the end (below h), equal
    elements of about h between. The graded zone is ``scale (1 - h0/h)`` long whatever h
    and its elements scale with h (``h0`` with it by default): the remainder of a
    contact on a vertex arc varies on the scale of the arc's radius."""
    g, x = [], 0.0
    while h0 + x * h / scale < h * (1 - 1e-9):
        g.append(h0 + x * h / scale)
        x += g[-1]
    mid = L - 2 * sum(g)
    if mid < h:
        sizes = np.full(max(1, int(np.rint(L / h))), L / max(1, int(np.rint(L / h))))
    else:
        k = max(1, int(np.rint(mid / h)))
        sizes = np.array(g + [mid / k] * k + g[::-1])
    return np.concatenate([[0.0], np.cumsum(sizes)[:-1]]) / L


def rounded_boundary(shape, element_length=None, arc_element_length=None, grade=True):
    """The BEM boundary of the true spheropolygon: offset edges and vertex arcs.

    Parameters
    ----------
    shape : Spheropolygon
    element_length : float, optional
        Target length of the elements on the offset edges, m (default: the sphero-radius
        ``a``). Offset edge ``e`` (length = core edge length) gets about ``L_e / h``
        elements of length ``h`` (graded at its ends, see ``grade``).
    arc_element_length : float, optional
        Target arc length of the elements on a vertex arc (default ``h / 8``); an arc of
        exterior angle ``phi`` gets ``k = max(1, ceil(phi a / h_arc))`` equal chords: its
        end nodes are the offset edges' ends, its inner nodes lie on the radius of equal
        area ``a sqrt(dphi / sin dphi)``, ``dphi = phi / k`` (the chords cross the arc).
    grade : bool, optional
        Grade the edge elements next to the arcs (default): size ``h_arc + x h / a`` at
        distance ``x`` from the arc, up to ``h`` (a zone ``a (1 - h_arc/h)`` long whose
        elements halve with h; the remainder of a contact on a vertex arc varies on the
        scale of the arc's radius ``a`` along the next edge).

    Returns
    -------
    RoundedBoundary
        Its ``contains`` is the true particle's. Elements counter-clockwise from the arc
        of vertex 0: the arc of vertex ``e`` then offset edge ``e``. ``element_edge`` is
        ``e`` on offset edge ``e`` and -1 on the arcs; ``element_vertex`` (extra
        attribute) is ``v`` on the arc of vertex ``v`` and -1 on the edges;
        ``edge_offsets[e]`` is the first element of the arc of vertex ``e``;
        ``edge_starts``/``edge_ends`` are the offset edges' end points.
    """
    from .boundary import RoundedBoundary
    a = shape.sphero_radius
    h = a if element_length is None else float(element_length)
    if not h > 0:
        raise ValueError("element_length must be > 0")
    ha = 0.125 * h if arc_element_length is None else float(arc_element_length)
    if not ha > 0:
        raise ValueError("arc_element_length must be > 0")
    V, nrm = shape.vertices, shape.edge_normals
    n = shape.n_vertices
    nodes, edge, vert, rank, offsets = [], [], [], [], [0]
    for e in range(n):
        a0 = math.atan2(nrm[e - 1, 1], nrm[e - 1, 0])
        phi = (math.atan2(nrm[e, 1], nrm[e, 0]) - a0) % (2 * math.pi)
        k_arc = max(1, math.ceil(phi * a / ha - 1e-9))
        ang = a0 + phi * np.arange(k_arc) / k_arc
        # the arc's inner nodes on the radius of equal area (the chords cross the arc,
        # their deviation from it has no mean): a sqrt(dphi / sin dphi), dphi = phi/k_arc
        rad = np.full(k_arc, a)
        if k_arc > 1:
            rad[1:] *= math.sqrt((phi / k_arc) / math.sin(phi / k_arc))
        nodes.append(V[e][None, :] + rad[:, None] * np.column_stack([np.cos(ang),
                                                                     np.sin(ang)]))
        ps, pe = V[e] + a * nrm[e], V[(e + 1) % n] + a * nrm[e]
        u = _graded_edge(float(np.hypot(*(pe - ps))), h, ha if grade else h, 2 * a)
        k = u.size
        nodes.append(ps[None, :] + u[:, None] * (pe - ps)[None, :])
        edge += [-1] * k_arc + [e] * k
        vert += [e] * k_arc + [-1] * k
        rank += list(range(k_arc + k))
        offsets.append(offsets[-1] + k_arc + k)
    starts = V + a * nrm
    ends = np.roll(V, -1, axis=0) + a * nrm
    b = RoundedBoundary(np.concatenate(nodes), np.array(edge), np.array(rank),
                        np.array(offsets), shape, edge_starts=starts, edge_ends=ends)
    b.element_vertex = np.array(vert, dtype=np.int64)
    return b


# ---------------------------------------------------------------------------------------
# placement of the contact forces on the boundary
# ---------------------------------------------------------------------------------------
def place_contacts_numpy(boundary, forces, at):
    """Boundary points of the contact forces (module docstring, "Placement").

    Returns
    -------
    origins : (k, 2) ndarray
        ``O_c`` on the boundary, m.
    elements : (k,) ndarray of int
        Element containing ``O_c``.
    xi : (k,) ndarray
        Position of ``O_c`` on its element, ``(O_c - start) . tau / L`` in [0, 1].
    moved : (k,) ndarray of bool
        True where the force was put at the closest boundary point (off its line of
        action).
    """
    b = boundary
    f = np.asarray(forces, float).reshape(-1, 2)
    p = np.asarray(at, float).reshape(-1, 2)
    k = f.shape[0]
    A, D = b.starts, b.ends - b.starts                                # (N, 2)
    rel = p[:, None, :] - A[None]                                     # (k, N, 2)
    # closest boundary point
    s = np.clip((rel * b.tangents[None]).sum(-1), 0.0, b.lengths[None])
    foot = A[None] + s[..., None] * b.tangents[None]
    d2 = ((p[:, None, :] - foot) ** 2).sum(-1)
    e_near = np.argmin(d2, axis=1)
    rows = np.arange(k)
    dist = np.sqrt(d2[rows, e_near])
    elements = e_near.copy()
    xi = s[rows, e_near] / b.lengths[e_near]
    # line of action p + t g (g = f / |f|): A + u D = p + t g, by Cramer's rule
    fn = np.hypot(f[:, 0], f[:, 1])
    ok = fn > 0
    g = np.where(ok[:, None], f / np.where(ok, fn, 1.0)[:, None], 0.0)
    det = -D[None, :, 0] * g[:, None, 1] + D[None, :, 1] * g[:, None, 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        u = (-rel[..., 0] * g[:, None, 1] + rel[..., 1] * g[:, None, 0]) / det
        t = (D[None, :, 0] * rel[..., 1] - D[None, :, 1] * rel[..., 0]) / det
    valid = (np.abs(det) > 1e-14 * b.lengths[None]) & (u >= 0) & (u <= 1)
    tt = np.where(valid, np.abs(t), np.inf)
    e_line = np.argmin(tt, axis=1)
    use = ok & (tt[rows, e_line] <= _LINE_REACH * dist + 1e-9 * b.lengths.min())
    elements[use] = e_line[use]
    xi[use] = np.clip(u[rows, e_line], 0.0, 1.0)[use]
    origins = A[elements] + xi[:, None] * D[elements]
    return origins, elements, xi, ok & ~use


@numba.njit(cache=True)
def _place_loop(A, D, T, L, p, f, reach, out_e, out_xi, out_moved):
    N = A.shape[0]
    for c in range(p.shape[0]):
        best = np.inf
        e_near = 0
        s_near = 0.0
        for e in range(N):
            rx = p[c, 0] - A[e, 0]
            ry = p[c, 1] - A[e, 1]
            s = min(max(rx * T[e, 0] + ry * T[e, 1], 0.0), L[e])
            dx = rx - s * T[e, 0]
            dy = ry - s * T[e, 1]
            d2 = dx * dx + dy * dy
            if d2 < best:
                best = d2
                e_near = e
                s_near = s
        dist = math.sqrt(best)
        out_e[c] = e_near
        out_xi[c] = s_near / L[e_near]
        out_moved[c] = False
        fn = math.hypot(f[c, 0], f[c, 1])
        if fn == 0.0:
            continue
        gx = f[c, 0] / fn
        gy = f[c, 1] / fn
        tbest = np.inf
        e_line = -1
        u_line = 0.0
        for e in range(N):
            det = -D[e, 0] * gy + D[e, 1] * gx
            if abs(det) <= 1e-14 * L[e]:
                continue
            rx = p[c, 0] - A[e, 0]
            ry = p[c, 1] - A[e, 1]
            u = (-rx * gy + ry * gx) / det
            if u < 0.0 or u > 1.0:
                continue
            t = abs((D[e, 0] * ry - D[e, 1] * rx) / det)
            if t < tbest:
                tbest = t
                e_line = e
                u_line = u
        if e_line >= 0 and tbest <= reach * dist + 1e-9 * L.min():
            out_e[c] = e_line
            out_xi[c] = u_line
        else:
            out_moved[c] = True


def place_contacts_numba(boundary, forces, at):
    """Numba twin of :func:`place_contacts_numpy`."""
    b = boundary
    f = np.ascontiguousarray(forces, float).reshape(-1, 2)
    p = np.ascontiguousarray(at, float).reshape(-1, 2)
    k = f.shape[0]
    e, xi, moved = np.zeros(k, np.int64), np.zeros(k), np.zeros(k, np.bool_)
    D = np.ascontiguousarray(b.ends - b.starts)
    _place_loop(b.starts, D, b.tangents, b.lengths, p, f, _LINE_REACH, e, xi, moved)
    return b.starts[e] + xi[:, None] * D[e], e, xi, moved


def place_contacts(boundary, forces, at, backend="numba"):
    """Boundary points of the contact forces (:func:`place_contacts_numpy`)."""
    return _backend(backend, place_contacts_numba, place_contacts_numpy)(
        boundary, forces, at)


# ---------------------------------------------------------------------------------------
# exact element integrals of the Flamant traction
# ---------------------------------------------------------------------------------------
def point_element_forces(boundary, origins, forces, group=None, n_groups=None,
                         backend="numba", moments=False):
    """``-int_e sigma_c . n ds`` on every element for point forces ``F_c`` at boundary
    points ``O_c`` (exact, :func:`pybsem.bem.halfplane.flamant_element_forces`):
    (k, N, 2), or (n_groups, N, 2) summed by ``group``; with ``moments`` also the first
    Legendre moments ``-int_e sigma_c . n (2 s/L - 1) ds`` (same shape)."""
    b = boundary
    return halfplane.flamant_element_forces(b.starts, b.tangents, b.normals, b.lengths,
                                            origins, forces, group, n_groups,
                                            backend=backend, moments=moments)


#: the linear part of the remainder is kept on element e where the source is at least
#: LINEAR_FULL L_e from it, dropped closer than LINEAR_NONE L_e, blended between
LINEAR_NONE, LINEAR_FULL = 0.1, 0.3


def linear_weights(boundary, origins, reach=0.0):
    """Weights (k, N) of the linear part of the remainder of sources at ``origins``.

    Closer to an element than about its length, a source puts on it a traction
    concentrated on the scale of that distance (``d / r^3`` next to a kink of the
    boundary): its mean is exact but a linear fit overshoots at the element's far end.
    With ``rho`` = (distance from the source to the element - ``reach``, the half-width
    of a patch) / L the weight is ``smoothstep((rho - LINEAR_NONE) / (LINEAR_FULL -
    LINEAR_NONE))`` (C1 in the source position, so the table stays interpolable)."""
    b = boundary
    o = np.asarray(origins, float).reshape(-1, 2)
    rel = o[:, None, :] - b.starts[None]
    s = np.clip((rel * b.tangents[None]).sum(-1), 0.0, b.lengths[None])
    dist = np.hypot(*np.moveaxis(rel - s[..., None] * b.tangents[None], -1, 0))
    x = np.clip(((dist - reach) / b.lengths[None] - LINEAR_NONE)
                / (LINEAR_FULL - LINEAR_NONE), 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def element_tractions(boundary, forces, moments):
    """Per-element remainder traction (k, 4N) from element forces and first moments
    (k, N, 2): ``[t_mean (2N), t_lin (2N)]``, ``t(s) = t_mean + t_lin (2 s/L - 1)``
    (``t_mean = F_e / L``, ``t_lin = 3 m_e / L``: the exact mean and first Legendre
    coefficient of the traction on every element)."""
    L = boundary.lengths[None, :, None]
    k = forces.shape[0]
    return np.concatenate([(forces / L).reshape(k, -1), (3.0 * moments / L).reshape(k, -1)],
                          axis=1)


# ---------------------------------------------------------------------------------------
# Hertz / Mindlin patches
# ---------------------------------------------------------------------------------------
def _arc_length_coordinates(boundary, origins, elements):
    """Arc length of each element's ends relative to ``O_c``: (k, N) start and end."""
    b = boundary
    S = np.concatenate([[0.0], np.cumsum(b.lengths)])
    Ltot = S[-1]
    so = S[elements] + ((origins - b.starts[elements]) * b.tangents[elements]).sum(1)
    s0 = np.mod(S[None, :-1] - so[:, None] + 0.5 * Ltot, Ltot) - 0.5 * Ltot
    return s0, s0 + b.lengths[None]


def _half_ellipse_integral(u):
    """int_0^u sqrt(1 - v^2) dv for u in [-1, 1]."""
    u = np.clip(u, -1.0, 1.0)
    return 0.5 * (u * np.sqrt(1.0 - u * u) + np.arcsin(u))


def _half_ellipse_moment(u):
    """int_0^u v sqrt(1 - v^2) dv for u in [-1, 1]."""
    u = np.clip(u, -1.0, 1.0)
    return (1.0 - (1.0 - u * u) ** 1.5) / 3.0


def _strip_nodes(w, breaks):
    """Quadrature of ``int_-w^w g(s) sqrt(1 - s^2/w^2) ds``: nodes s (q,) and weights
    (q,), Gauss-Legendre in phi (s = w sin phi) on sub-intervals split at ``breaks``."""
    br = np.unique(np.concatenate([[-w, w], np.clip(breaks, -w, w)]))
    ph = np.arcsin(np.clip(br / w, -1.0, 1.0))
    s_all, w_all = [], []
    for a, c in zip(ph[:-1], ph[1:]):
        if c - a <= 1e-15:
            continue
        phi = 0.5 * (a + c) + 0.5 * (c - a) * _XG
        s_all.append(w * np.sin(phi))
        w_all.append(0.5 * (c - a) * _WG * w * np.cos(phi) ** 2)
    return np.concatenate(s_all), np.concatenate(w_all)


def strip_element_forces(boundary, origin, element, w, p0, q0):
    """Remainder element forces and first moments ((N, 2) each, as
    :func:`point_element_forces`) of one elliptic strip on element ``element``'s line
    centred at ``origin``: the patch mapped on the boundary by arc length (fixed
    directions: pressure along the element's inward normal, shear along its tangent)
    minus the strip field's traction, both integrated exactly over every element.
    Elements collinear with the loaded one get zero (the two cancel there)."""
    b = boundary
    t, n = b.tangents[element], b.normals[element]
    s0, s1 = _arc_length_coordinates(b, origin[None], np.array([element]))
    s0, s1 = s0[0], s1[0]
    # sources on the loaded line, split where the straight run through the element ends
    near = (element + np.arange(-3, 4)) % b.n_elements
    breaks = np.concatenate([((b.starts[near] - origin) @ t), ((b.ends[near] - origin) @ t)])
    s, wt = _strip_nodes(w, breaks)
    src = origin[None, :] + s[:, None] * t[None, :]
    frc = wt[:, None] * (-p0 * n + q0 * t)[None, :]
    out, mom = (v.sum(0) for v in point_element_forces(b, src, frc, moments=True))
    share = w * (_half_ellipse_integral(s1 / w) - _half_ellipse_integral(s0 / w))
    # int (2 s/L - 1) sqrt(1 - s^2/w^2) ds over the element, s from s0 to s1
    L = b.lengths
    first = w * w * (_half_ellipse_moment(s1 / w) - _half_ellipse_moment(s0 / w))
    mom += ((2.0 / L) * (first - (s0 + 0.5 * L) * share))[:, None] * (-p0 * n + q0 * t)
    out += share[:, None] * (-p0 * n + q0 * t)[None, :]
    col = (np.abs((b.starts - origin) @ n) <= 1e-12 * b.lengths) & \
          ((b.normals @ n) > 1.0 - 1e-12)
    out[col] = 0.0
    mom[col] = 0.0
    return out, mom * linear_weights(b, origin)[0][:, None]


def hertz_strips(P, Q, R_star, E_star, mu):
    """Hertz pressure and Cattaneo-Mindlin shear of one contact as elliptic strips.

    Parameters
    ----------
    P, Q : float
        Normal (compressive > 0) and tangential load per unit thickness, N/m.
    R_star, E_star, mu : float
        Effective radius (m), effective modulus (Pa), friction coefficient.

    Returns
    -------
    list of (w, p0, q0)
        One strip ``(b, p0, q0)`` at full slip (``|Q| >= mu P``; then ``q0 = Q p0 / P``
        so that the strip carries exactly ``Q``), two at partial slip: ``(b, p0,
        mu p0 sign Q)`` and ``(c, 0, -mu p0 (c/b) sign Q)``,
        ``c = b sqrt(1 - |Q|/(mu P))``. Empty for ``P <= 0`` (no Hertz patch).
    """
    if not P > 0:
        return []
    b = float(halfplane.hertz_half_width(P, R_star, E_star))
    p0 = 2.0 * P / (math.pi * b)
    if Q == 0 or mu <= 0 or abs(Q) >= mu * P:
        return [(b, p0, Q * p0 / P)]
    c = float(halfplane.mindlin_stick_half_width(b, Q, P, mu))
    sg = math.copysign(1.0, Q)
    strips = [(b, p0, mu * p0 * sg)]
    if c > 0:
        strips.append((c, 0.0, -mu * p0 * (c / b) * sg))
    return strips


# ---------------------------------------------------------------------------------------
# the per-shape table of point-force remainders
# ---------------------------------------------------------------------------------------
#: positions on an element where the remainder of a unit force is tabulated: the four
#: Gauss-Lobatto points of cubic interpolation (the ends as one-sided limits: the remainder
#: jumps where the boundary has a kink). With the three points 0, 1/2, 1 of quadratic
#: interpolation its error, O(L^3) times a factor of the force's position on its element,
#: was as large as the BEM's own and of either sign: three_passive's deep error against a
#: finer BEM fell 25.6x, 2.6x, 8.3x per halving 2 -> 1 -> 0.5 -> 0.25 mm (docs/bem.md)
TABLE_XI = np.array([1e-7, 0.5 - 0.5 / math.sqrt(5.0), 0.5 + 0.5 / math.sqrt(5.0),
                     1.0 - 1e-7])
#: the interpolation nodes of :data:`TABLE_XI` (the ends at 0 and 1)
_TABLE_NODES = np.array([0.0, TABLE_XI[1], TABLE_XI[2], 1.0])
#: table columns per element: a unit force along x and y at each position
TABLE_COLUMNS = 2 * TABLE_XI.size


def remainder_table(boundary, backend="numba"):
    """Remainder tractions of unit point forces at the table positions: (4N, 8N).

    Column ``8 j + 2 a + i`` is the per-element traction ``t_R`` (Pa per N/m, layout
    ``[t_x0, t_y0, t_x1, ...]`` of the element means, then the same of the linear
    Legendre coefficients, :func:`element_tractions`) of a unit force along axis ``i`` at
    ``start_j + TABLE_XI[a] L_j tau_j``. A force at ``xi`` on element ``j`` has the
    remainder ``sum_a phi_a(xi) (F_x col(j, a, 0) + F_y col(j, a, 1))`` with the cubic
    Lagrange weights :func:`table_weights` (interpolation error ``O(L^4)`` of the
    remainder's smooth dependence on the force's position).
    """
    b = boundary
    N = b.n_elements
    n = TABLE_XI.size
    src = (b.starts[:, None, :] + (TABLE_XI[None, :, None] * b.lengths[:, None, None])
           * b.tangents[:, None, :])                                  # (N, n, 2)
    src = np.repeat(src.reshape(-1, 2), 2, axis=0)                    # (2nN, 2)
    unit = np.tile(np.eye(2), (n * N, 1))                             # (2nN, 2)
    # no linear_weights here: they vary within an element faster than the interpolation
    # in the source position follows (a point force at a node has no remainder on the
    # next element's line anyway)
    ef, em = point_element_forces(b, src, unit, backend=backend, moments=True)
    return np.ascontiguousarray(element_tractions(b, ef, em).T)       # (4N, 2nN)


def table_weights(xi):
    """Cubic Lagrange weights (k, 4) at ``xi`` for the nodes 0, ``TABLE_XI[1:3]``, 1:
    ``phi_a(x) = prod_{b != a} (x - x_b) / (x_a - x_b)``."""
    x = np.asarray(xi, float).reshape(-1)
    X = _TABLE_NODES
    w = np.ones((x.size, X.size))
    for a in range(X.size):
        for c in range(X.size):
            if c != a:
                w[:, a] *= (x - X[c]) / (X[a] - X[c])
    return w


def table_columns(elements, xi, forces):
    """Columns (k, 8) and values (k, 8) of point forces in the remainder table."""
    e = np.asarray(elements, np.int64)
    w = table_weights(xi)                                             # (k, 4)
    cols = TABLE_COLUMNS * e[:, None] + np.arange(TABLE_COLUMNS)[None, :]
    f = np.asarray(forces, float).reshape(-1, 2)
    vals = (w[:, :, None] * f[:, None, :]).reshape(-1, TABLE_COLUMNS)
    return cols, vals
