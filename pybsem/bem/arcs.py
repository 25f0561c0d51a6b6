"""Point forces on the curved parts of a particle: the disk's circle and the vertex arcs
of a true spheropolygon (``load_model="point"``).

The BEM boundary is a polygon of chords, the particle's surface is curved. Three things
follow the true surface here (``docs/bem.md``, section 10):

1. **The point of application.** A force whose boundary point lies on a chord of an arc
   enters at the point where its line of action meets the *arc* (the chord's point lies
   up to its sagitta ``L^2 / (8 rho)`` inside it: 6 um on 1 mm chords of a 20 mm disk,
   which moves the Flamant field under the contact by ``F delta / r^2``, 15 % of the
   particle's stress 0.5 mm under a contact). Its element and position ``xi`` are those of
   the arc piece (by angle) the chord spans.
2. **The remainder traction** ``t_R = -sigma_c . n`` is integrated over the true arc
   pieces (arc length ``ds = rho d beta``, outward normal of the circle), its mean and
   first Legendre moment in the angle put on the chord. On the circle of the source
   itself (``x . n = r^2 / (2 rho)`` for two points of one circle) it is smooth:

       t_R = (F . e) e / (pi rho) = 1/(2 pi rho) [[1 - cos g, -sin g], [-sin g, 1 + cos g]] F
       e = (y - O) / |y - O|,  g = alpha + beta

   (``alpha``, ``beta`` the polar angles of the source and the field point about the
   centre). Other sources: ``t_R = (2/pi) (F . x)(x . n) x / r^4`` with Gauss-Legendre
   panels graded towards the arc piece's closest point (breakpoints at ``D (1, 2, 4,
   ...)`` from it, ``D`` the distance: the rule of :mod:`pybsem.bem.kernels`). The chord
   carries ``t_R`` at its point of the same angle per unit *chord* length (the arc
   piece's integrals over ``J = rho dphi / L``, the ratio of the arc's length to the
   chord's): the exact remainder field has that traction on the chord, up to the terms
   of item 3 and the sagitta's offset.
3. **The normal of the traction.** The exact remainder field ``sigma_R`` satisfies
   ``sigma_R . n = t_R`` with the arc's normal ``n``; restricted to the chord polygon it
   has the traction ``sigma_R . n_h = t_R + sigma_R . (n_h - n)`` on a chord of normal
   ``n_h``. The first term alone leaves a boundary layer of ``sigma_R`` times the chord's
   angle to the arc (``+-dphi/2``: 2 % of the stress on the boundary of the 1 mm disk);
   the second term is added with ``sigma_R`` of the first term's BEM solution
   (:func:`curvature_correction`, two Gauss points per chord, its mean and first
   Legendre moment), then once more with ``sigma_R`` of the corrected traction
   (:data:`CORRECTION_STEPS`: each step leaves the previous one's error times ``dphi``).

The stress is then ``sum_c sigma_c(p) + sigma_R(p)``, the Flamant fields at the given
points ``p`` (the true surface), ``sigma_R`` on the BEM boundary for points between an arc
and its chords.

The Hertz / Mindlin strips of contacts on arc elements (``load_model="hertz"``) use items
1-3 from :mod:`pybsem.bem.arc_strips`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from . import loads

__all__ = ["Arcs", "element_arcs", "arc_placement", "place_on_arcs", "arc_element_forces",
           "remainder_table", "curvature_correction", "correction_operators",
           "exact_resultants", "arc_frames"]

_XG, _WG = np.polynomial.legendre.leggauss(10)
#: two Gauss points per chord (fractions of its length) for the normal correction
_G2 = np.array([0.5 - 0.5 / math.sqrt(3.0), 0.5 + 0.5 / math.sqrt(3.0)])


@dataclass
class Arcs:
    """The circle of each element of a BEM boundary.

    Attributes
    ----------
    group : (N,) ndarray of int
        Arc of the element (the disk: 0; a spheropolygon: the vertex), -1 if straight.
    centre : (N, 2) ndarray
    radius : (N,) ndarray
        ``rho`` (0 on straight elements), m.
    start, span : (N,) ndarray
        Polar angle of the element's start node about the centre and the angle the
        element spans (counter-clockwise), rad.
    """

    group: np.ndarray
    centre: np.ndarray
    radius: np.ndarray
    start: np.ndarray
    span: np.ndarray

    @property
    def curved(self):
        return np.nonzero(self.group >= 0)[0]


def element_arcs(boundary):
    """:class:`Arcs` of a boundary: a disk's inscribed polygon (all on the circle), a true
    spheropolygon's (:class:`pybsem.bem.boundary.RoundedBoundary`: the vertex arcs), none
    for the paper's dilated polygon. Cached on the boundary."""
    if boundary.arcs is not None:
        return boundary.arcs
    from .boundary import RoundedBoundary
    b = boundary
    N = b.n_elements
    group = np.full(N, -1, np.int64)
    centre = np.zeros((N, 2))
    radius = np.zeros(N)
    if b.shape.kind == "disk":
        group[:] = 0
        radius[:] = b.shape.radius
    elif isinstance(b, RoundedBoundary):
        v = b.element_vertex
        on = v >= 0
        group[on] = v[on]
        centre[on] = b.shape.vertices[v[on]]
        radius[on] = b.shape.sphero_radius
    s = b.starts - centre
    e = b.ends - centre
    start = np.arctan2(s[:, 1], s[:, 0])
    span = np.mod(np.arctan2(e[:, 1], e[:, 0]) - start, 2 * math.pi)
    span[group < 0] = 0.0
    b.arcs = Arcs(group, centre, radius, start, span)
    return b.arcs


