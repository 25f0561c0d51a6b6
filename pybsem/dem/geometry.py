"""Closest feature of a vertex on a convex core (``docs/contact-model.md`` section 2).

Two implementations of the same rule, written separately on purpose:

- :func:`closest_feature_nb` -- scalar, numba-compiled, one vertex against one core (the
  hot loop of :mod:`pybsem.dem.kernels`);
- :func:`closest_features` -- numpy, vectorised over many vertices and all edges at once
  (the twin used by :mod:`pybsem.dem.reference_numpy`).

Rule (contact-model.md section 2.1, plus the two-vertex clarification of ``docs/reference-dem.md``):
over every edge e = (A, B) of the core, ``t = clamp(((X - A).(B - A)) / |B - A|^2, 0, 1)``,
``Y_e = A`` if t == 0, ``B`` if t == 1, else ``A + t (B - A)``; the edge with the smallest
squared distance ``dx*dx + dy*dy`` wins, ties keep the lower edge index. For a core of three
or more vertices the minimum is taken over the edges that face X (``cross(B - A, X - A) <
0``) when there is one, else over every edge (X inside or on the core): the closest point
of a convex core to an outside point lies on a facing edge, so this is the plain minimum
but for rounding-level ties, and it is what the plugin computes. t == 0: feature
vertex e; t == 1: vertex (e+1) mod n; else edge e. A one-vertex core (disk): Y = vertex 0.
A two-vertex core (segment): only edge 0 is projected on; an interior closest point is
reported as edge 0 when X lies on its outer side (``cross(B - A, X - A) < 0``) and edge 1
otherwise. ``inside`` is True when X is strictly inside a core of three or more vertices
(every ``cross(B - A, X - A) > 0``), the error state of contact-model.md section 6.
"""

from __future__ import annotations

import numpy as np
from numba import njit

KIND_EDGE = 0
KIND_VERTEX = 1
KIND_WALL = 2


@njit(cache=True)
def closest_feature_nb(xx, xy, gv, off, n):
    """Closest point of X = (xx, xy) on the core gv[off:off+n] (global frame, CCW).

    Returns (yx, yy, d2, kind, index, inside, cross) with kind KIND_EDGE / KIND_VERTEX,
    d2 = |X - Y|^2 and cross the cross product of the chosen edge (0.0 for a disk).
    """
    if n == 1:
        yx = gv[off, 0]
        yy = gv[off, 1]
        dx = yx - xx
        dy = yy - xy
        return yx, yy, dx * dx + dy * dy, KIND_VERTEX, 0, False, 0.0
    ne = n if n >= 3 else 1
    inside = n >= 3
    best = np.inf
    be = 0
    bt = 0.0
    byx = 0.0
    byy = 0.0
    bcr = 0.0
    # the minimum over the facing edges (cross < 0; n >= 3 only), kept beside the one over
    # every edge, which is used when no edge faces X
    fbest = np.inf
    fe = -1
    ft = 0.0
    fyx = 0.0
    fyy = 0.0
    fcr = 0.0
    for e in range(ne):
        b = e + 1
        if b == n:
            b = 0
        ax = gv[off + e, 0]
        ay = gv[off + e, 1]
        bx = gv[off + b, 0]
        by = gv[off + b, 1]
        abx = bx - ax
        aby = by - ay
        wx = xx - ax
        wy = xy - ay
        cr = abx * wy - aby * wx
        if not cr > 0.0:
            inside = False
        t = (wx * abx + wy * aby) / (abx * abx + aby * aby)
        if t <= 0.0:
            t = 0.0
            yx = ax
            yy = ay
        elif t >= 1.0:
            t = 1.0
            yx = bx
            yy = by
        else:
            yx = ax + t * abx
            yy = ay + t * aby
        dx = yx - xx
        dy = yy - xy
        d2 = dx * dx + dy * dy
        if d2 < best:
            best = d2
            be = e
            bt = t
            byx = yx
            byy = yy
            bcr = cr
        if n >= 3 and cr < 0.0 and d2 < fbest:
            fbest = d2
            fe = e
            ft = t
            fyx = yx
            fyy = yy
            fcr = cr
    if fe >= 0:
        best = fbest
        be = fe
        bt = ft
        byx = fyx
        byy = fyy
        bcr = fcr
    if bt == 0.0:
        kind = KIND_VERTEX
        idx = be
    elif bt == 1.0:
        kind = KIND_VERTEX
        idx = be + 1
        if idx == n:
            idx = 0
    else:
        kind = KIND_EDGE
        idx = be
        if n == 2 and not bcr < 0.0:
            idx = 1
    return byx, byy, best, kind, idx, inside, bcr


def closest_features(X, V):
    """Vectorised twin of :func:`closest_feature_nb`.

    X (m, 2) vertex positions, V (n, 2) core vertices (global frame, CCW). Returns a dict
    of arrays (length m): ``y`` (m, 2), ``d2``, ``kind``, ``index``, ``inside``, ``cross``.
    """
    X = np.asarray(X, dtype=np.float64).reshape(-1, 2)
    V = np.asarray(V, dtype=np.float64).reshape(-1, 2)
    m, n = X.shape[0], V.shape[0]
    if n == 1:
        y = np.broadcast_to(V[0], (m, 2)).copy()
        dx = y[:, 0] - X[:, 0]
        dy = y[:, 1] - X[:, 1]
        return dict(y=y, d2=dx * dx + dy * dy, kind=np.full(m, KIND_VERTEX),
                    index=np.zeros(m, np.int64), inside=np.zeros(m, bool),
                    cross=np.zeros(m))
    ne = n if n >= 3 else 1
    A = V[:ne]
    B = np.roll(V, -1, axis=0)[:ne]
    ab = B - A  # (ne, 2)
    wx = X[:, None, 0] - A[None, :, 0]  # (m, ne)
    wy = X[:, None, 1] - A[None, :, 1]
    cr = ab[None, :, 0] * wy - ab[None, :, 1] * wx
    t = (wx * ab[None, :, 0] + wy * ab[None, :, 1]) / (ab[:, 0] * ab[:, 0] + ab[:, 1] * ab[:, 1])[None, :]
    t = np.clip(t, 0.0, 1.0)
    yx = np.where(t == 0.0, A[None, :, 0], np.where(t == 1.0, B[None, :, 0], A[None, :, 0] + t * ab[None, :, 0]))
    yy = np.where(t == 0.0, A[None, :, 1], np.where(t == 1.0, B[None, :, 1], A[None, :, 1] + t * ab[None, :, 1]))
    dx = yx - X[:, None, 0]
    dy = yy - X[:, None, 1]
    d2 = dx * dx + dy * dy
    if n >= 3:
        # only the facing edges (cross < 0) compete, when X has one (see the module's rule)
        faces = cr < 0.0
        d2 = np.where(faces.any(axis=1)[:, None] & ~faces, np.inf, d2)
    e = np.argmin(d2, axis=1)  # first minimum: ties keep the lower edge index
    r = np.arange(m)
    te = t[r, e]
    kind = np.where((te == 0.0) | (te == 1.0), KIND_VERTEX, KIND_EDGE)
    index = np.where(te == 1.0, (e + 1) % n, e)
    cre = cr[r, e]
    if n == 2:
        index = np.where(kind == KIND_EDGE, np.where(cre < 0.0, 0, 1), index)
    inside = np.all(cr > 0.0, axis=1) if n >= 3 else np.zeros(m, bool)
    return dict(y=np.column_stack([yx[r, e], yy[r, e]]), d2=d2[r, e], kind=kind.astype(np.int64),
                index=index.astype(np.int64), inside=inside, cross=cre)

