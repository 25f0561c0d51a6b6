"""Hertz / Mindlin strips of contacts on arc elements (``load_model="hertz"``) on the true
surface of a disk or a spheropolygon's vertex arcs (``docs/bem.md``, section 10).

The strip is centred at the arc point of the contact (:func:`pybsem.bem.arcs.
arc_placement`), on the arc's tangent there (its field the half-plane strip field of that
tangent line, evaluated at the given points ``p``); its remainder is the patch mapped on
the true surface by arc length (fixed directions, the contact traction) minus the traction
of the strip field, the field a sum of point forces at the strip's quadrature nodes on the
tangent line (off the circle by ``s^2 / (2 rho)``: the general branch of
:func:`pybsem.bem.arcs.arc_element_forces`, panels graded towards each node; pieces at
least ``FAR_PATCH`` half-widths away take the few nodes of :mod:`pybsem.bem.patches`),
carried per unit chord length, with the chords' normal correction
(:func:`pybsem.bem.arcs.curvature_correction`) and each particle's exact resultant
(:func:`strip_arc_forces`, :func:`strip_arc_tractions`). Contacts on straight elements
keep the strips of :mod:`pybsem.bem.patches` on their element's line.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from . import loads
from .arcs import _WG, _XG, _flamant_on_arc, curvature_correction, element_arcs, \
    exact_resultants, arc_element_forces

__all__ = ["strip_arc_forces", "point_arc_forces", "strip_arc_tractions"]


def _arc_coordinates(boundary, origin, element):
    """Arc length (N,) of every element's start from ``origin`` (on the arc of
    ``element``) and every element's length along the true surface: by angle on the
    origin's arc, by chords elsewhere (continued from the arc's ends)."""
    b = boundary
    arcs = element_arcs(b)
    N = b.n_elements
    g = arcs.group[element]
    C, rho = arcs.centre[element], arcs.radius[element]
    alpha = math.atan2(origin[1] - C[1], origin[0] - C[0])
    length = np.array(b.lengths, float)
    same = arcs.group == g
    length[same] = rho * arcs.span[same]
    # counter-clockwise from the origin's element: its start at -rho (alpha - start)
    rel = np.mod(alpha - arcs.start[element] + math.pi, 2 * math.pi) - math.pi
    s_el = -rho * rel
    S = np.concatenate([[0.0], np.cumsum(length)])
    Ltot = S[-1]
    s0 = np.mod(S[:-1] - S[element] + s_el + 0.5 * Ltot, Ltot) - 0.5 * Ltot
    return s0, length


@numba.njit(cache=True)
def _strip_arc_loop(ox, oy, tx, ty, gx, gy, w, s, wt, uf, wf, nf, far, elems, A, B, C,
                    rho, start, span, xg, wg, out, mom):
    """The strip's nodes ``o + s_q t`` (loads ``wt_q g``) on every arc piece ``elems``:
    a piece at least ``far[i] w`` from ``o`` (its chord) takes the far rule ``i``
    (nodes ``w uf[i]``, weights ``w wf[i]``, :data:`pybsem.bem.patches.FAR_PATCH`)."""
    bp, left, acc = np.empty(80), np.empty(40), np.zeros(4)
    for ii in range(elems.size):
        e = elems[ii]
        dx, dy = B[e, 0] - A[e, 0], B[e, 1] - A[e, 1]
        L = math.hypot(dx, dy)
        u = min(max(((ox - A[e, 0]) * dx + (oy - A[e, 1]) * dy) / (L * L), 0.0), 1.0)
        dist = math.hypot(ox - A[e, 0] - u * dx, oy - A[e, 1] - u * dy)
        i = far.size - 1
        while i >= 0 and dist < far[i] * w:
            i -= 1
        acc[:] = 0.0
        if i >= 0:
            for q in range(nf[i]):
                _flamant_on_arc(ox + w * uf[i, q] * tx, oy + w * uf[i, q] * ty,
                                w * wf[i, q] * gx, w * wf[i, q] * gy, C[e, 0], C[e, 1],
                                rho[e], start[e], span[e], xg, wg, bp, left, acc)
        else:
            for q in range(s.size):
                _flamant_on_arc(ox + s[q] * tx, oy + s[q] * ty, wt[q] * gx, wt[q] * gy,
                                C[e, 0], C[e, 1], rho[e], start[e], span[e], xg, wg, bp,
                                left, acc)
        out[e, 0] += acc[0]
        out[e, 1] += acc[1]
        mom[e, 0] += acc[2]
        mom[e, 1] += acc[3]


def strip_arc_forces(boundary, origin, element, t, n, w, p0, q0):
    """Remainder element forces and first moments ((N, 2) each) of one elliptic strip
    centred at ``origin`` on the arc of ``element``, with the arc's tangent ``t`` and
    normal ``n`` there (the strip field's half-plane is the arc's tangent line at the
    origin): the patch ``(-p0 n + q0 t) sqrt(1 - s^2/w^2)`` mapped on the true surface by
    arc length minus the traction of the strip field, the field a sum of point forces
    at the strip's quadrature nodes on the tangent line (:func:`pybsem.bem.loads.
    _strip_nodes`; on pieces far from the patch the few nodes of
    :data:`pybsem.bem.patches.FAR_NODES`). On the arc pieces both are integrated over the
    true arc (in the angle, panels graded as in :func:`arc_element_forces`) and carried
    per unit chord length (as :func:`pybsem.bem.arcs.remainder_table`); on straight
    elements exactly (:func:`pybsem.bem.loads.point_element_forces`, the linear part
    weighted by :func:`pybsem.bem.loads.linear_weights`); zero on a straight element
    collinear with the tangent line (an origin at an arc's end)."""
    from . import patches
    b = boundary
    arcs = element_arcs(b)
    N = b.n_elements
    gv = -p0 * n + q0 * t
    s0, length = _arc_coordinates(b, origin, element)
    near = (element + np.arange(-3, 4)) % N
    s, wt = loads._strip_nodes(w, np.concatenate([s0[near], s0[near] + length[near]]))
    straight = arcs.group < 0
    lw = loads.linear_weights(b, origin)[0]
    out, mom = np.zeros((N, 2)), np.zeros((N, 2))
    if np.any(straight):
        src = origin[None, :] + s[:, None] * t[None, :]
        f1, m1 = (v.sum(0) for v in loads.point_element_forces(b, src, wt[:, None]
                                                                * gv[None, :],
                                                                moments=True))
        out[straight], mom[straight] = f1[straight], (m1 * lw[:, None])[straight]
    _strip_arc_loop(float(origin[0]), float(origin[1]), float(t[0]), float(t[1]),
                    float(gv[0]), float(gv[1]), float(w), s, wt, patches._UF, patches._WF,
                    np.array(patches.FAR_NODES, np.int64), np.array(patches.FAR_PATCH),
                    arcs.curved.astype(np.int64), b.starts, b.ends, arcs.centre,
                    arcs.radius, arcs.start, arcs.span, _XG, _WG, out, mom)
    s1 = s0 + length
    share = w * (loads._half_ellipse_integral(s1 / w) - loads._half_ellipse_integral(s0 / w))
    first = w * w * (loads._half_ellipse_moment(s1 / w) - loads._half_ellipse_moment(s0 / w))
    lin = (2.0 / length) * (first - (s0 + 0.5 * length) * share)
    lin[straight] *= lw[straight]
    out += share[:, None] * gv[None, :]
    mom += lin[:, None] * gv[None, :]
    col = straight & (np.abs((b.starts - origin) @ n) <= 1e-12 * b.lengths) & \
        ((b.normals @ n) > 1.0 - 1e-12)
    out[col] = 0.0
    mom[col] = 0.0
    cur = arcs.curved
    J = arcs.radius[cur] * arcs.span[cur] / b.lengths[cur]
    out[cur] /= J[:, None]
    mom[cur] /= J[:, None]
    return out, mom


def point_arc_forces(boundary, origins, forces, elements):
    """Remainder element forces and first moments ((k, N, 2) each) of point forces at
    ``origins`` on the true surface (``elements``: theirs): exact on straight elements
    (the linear part weighted by :func:`pybsem.bem.loads.linear_weights`), over the
    true arc pieces on arc elements (:func:`arc_element_forces`, the source's own circle
    by its closed form) per unit chord length."""
    b = boundary
    arcs = element_arcs(b)
    o = np.ascontiguousarray(origins, float).reshape(-1, 2)
    f = np.ascontiguousarray(forces, float).reshape(-1, 2)
    ef, em = loads.point_element_forces(b, o, f, moments=True)
    em *= loads.linear_weights(b, o)[:, :, None]
    af, am = arc_element_forces(b, o, f, arcs.group[np.asarray(elements, np.int64)])
    cur = arcs.curved
    J = (arcs.radius[cur] * arcs.span[cur] / b.lengths[cur])[None, :, None]
    ef[:, cur], em[:, cur] = af[:, cur] / J, am[:, cur] / J
    return ef, em


def strip_arc_tractions(solver, ef, em, net, operators=None):
    """Remainder tractions (groups, 4N) of loads on arcs from their element forces and
    first moments (groups, N, 2: :func:`strip_arc_forces`, :func:`point_arc_forces`,
    summed per group), with the chords' normal correction (:func:`curvature_correction`)
    and each group's exact resultant ``net`` (3, groups: the force and its moment about
    the origin of the contacts, :func:`exact_resultants`)."""
    T = np.ascontiguousarray(loads.element_tractions(solver.boundary, ef, em).T)
    T = curvature_correction(solver, T, operators=operators)
    return exact_resultants(solver, T, net).T