# ---------------------------------------------------------------------------------------
# 1. placement on the arcs
# ---------------------------------------------------------------------------------------
def arc_placement(boundary, origins, elements, xi, moved, forces, at):
    """Contacts placed on chords of arcs (:func:`pybsem.bem.loads.place_contacts`) moved
    onto the arcs: the intersection of the line of action through ``at`` with the circle
    closest to ``at`` (the closest point of the circle for ``moved`` contacts and for a
    line that misses it), clamped to the arc. Returns new (origins, elements, xi)."""
    arcs = element_arcs(boundary)
    o = np.array(origins, float).reshape(-1, 2)
    el = np.array(elements, np.int64).reshape(-1)
    x = np.array(xi, float).reshape(-1)
    g_of = arcs.group[el]
    for g in np.unique(g_of[g_of >= 0]):
        c = np.nonzero(g_of == g)[0]
        # the arc's elements, counter-clockwise (a vertex arc never wraps past element 0:
        # rounded_boundary starts with the arc of vertex 0; a disk's circle is closed)
        idx = np.nonzero(arcs.group == g)[0]
        C, rho = arcs.centre[idx[0]], arcs.radius[idx[0]]
        p = np.asarray(at, float).reshape(-1, 2)[c] - C
        f = np.asarray(forces, float).reshape(-1, 2)[c]
        fn = np.hypot(f[:, 0], f[:, 1])
        gdir = f / np.where(fn > 0, fn, 1.0)[:, None]
        bq = (p * gdir).sum(1)
        disc = bq * bq - ((p * p).sum(1) - rho * rho)
        root = np.sqrt(np.maximum(disc, 0.0))
        t1, t2 = -bq - root, -bq + root
        t = np.where(np.abs(t1) <= np.abs(t2), t1, t2)
        on_line = (fn > 0) & (disc >= 0) & ~np.asarray(moved, bool).reshape(-1)[c]
        q = np.where(on_line[:, None], p + t[:, None] * gdir, p)
        ang = np.arctan2(q[:, 1], q[:, 0])
        rel0 = np.mod(arcs.start[idx] - arcs.start[idx[0]], 2 * math.pi)
        total = rel0[-1] + arcs.span[idx[-1]]
        r = np.mod(ang - arcs.start[idx[0]], 2 * math.pi)
        if total < 2 * math.pi - 1e-9:            # an arc: clamp to it (nearer end)
            r = np.where(r > total, np.where(r - total < 2 * math.pi - r, total, 0.0), r)
        j = np.clip(np.searchsorted(rel0, r, side="right") - 1, 0, idx.size - 1)
        x[c] = np.clip((r - rel0[j]) / arcs.span[idx[j]], 0.0, 1.0)
        el[c] = idx[j]
        beta = arcs.start[idx[j]] + x[c] * arcs.span[idx[j]]
        o[c] = C + rho * np.column_stack([np.cos(beta), np.sin(beta)])
    return o, el, x


def place_on_arcs(boundary, cl):
    """:func:`arc_placement` of a :class:`pybsem.bem.contact_models.ContactLoads`, in
    place (its origins, elements and xi)."""
    cl.origins, cl.elements, cl.xi = arc_placement(boundary, cl.origins, cl.elements,
                                                   cl.xi, cl.moved, cl.forces, cl.at)
    cl.tangents, cl.normals = arc_frames(boundary, cl.origins, cl.elements)
    return cl


def arc_points(boundary, elements, xi):
    """Points (k, 2) at fractions ``xi`` of the elements: on the arc for arc elements (by
    angle), on the chord for straight ones."""
    arcs = element_arcs(boundary)
    e = np.asarray(elements, np.int64)
    x = np.asarray(xi, float)
    p = boundary.starts[e] + (x * boundary.lengths[e])[:, None] * boundary.tangents[e]
    on = arcs.group[e] >= 0
    beta = arcs.start[e] + x * arcs.span[e]
    p[on] = (arcs.centre[e] + arcs.radius[e][:, None]
             * np.column_stack([np.cos(beta), np.sin(beta)]))[on]
    return p


# ---------------------------------------------------------------------------------------
# 2. the remainder traction on the arcs
# ---------------------------------------------------------------------------------------
@numba.njit(cache=True)
def _graded_panels(ox, oy, cx, cy, r, a0, sp, bp, left):
    """Panel ends on the arc piece ``[a0, a0 + sp]`` of the circle ``(c, r)`` for a source
    at ``o`` off the circle, as relative angles in ``[0, sp]`` written to ``bp`` (80,):
    one panel when the piece is short beside the distance ``D`` from ``o`` to its closest
    point ``bs``, else ends at ``bs -+ D/r, 2 D/r, 4 D/r, ...`` (graded towards ``bs``);
    ``left`` (40,) is work space. Returns the number of ends."""
    two_pi = 2.0 * math.pi
    alpha = math.atan2(oy - cy, ox - cx)
    rel = (alpha - a0 + math.pi) % two_pi - math.pi
    bs = min(max(rel, 0.0), sp)
    yx = cx + r * math.cos(a0 + bs)
    yy = cy + r * math.sin(a0 + bs)
    D = max(math.hypot(yx - ox, yy - oy), 1e-12 * r)
    if D >= 2.0 * r * sp:
        bp[0] = 0.0
        bp[1] = sp
        nb = 2
    else:
        step = D / r
        nl = 0
        s = step
        while bs - s > 0.0 and nl < 39:
            left[nl] = bs - s
            nl += 1
            s *= 2.0
        bp[0] = 0.0
        nb = 1
        for k in range(nl - 1, -1, -1):
            bp[nb] = left[k]
            nb += 1
        if bs > 0.0 and bs < sp:
            bp[nb] = bs
            nb += 1
        s = step
        while bs + s < sp and nb < 78:
            bp[nb] = bs + s
            nb += 1
            s *= 2.0
        bp[nb] = sp
        nb += 1
    return nb


@numba.njit(cache=True)
def _flamant_on_arc(ox, oy, fx, fy, cx, cy, r, a0, sp, xg, wg, bp, left, acc):
    """Adds ``-int sigma . n ds`` of a point force ``f`` at ``o`` (off the circle) over
    the arc piece ``[a0, a0 + sp]`` of the circle ``(c, r)``, ``t_R = (2/pi) (F . x)
    (x . n) x / r^4`` (item 2), and its first Legendre moment in the angle to ``acc``
    (fx, fy, mx, my), Gauss-Legendre ``(xg, wg)`` on panels graded towards the piece's
    closest point (:func:`_graded_panels`; ``bp`` (80,) and ``left`` (40,) its work
    arrays)."""
    nb = _graded_panels(ox, oy, cx, cy, r, a0, sp, bp, left)
    for k in range(nb - 1):
        lo, hi = bp[k], bp[k + 1]
        if hi - lo <= 0.0:
            continue
        for q in range(xg.size):
            b = 0.5 * (lo + hi) + 0.5 * (hi - lo) * xg[q]
            w = 0.5 * (hi - lo) * wg[q] * r            # ds = rho d beta
            beta = a0 + b
            nx, ny = math.cos(beta), math.sin(beta)
            xx = cx + r * nx - ox
            xy = cy + r * ny - oy
            r2 = xx * xx + xy * xy
            k0 = (2.0 / math.pi) * (fx * xx + fy * xy) * (xx * nx + xy * ny) / (r2 * r2)
            tx = k0 * xx
            ty = k0 * xy
            lg = 2.0 * b / sp - 1.0
            acc[0] += w * tx
            acc[1] += w * ty
            acc[2] += w * tx * lg
            acc[3] += w * ty * lg


@numba.njit(cache=True)
def _arc_loop(src, frc, sgroup, elems, group, C, rho, start, span, xg, wg, out, mom):
    two_pi = 2.0 * math.pi
    bp, left, acc = np.empty(80), np.empty(40), np.zeros(4)
    for c in range(src.shape[0]):
        ox, oy = src[c, 0], src[c, 1]
        fx, fy = frc[c, 0], frc[c, 1]
        for ii in range(elems.size):
            e = elems[ii]
            cx, cy, r, a0, sp = C[e, 0], C[e, 1], rho[e], start[e], span[e]
            if sgroup[c] != group[e]:      # panels graded towards the closest point
                acc[:] = 0.0
                _flamant_on_arc(ox, oy, fx, fy, cx, cy, r, a0, sp, xg, wg, bp, left, acc)
                out[c, e, 0] += acc[0]
                out[c, e, 1] += acc[1]
                mom[c, e, 0] += acc[2]
                mom[c, e, 1] += acc[3]
                continue
            # the source's own circle: one panel (its t_R is a first harmonic of the angle)
            if sp <= 0.0:
                continue
            alpha = math.atan2(oy - cy, ox - cx)
            k0 = 1.0 / (two_pi * r)
            for q in range(xg.size):
                b = 0.5 * sp + 0.5 * sp * xg[q]
                w = 0.5 * sp * wg[q] * r                   # ds = rho d beta
                g = a0 + b + alpha
                cg, sg = math.cos(g), math.sin(g)
                tx = k0 * ((1.0 - cg) * fx - sg * fy)
                ty = k0 * (-sg * fx + (1.0 + cg) * fy)
                lg = 2.0 * b / sp - 1.0
                out[c, e, 0] += w * tx
                out[c, e, 1] += w * ty
                mom[c, e, 0] += w * tx * lg
                mom[c, e, 1] += w * ty * lg


def arc_element_forces(boundary, sources, forces, source_group):
    """``-int sigma_c . n ds`` and its first Legendre moment (in the angle) over the arc
    piece of every curved element, for point forces at ``sources`` (k, 2) on the true
    surface (``source_group``: the arc each lies on, -1 on a straight edge): (k, N, 2)
    each, zero on straight elements."""
    arcs = element_arcs(boundary)
    src = np.ascontiguousarray(sources, float).reshape(-1, 2)
    k, N = src.shape[0], boundary.n_elements
    out, mom = np.zeros((k, N, 2)), np.zeros((k, N, 2))
    _arc_loop(src, np.ascontiguousarray(forces, float).reshape(-1, 2),
              np.ascontiguousarray(source_group, np.int64), arcs.curved.astype(np.int64),
              arcs.group, arcs.centre, arcs.radius, arcs.start, arcs.span, _XG, _WG, out,
              mom)
    return out, mom


def remainder_table(solver):
    """:func:`pybsem.bem.loads.remainder_table` on the true surface: sources on the arcs
    (:func:`arc_points` at ``TABLE_XI``), their remainder on the arc pieces
    (:func:`arc_element_forces`), the chords' normal correction
    (:func:`curvature_correction`). A boundary without arcs: the chord table itself."""
    b = solver.boundary
    arcs = element_arcs(b)
    if arcs.curved.size == 0:
        return loads.remainder_table(b, solver.backend)
    N = b.n_elements
    n = loads.TABLE_XI.size
    el = np.repeat(np.arange(N), n)
    xi = np.tile(loads.TABLE_XI, N)
    src = np.repeat(arc_points(b, el, xi), 2, axis=0)                 # (2nN, 2)
    unit = np.tile(np.eye(2), (n * N, 1))
    ef, em = loads.point_element_forces(b, src, unit, backend=solver.backend, moments=True)
    af, am = arc_element_forces(b, src, unit, np.repeat(arcs.group[el], 2))
    cur = arcs.curved
    ef[:, cur], em[:, cur] = af[:, cur], am[:, cur]
    T = np.ascontiguousarray(loads.element_tractions(b, ef, em).T)   # (4N, 2nN)
    # per unit chord length: the chord carries t_R at its point of the same angle
    J = arcs.radius[cur] * arcs.span[cur] / b.lengths[cur]
    for off in (0, 2 * N):
        T[off + 2 * cur] /= J[:, None]
        T[off + 2 * cur + 1] /= J[:, None]
    T = curvature_correction(solver, T)
    # each column carries exactly its force and the force's moment about the origin
    net = np.vstack([unit.T, src[:, 0] * unit[:, 1] - src[:, 1] * unit[:, 0]])
    return exact_resultants(solver, T, net)


def exact_resultants(solver, T, net):
    """``T`` (4N, q) with the uniform and rotational mean traction on the chords of the
    arcs that gives every column exactly the resultant ``net`` (3, q: force x, y and the
    moment about the origin). The arc quadrature and the correction's two-point rule leave
    1e-6 of the force next to a junction of an arc and an edge, where ``sigma_R`` of a
    source at the junction is logarithmic; the solver would otherwise remove it with its
    balancing projection and report it as an imbalance of the data."""
    b = solver.boundary
    cur = element_arcs(b).curved
    N = b.n_elements
    D = np.zeros((2 * N, 3))
    m = b.midpoints[cur]
    D[2 * cur, 0] = D[2 * cur + 1, 1] = 1.0
    D[2 * cur, 2], D[2 * cur + 1, 2] = -m[:, 1], m[:, 0]
    E = solver._E_linear()
    amp = np.linalg.solve(E[:, :2 * N] @ D, net - E @ T)
    out = np.array(T, copy=True)
    out[:2 * N] += D @ amp
    return out


# ---------------------------------------------------------------------------------------
# 3. the normal of the chords
# ---------------------------------------------------------------------------------------
#: fixed-point steps of :func:`curvature_correction` (each leaves the previous step's error
#: times the chords' angle to the arc)
CORRECTION_STEPS = 2


def correction_operators(solver):
    """The stress operators (``K``, ``K1``) of :func:`curvature_correction` at its two
    Gauss points per chord of an arc (None without arcs)."""
    b = solver.boundary
    arcs = element_arcs(b)
    cur = arcs.curved
    if cur.size == 0:
        return None
    L, tau, nh = b.lengths[cur], b.tangents[cur], b.normals[cur]
    q = (b.starts[cur, None, :] + (_G2[None, :, None] * L[:, None, None]) * tau[:, None, :]
         - (1e-6 * L)[:, None, None] * nh[:, None, :]).reshape(-1, 2)
    return solver._stress_operators(q)


def curvature_correction(solver, T, steps=None, operators=None):
    """Remainder tractions ``T`` (4N, q: means then linear parts per column) plus
    ``sigma_R . (n_h - n)`` on every chord of an arc (module docstring, item 3):
    ``sigma_R`` the BEM stress of the corrected ``T`` of the previous step (the first:
    of ``T``) at two Gauss points of the chord (1e-6 of its length inside), ``n`` the
    arc's normal at the point of the same angle; the correction's mean and first Legendre
    moment (exact for a quadratic integrand) are added to the chord's. ``operators``:
    those of :func:`correction_operators` (computed here if None)."""
    steps = CORRECTION_STEPS if steps is None else int(steps)
    b = solver.boundary
    arcs = element_arcs(b)
    cur = arcs.curved
    if cur.size == 0:
        return T
    N = b.n_elements
    nh = b.normals[cur]
    beta = arcs.start[cur, None] + _G2[None, :] * arcs.span[cur, None]
    dn = nh[:, None, :] - np.stack([np.cos(beta), np.sin(beta)], axis=-1)   # (c, 2, 2)
    K, K1 = correction_operators(solver) if operators is None else operators
    lg = (2.0 * _G2 - 1.0)[None, :, None]
    out = T
    for _ in range(steps):
        s = (K @ out[:2 * N] + K1 @ out[2 * N:]).reshape(cur.size, 2, 3, -1)
        tx = s[:, :, 0] * dn[..., 0, None] + s[:, :, 2] * dn[..., 1, None]  # (c, 2, q)
        ty = s[:, :, 2] * dn[..., 0, None] + s[:, :, 1] * dn[..., 1, None]
        out = np.array(T, copy=True)
        out[2 * cur] += tx.mean(1)
        out[2 * cur + 1] += ty.mean(1)
        out[2 * N + 2 * cur] += 1.5 * (tx * lg).sum(1)
        out[2 * N + 2 * cur + 1] += 1.5 * (ty * lg).sum(1)
    return out


# ---------------------------------------------------------------------------------------
# 4. the frame of the surface at a contact
# ---------------------------------------------------------------------------------------
def arc_frames(boundary, origins, elements):
    """Unit tangents and outward normals (k, 2) at contacts: the arc's (radial normal at
    the origin) on arc elements, the element's on straight ones."""
    arcs = element_arcs(boundary)
    e = np.asarray(elements, np.int64)
    t = np.array(boundary.tangents[e], float)
    n = np.array(boundary.normals[e], float)
    on = arcs.group[e] >= 0
    if np.any(on):
        r = np.asarray(origins, float)[on] - arcs.centre[e[on]]
        r /= np.hypot(r[:, 0], r[:, 1])[:, None]
        n[on] = r
        t[on] = np.column_stack([-r[:, 1], r[:, 0]])
    return t, n
