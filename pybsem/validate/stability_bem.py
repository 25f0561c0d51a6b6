"""The BEM half of the stability matrix: ``python -m pybsem.validate stability --part bem``.

Every case runs in its own subprocess (memory limit, timeout), so a crash, a runaway
allocation or a hang is recorded as an outcome rather than taking the sweep down. Each row
records what happened:

- ``ok``: finite stress and, where an exact answer exists (patch test), its error;
- ``error``: a Python exception with its message (a *clear error* when the message says what
  is wrong);
- ``warning``: finite result with a warning (text recorded);
- ``NaN``: a non-finite number came out (a bug, whatever the input);
- ``wrong``: finite, silent, but off the exact answer by more than the case's tolerance;
- ``killed``/``timeout``: the subprocess died (memory limit) or ran out of time.

Cases (rows of ``docs/figures/validation_stability_bem.csv``):

``aspect``       ellipse-like polygons (16 vertices) and thin rectangles, AR 1..10, patch test
``sphero``       sphero-radius a/size from 1e-1 to 1e-4 (element length = a): element count,
                 run time, patch error; the largest sizes are capped by run time and memory
``approach``     evaluation points approaching the boundary (d/L from 4 to 0, towards an
                 element midpoint and a node, and on the boundary / outside)
``contact``      a contact force exactly on an element node and exactly on a core vertex
                 (active), against the same contact moved by +-1e-9 L
``few``          very few elements (disk n = 3..8, one element per edge)
``imbalance``    unbalanced contact sets: what is reported
``cond``         condition number of the regularised matrix against size
``precision``    float32 / float16 / int inputs against float64
"""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
import time
import warnings

import numpy as np

FIELDS = ["case", "variant", "n_elements", "outcome", "value", "metric", "t_s", "detail"]

SIGMA0 = (1.0e6, -0.5e6, 0.3e6)
G = 2e9
NU = 0.2
SIZE = 0.02  # particle circumradius, m (the paper's particles: area 4 pi cm^2)


# -- shared functions (run inside the subprocess) ------------------------------------------

def _solver(shape, scheme=None, **kw):
    import pybsem

    if scheme not in (None, "default"):
        kw["scheme"] = scheme
    return pybsem.StressSolver(shape, shear_modulus=G, poisson=NU, **kw)


def _patch_traction(solver):
    from .oracles import patch_tractions

    return patch_tractions(np.asarray(solver.element_normals), SIGMA0)


def _core_grid(shape, n=15):
    v = np.asarray(shape.vertices)
    lo, hi = v.min(0), v.max(0)
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n))
    g = np.column_stack([gx.ravel(), gy.ravel()])
    return g[shape.in_core(g)]


def _patch_error(solver, pts, t=None):
    t = _patch_traction(solver) if t is None else t
    s = np.asarray(solver.stress(pts, traction=t), dtype=float)
    if not np.all(np.isfinite(s)):
        return float("nan"), s
    return float(np.abs(s - np.asarray(SIGMA0)).max() / max(abs(x) for x in SIGMA0)), s


def _rectangle(ar, area=math.pi * SIZE ** 2):
    b = math.sqrt(area / ar)
    a_ = ar * b
    return np.array([[-a_ / 2, -b / 2], [a_ / 2, -b / 2], [a_ / 2, b / 2], [-a_ / 2, b / 2]])


def _ellipse(ar, n=16, area=math.pi * SIZE ** 2):
    t = 2 * math.pi * np.arange(n) / n
    u = np.column_stack([np.cos(t), np.sin(t) / ar])
    x, y = u[:, 0], u[:, 1]
    A = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    return u * math.sqrt(area / A)


def _row(case, variant, n, outcome, value=float("nan"), metric="", t=0.0, detail=""):
    return {"case": case, "variant": variant, "n_elements": n, "outcome": outcome,
            "value": value, "metric": metric, "t_s": t, "detail": detail}


#: expected patch-test accuracy in the core: the paper's constant scheme is first order
#: (it cannot represent a linear displacement), the others reproduce a constant stress
PATCH_TOL = {"constant": 3e-2, None: 1e-9, "default": 1e-9, "linear": 1e-9, "quadratic": 1e-9}


def _classify(err, tol, warned):
    """ok / inaccurate (finite, silent, above tol) / warning / NaN."""
    if not math.isfinite(err):
        return "NaN"
    if warned:
        return "warning"
    return "ok" if err <= tol else "inaccurate"


def _capture(fn):
    """Run fn(); return (result, exception text or None, [warning texts])."""
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        try:
            res = fn()
            exc = None
        except Exception as e:  # noqa: BLE001 - recorded as the outcome
            res = None
            exc = f"{type(e).__name__}: {e}"
    return res, exc, [f"{x.category.__name__}: {x.message}" for x in w]


# -- cases ---------------------------------------------------------------------------------

def case_aspect(scheme=None, quick=False):
    import pybsem

    rows = []
    a = 1e-3
    ars = (1, 2, 5, 10) if not quick else (1, 10)
    for kind, make in (("ellipse16", _ellipse), ("rectangle", _rectangle)):
        for ar in ars:
            t0 = time.perf_counter()

            def go():
                shape = pybsem.Spheropolygon(make(ar), a)
                s = _solver(shape, scheme)
                return shape, s, _patch_error(s, _core_grid(shape))[0]

            res, exc, w = _capture(go)
            dt = time.perf_counter() - t0
            v = f"{kind} AR={ar} a=1mm {scheme or 'default'}"
            if exc:
                rows.append(_row("aspect", v, 0, "error", detail=exc))
                continue
            shape, s, err = res
            rows.append(_row("aspect", v, len(s.element_lengths),
                             _classify(err, PATCH_TOL[scheme], w),
                             err, "patch max rel err (core)", dt, "; ".join(w)))
            # contact loads: two opposite passive forces across the short (y) axis at the
            # centre; no closed form, so self-convergence L = a against L = a/2
            res2, exc2, w2 = _capture(lambda: _pinch_convergence(make(ar), a, scheme))
            v2 = f"{kind} AR={ar} pinch, L=a vs a/2 {scheme or 'default'}"
            if exc2:
                rows.append(_row("aspect", v2, 0, "error", detail=exc2))
            else:
                d, n2, smax = res2
                rows.append(_row("aspect", v2, n2, "ok" if math.isfinite(d) else "NaN", d,
                                 "max|s(a)-s(a/2)| / max|s(a/2)| (core, >= h/4 from loads)", 0.0,
                                 f"max |sigma| {smax:.3g} Pa; " + "; ".join(w2)))
    return rows


def _pinch_convergence(core, a, scheme):
    """Diametral passive contact forces across y through the centroid; L = a and a/2."""
    import pybsem

    shape = pybsem.Spheropolygon(core, a)
    pts = _core_grid(shape, 15)
    ymax = float(np.max(core[:, 1])) + a
    ymin = float(np.min(core[:, 1])) - a
    # the contact points sit on the dilated boundary above/below the centroid
    at = np.array([[0.0, ymax], [0.0, ymin]])
    at[:, 1] = [_boundary_y(shape, +1), _boundary_y(shape, -1)]
    f = np.array([[0.0, -1e4], [0.0, 1e4]])
    # away from the load points (the stress is singular there): at least half the
    # half-thickness from both contacts
    half = 0.5 * (at[0, 1] - at[1, 1])
    dmin = np.min(np.hypot(pts[:, None, 0] - at[None, :, 0], pts[:, None, 1] - at[None, :, 1]),
                  axis=1)
    pts = pts[dmin >= 0.5 * half]
    out = []
    for h in (a, 0.5 * a):
        s = _solver(shape, scheme, element_length=h)
        out.append((np.asarray(s.stress(pts, forces=f, at=at, roles="passive")),
                    len(s.element_lengths)))
    (s1, _), (s2, n2) = out
    smax = float(np.abs(s2).max())
    return float(np.abs(s1 - s2).max() / smax), n2, smax


def _boundary_y(shape, sign):
    """y of the dilated boundary on the line x = 0 (top for sign = +1)."""
    b = shape.boundary()
    st, en = b.starts, b.ends
    ys = []
    for p, q in zip(st, en):
        if (p[0] - 0.0) * (q[0] - 0.0) <= 0 and p[0] != q[0]:
            t = -p[0] / (q[0] - p[0])
            ys.append(p[1] + t * (q[1] - p[1]))
    return max(ys) if sign > 0 else min(ys)


def case_sphero(scheme=None, quick=False, max_elements=None):
    """a / size from 1e-1 to 1e-4 (element length = a, the paper's rule)."""
    import pybsem

    rows = []
    ratios = (1e-1, 3e-2, 1e-2, 3e-3, 1e-3, 3e-4, 1e-4) if not quick else (1e-1, 1e-2)
    core = _ellipse(2.0, n=8, area=math.pi * SIZE ** 2 * 0.8)
    for r in ratios:
        a = r * SIZE
        shape = pybsem.Spheropolygon(core, a)
        n_est = len(shape.boundary().lengths)
        v = f"a/size={r:g} {scheme or 'default'}"
        if max_elements and n_est > max_elements:
            rows.append(_row("sphero", v, n_est, "skipped", metric="",
                             detail=f"{n_est} elements > cap {max_elements} (run time)"))
            continue
        t0 = time.perf_counter()

        def go():
            s = _solver(shape, scheme)
            t1 = time.perf_counter()
            err = _patch_error(s, _core_grid(shape, 9))[0]
            return s, t1, err

        res, exc, w = _capture(go)
        dt = time.perf_counter() - t0
        if exc:
            rows.append(_row("sphero", v, n_est, "error", t=dt, detail=exc))
            continue
        s, t1, err = res
        rows.append(_row("sphero", v, len(s.element_lengths),
                         _classify(err, PATCH_TOL[scheme], w), err,
                         "patch max rel err (core)", dt,
                         f"set-up {t1 - t0:.3g} s; " + "; ".join(w)))
    return rows


def case_uncapped(scheme=None, quick=False, ratio=1e-4):
    """The smallest sphero-radius without the cap, under the driver's memory limit."""
    import pybsem

    core = _ellipse(2.0, n=8, area=math.pi * SIZE ** 2 * 0.8)
    shape = pybsem.Spheropolygon(core, ratio * SIZE)
    n = len(shape.boundary().lengths)
    t0 = time.perf_counter()
    res, exc, w = _capture(lambda: _solver(shape, scheme))
    dt = time.perf_counter() - t0
    v = f"a/size={ratio:g} uncapped {scheme or 'default'}"
    if exc:
        return [_row("uncapped", v, n, "error", t=dt, detail=exc[:300])]
    return [_row("uncapped", v, n, "ok", t=dt, detail="; ".join(w))]


def case_approach(scheme=None, quick=False):
    """Patch-test error against the distance to the boundary, in element lengths."""
    import pybsem

    from .brazilian import random_convex_polygon

    rows = []
    a = 1e-3
    shape = pybsem.Spheropolygon(random_convex_polygon(1), a)
    s = _solver(shape, scheme)
    t = _patch_traction(s)
    mids = np.asarray(s.element_midpoints)
    L = np.asarray(s.element_lengths)
    nrm = np.asarray(s.element_normals)
    tan = np.column_stack([-nrm[:, 1], nrm[:, 0]])
    same = np.abs((nrm * np.roll(nrm, 1, axis=0)).sum(1) - 1.0) < 1e-12
    k = int(np.argmax(np.where(same, L, -1.0)))
    node = mids[k] - 0.5 * L[k] * tan[k]
    corner_k = int(np.argmax(~same))  # an element starting at a dilated corner
    corner = mids[corner_k] - 0.5 * L[corner_k] * tan[corner_k]
    cdir = -(nrm[corner_k] + nrm[corner_k - 1])
    cdir /= np.linalg.norm(cdir)
    dls = (4.0, 2.0, 1.0, 0.5, 0.25, 0.1, 0.03, 0.01, 1e-4, 0.0, -0.1)
    for where, target, direction in (("midpoint", mids[k], -nrm[k]), ("node", node, -nrm[k]),
                                     ("corner", corner, cdir)):
        for dl in dls:
            p = target + dl * L[k] * direction
            v = f"towards {where} d/L={dl:g} {scheme or 'default'}"

            def go():
                return np.asarray(s.stress(p[None, :], traction=t), dtype=float)

            res, exc, w = _capture(go)
            if exc:
                rows.append(_row("approach", v, len(L), "error", detail=exc))
                continue
            if not np.all(np.isfinite(res)):
                inside = bool(s.inside(p[None, :])[0])
                rows.append(_row("approach", v, len(L), "NaN", metric="patch max rel err",
                                 detail="documented: NaN outside the BEM boundary or on it"
                                 if not inside else "NaN at an inside point"))
                continue
            err = float(np.abs(res - np.asarray(SIGMA0)).max() / 1e6)
            out = _classify(err, PATCH_TOL[scheme], w)
            rows.append(_row("approach", v, len(L), out, err, "patch max rel err", 0.0,
                             "; ".join(w)))
    return rows


def case_contact(scheme=None, quick=False):
    """Contact exactly on a node / a core vertex vs the same contact moved by +-eps."""
    import pybsem

    rows = []
    a = 1e-3
    h = 0.02
    sq = np.array([[-h, -h], [h, -h], [h, h], [-h, h]]) * 0.5
    shape = pybsem.Spheropolygon(sq, a)
    s = _solver(shape, scheme)
    mids = np.asarray(s.element_midpoints)
    L = np.asarray(s.element_lengths)
    nrm = np.asarray(s.element_normals)
    tan = np.column_stack([-nrm[:, 1], nrm[:, 0]])
    pts = _core_grid(shape, 7) * 0.8
    F = 1e4
    # (1) passive contact on the bottom dilated edge, exactly at a node inside the edge
    bottom = np.nonzero(np.abs(nrm[:, 1] + 1) < 1e-12)[0]
    k = bottom[len(bottom) // 2]
    node = mids[k] - 0.5 * L[k] * tan[k]
    top_pt = np.array([node[0], -node[1]])

    def stress_at(p_bottom, roles):
        f = np.array([[0.0, F], [0.0, -F]])
        at = np.array([p_bottom, top_pt])
        return np.asarray(s.stress(pts, forces=f, at=at, roles=roles), dtype=float)

    for label, pb, roles in (
        ("passive on node", node, ["passive", "passive"]),
    ):
        res, exc, w = _capture(lambda: stress_at(pb, roles))
        eps = 1e-9 * L[k]
        rp, exc_p, _ = _capture(lambda: stress_at(pb + eps * tan[k], roles))
        rm, exc_m, _ = _capture(lambda: stress_at(pb - eps * tan[k], roles))
        v = f"{label} {scheme or 'default'}"
        if exc or exc_p or exc_m:
            rows.append(_row("contact", v, len(L), "error", detail=exc or exc_p or exc_m))
            continue
        if not (np.all(np.isfinite(res))):
            rows.append(_row("contact", v, len(L), "NaN"))
            continue
        avg = 0.5 * (rp + rm)
        scale = np.abs(avg).max()
        d = float(np.abs(res - avg).max() / scale)
        jump = float(np.abs(rp - rm).max() / scale)
        rows.append(_row("contact", v, len(L), _classify(d, 1e-6, w), d,
                         "|on-node - mean(+-eps)| / max|sigma|", 0.0,
                         f"jump between the two sides {jump:.2e}; " + "; ".join(w)))
    # (2) active contact exactly at a core vertex (corner of the square), diagonal force
    # through the opposite vertex
    V = sq
    for label, p0, p1, roles in (("active on vertex", V[0], V[2], [("active", 0), ("active", 2)]),
                                 ("passive at vertex", V[0], V[2], ["passive", "passive"])):
        d0 = (p1 - p0) / np.linalg.norm(p1 - p0)
        f = np.array([F * d0, -F * d0])

        def go(shift=0.0):
            at = np.array([p0 + shift * np.array([1.0, 0.0]), p1])
            return np.asarray(s.stress(pts, forces=f, at=at, roles=roles), dtype=float)

        res, exc, w = _capture(go)
        v = f"{label} {scheme or 'default'}"
        if exc:
            rows.append(_row("contact", v, len(L), "error", detail=exc))
            continue
        if not np.all(np.isfinite(res)):
            rows.append(_row("contact", v, len(L), "NaN"))
            continue
        # symmetry about the diagonal y = x: sigma_xx(p) = sigma_yy(p^T)
        mirror = np.asarray(s.stress(pts[:, ::-1], forces=f, at=np.array([p0, p1]), roles=roles))
        sym = float(np.abs(res[:, 0] - mirror[:, 1]).max() / np.abs(res).max())
        rp, exc2, _ = _capture(lambda: go(1e-9 * a))
        cont = float(np.abs(res - rp).max() / np.abs(res).max()) if rp is not None else float("nan")
        rows.append(_row("contact", v, len(L), _classify(sym, 1e-6, w), sym,
                         "diagonal-mirror asymmetry", 0.0,
                         f"change for a 1e-9 a shift {cont:.2e}; " + "; ".join(w)))
    return rows


def case_few(scheme=None, quick=False):
    import pybsem

    rows = []
    for n in (2, 3, 4, 5, 8):
        v = f"disk n={n} {scheme or 'default'}"

        def go():
            d = pybsem.Disk(0.1, n_elements=n)
            s = _solver(d, scheme)
            pts = np.array([[0.0, 0.0], [0.01, 0.02]])
            return _patch_error(s, pts)[0]

        err, exc, w = _capture(go)
        if exc:
            rows.append(_row("few", v, n, "error", detail=exc))
        else:
            rows.append(_row("few", v, n, _classify(err, PATCH_TOL[scheme], w), err,
                             "patch max rel err", 0.0, "; ".join(w)))
    tri = np.array([[0.0, 0.0], [0.02, 0.0], [0.0, 0.02]])
    tri -= tri.mean(0)
    for h in (1.0, 0.01):
        v = f"triangle element_length={h:g} m {scheme or 'default'}"

        def go():
            sh = pybsem.Spheropolygon(tri, 1e-3)
            s = _solver(sh, scheme, element_length=h)
            return len(s.element_lengths), _patch_error(s, np.array([[0.0, 0.0]]))[0]

        res, exc, w = _capture(go)
        if exc:
            rows.append(_row("few", v, 0, "error", detail=exc))
        else:
            rows.append(_row("few", v, res[0], _classify(res[1], PATCH_TOL[scheme], w), res[1],
                             "patch max rel err", 0.0, "; ".join(w)))
    return rows


def case_imbalance(scheme=None, quick=False):
    import pybsem

    rows = []
    d = pybsem.Disk(0.1, n_elements=224)
    s = _solver(d, scheme)
    pts = np.array([[0.0, 0.0], [0.02, 0.03]])
    F = 2e5
    at = np.array([[0.0, 0.1], [0.0, -0.1]])
    for label, f in (("balanced", [[0, -F], [0, F]]),
                     ("1e-6 force imbalance", [[0, -F], [0, F * (1 + 1e-6)]]),
                     ("1% force imbalance", [[0, -F], [0, F * 1.01]]),
                     ("x-force imbalance", [[1e3, -F], [1e3, F]]),
                     ("moment imbalance", [[1e3, -F], [-1e3, F]]),
                     ("single force", [[0, -F], [0, 0]])):
        f = np.asarray(f, dtype=float)

        def go():
            return s.stress(pts, forces=f, at=at, roles=["disk", "disk"], return_info=True)

        res, exc, w = _capture(go)
        v = f"disk 224 {label} {scheme or 'default'}"
        if exc:
            rows.append(_row("imbalance", v, 224, "error", detail=exc))
            continue
        sig, imb = res
        sig = np.asarray(sig)
        info = (f"reported: force {np.round(imb.force, 3).tolist()} N "
                f"({imb.relative_force:.1e}), moment {imb.moment:.3g} N m "
                f"({imb.relative_moment:.1e})")
        if not np.all(np.isfinite(sig)):
            rows.append(_row("imbalance", v, 224, "NaN", detail=info))
        else:
            out = "warning" if w else "reported"
            rows.append(_row("imbalance", v, 224, out, float(sig[0, 0]),
                             "sigma_xx(0) Pa", 0.0, "; ".join(w + [info])))
    return rows


def _regularised_matrix(solver):
    """The matrix actually factorised, if the solver exposes it; else rebuild it."""
    from pybsem.bem import assembly, regularise

    b = solver.boundary if hasattr(solver, "boundary") else None
    scheme = getattr(solver, "scheme", "linear")
    sysm = assembly.assemble(b, NU, G, scheme=scheme)
    A = sysm.A
    eta = regularise.rigid_modes(sysm.points)
    n2 = A.shape[0]
    scale = float(np.max(np.abs(A)))
    M = np.zeros((n2 + 3, n2 + 3))
    M[:n2, :n2] = A
    M[:n2, n2:] = scale * eta
    M[n2:, :n2] = eta.T
    return A, M


def case_cond(scheme=None, quick=False):
    import pybsem

    rows = []
    # 2-norm condition numbers by SVD: O(n^3) with a large constant, capped at 900 elements
    for n in ((16, 64, 224) if quick else (16, 32, 64, 112, 224, 448, 900)):
        v = f"disk n={n} {scheme or 'default'}"

        def go():
            s = _solver(pybsem.Disk(0.1, n_elements=n), scheme)
            A, M = _regularised_matrix(s)
            return float(np.linalg.cond(M)), float(np.linalg.cond(A))

        res, exc, w = _capture(go)
        if exc:
            rows.append(_row("cond", v, n, "error", detail=exc))
        else:
            rows.append(_row("cond", v, n, "ok" if math.isfinite(res[0]) else "NaN", res[0],
                             "cond2(bordered matrix)", 0.0,
                             f"cond2(A) = {res[1]:.3e} (singular: rigid modes)"))
    # polygons: a thin rectangle (AR 10) with shrinking sphero-radius (element length = a)
    import pybsem as _pb

    # (a/size 1.5e-2 gives ~820 elements: the SVD of the quadratic scheme's 3300-DOF
    # matrix takes minutes on the 2 shared cores; smaller sphero-radii are not measured)
    for r in ((1e-1, 3e-2) if quick else (1e-1, 3e-2, 1.5e-2)):
        shape = _pb.Spheropolygon(_rectangle(10.0), r * SIZE)
        v = f"rectangle AR=10 a/size={r:g} {scheme or 'default'}"

        def go2():
            s = _solver(shape, scheme)
            A, M = _regularised_matrix(s)
            return len(s.element_lengths), float(np.linalg.cond(M))

        res, exc, w = _capture(go2)
        if exc:
            rows.append(_row("cond", v, 0, "error", detail=exc))
        else:
            rows.append(_row("cond", v, res[0], "ok" if math.isfinite(res[1]) else "NaN",
                             res[1], "cond2(bordered matrix)", 0.0, "; ".join(w)))
    return rows


def case_precision(scheme=None, quick=False):
    import pybsem

    from .brazilian import random_convex_polygon

    rows = []
    shape = pybsem.Spheropolygon(random_convex_polygon(1), 1e-3)
    s = _solver(shape, scheme)
    pts = _core_grid(shape, 7)
    t = _patch_traction(s)
    ref = np.asarray(s.stress(pts, traction=t), dtype=float)
    for dt in (np.float32, np.float16, np.int64):
        v = f"points+traction {np.dtype(dt).name} {scheme or 'default'}"

        def go():
            if dt is np.int64:
                tt = np.rint(t).astype(dt)
                pp = pts.astype(np.float64)
                r = np.asarray(s.stress(pp, traction=tt))
                want = np.asarray(s.stress(pp, traction=np.rint(t)))
                return r, want
            r = np.asarray(s.stress(pts.astype(dt), traction=t.astype(dt)))
            want = np.asarray(s.stress(pts.astype(dt).astype(float),
                                       traction=t.astype(dt).astype(float)))
            return r, want

        res, exc, w = _capture(go)
        if exc:
            rows.append(_row("precision", v, len(s.element_lengths), "error", detail=exc))
            continue
        r, want = res
        d = float(np.abs(r - want).max() / 1e6)
        dref = float(np.abs(r - ref).max() / 1e6)
        rows.append(_row("precision", v, len(s.element_lengths), _classify(d, 1e-9, w), d,
                         "|result - float64 run on the rounded inputs| / 1 MPa", 0.0,
                         f"output dtype {r.dtype}; vs full-precision inputs {dref:.2e}; "
                         + "; ".join(w)))
    # precision of the forces path
    d = pybsem.Disk(0.1, n_elements=224)
    sd = _solver(d, scheme)
    at = np.array([[0.0, 0.1], [0.0, -0.1]])
    f = np.array([[0.0, -2e5], [0.0, 2e5]])
    p = np.array([[0.0, 0.0]])
    r64 = np.asarray(sd.stress(p, forces=f, at=at, roles=["disk", "disk"]))
    res, exc, w = _capture(lambda: np.asarray(sd.stress(p.astype(np.float32), forces=f.astype(np.float32),
                                                        at=at.astype(np.float32), roles=["disk", "disk"])))
    v = f"forces+at float32 {scheme or 'default'}"
    if exc:
        rows.append(_row("precision", v, 224, "error", detail=exc))
    else:
        dd = float(np.abs(res - r64).max() / np.abs(r64).max())
        rows.append(_row("precision", v, 224, _classify(dd, 1e-5, w), dd,
                         "rel diff to float64", 0.0, f"output dtype {res.dtype}"))
    return rows


CASES = {"aspect": case_aspect, "sphero": case_sphero, "uncapped": case_uncapped,
         "approach": case_approach,
         "contact": case_contact, "few": case_few, "imbalance": case_imbalance,
         "cond": case_cond, "precision": case_precision}


# -- driver --------------------------------------------------------------------------------

def _child(name, scheme, quick, kwargs):
    rows = CASES[name](scheme, quick, **kwargs)
    sys.stdout.write("@@ROWS@@" + json.dumps(rows, default=float) + "\n")


def run_case(name, scheme=None, quick=False, timeout=600, mem_gb=4.0, **kwargs):
    """Run one case in a subprocess with an address-space limit and a timeout."""
    code = (
        "import resource, sys, json\n"
        f"lim = int({mem_gb} * 2**30)\n"
        "resource.setrlimit(resource.RLIMIT_AS, (lim, lim))\n"
        "from pybsem.validate.stability_bem import _child\n"
        f"_child({name!r}, {scheme!r}, {quick!r}, json.loads({json.dumps(json.dumps(kwargs))}))\n"
    )
    env = dict(os.environ)
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    t0 = time.perf_counter()
    try:
        cp = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=timeout, env=env)
    except subprocess.TimeoutExpired:
        return [_row(name, f"{scheme or 'default'}", 0, "timeout", t=timeout,
                     detail=f"case did not finish in {timeout} s")]
    for line in cp.stdout.splitlines():
        if line.startswith("@@ROWS@@"):
            return json.loads(line[len("@@ROWS@@"):])
    tail = (cp.stderr or "").strip().splitlines()[-3:]
    return [_row(name, f"{scheme or 'default'}", 0, "killed", t=time.perf_counter() - t0,
                 detail=f"exit {cp.returncode}: " + " | ".join(tail))]


def run(out="docs", quick=False, schemes=("constant", "default"), cases=None, log=print,
        max_elements=2500):
    rows = []
    for name in (cases or list(CASES)):
        for scheme in schemes:
            kw = {"max_elements": max_elements} if name == "sphero" else {}
            t0 = time.perf_counter()
            mem = 6.0 if name in ("sphero", "uncapped") else 4.0
            rs = run_case(name, scheme, quick, mem_gb=mem, timeout=900, **kw)
            for r in rs:
                val = r["value"]
                val = f"{val:.3e}" if isinstance(val, float) else str(val)
                log(f"{r['case']:>9s} {r['variant']:<48s} n={r['n_elements']:<6} "
                    f"{r['outcome']:<10s} {val:<10s} {r['detail'][:90]}")
            log(f"  [{name} {scheme}: {time.perf_counter() - t0:.1f} s]")
            rows.extend(rs)
    path = os.path.join(out, "figures", "validation_stability_bem.csv")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    if cases and os.path.exists(path):  # a subset: keep the other cases' rows
        with open(path) as fh:
            old = [r for r in csv.DictReader(fh) if r["case"] not in set(cases)]
        rows = old + rows
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=FIELDS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in r.items()})
    log(f"wrote {path}")
    fig = plot_approach(path)
    if fig:
        log(f"wrote {fig}")
    return rows


def plot_approach(csv_path):
    """Patch-test error against the distance to the boundary (``approach`` rows)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(csv_path) as fh:
        rows = [r for r in csv.DictReader(fh) if r["case"] == "approach"
                and r["outcome"] != "NaN"]
    if not rows:
        return None
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    styles = {"midpoint": "o-", "node": "s--", "corner": "^:"}
    colours = {"constant": "tab:blue", "default": "tab:orange"}
    for scheme in ("constant", "default"):
        for where in ("midpoint", "node", "corner"):
            rs = [r for r in rows if f"towards {where} " in r["variant"]
                  and r["variant"].endswith(scheme)]
            if not rs:
                continue
            d = np.array([float(r["variant"].split("d/L=")[1].split()[0]) for r in rs])
            e = np.array([max(float(r["value"]), 1e-16) for r in rs])
            o = np.argsort(d)
            label = f"{'constant (paper)' if scheme == 'constant' else 'quadratic (default)'}, towards {where}"
            ax.loglog(d[o], e[o], styles[where], color=colours[scheme], label=label, ms=4)
    ax.axvline(1.0, color="grey", lw=0.8)
    ax.text(1.05, 1e-7, "core boundary\n(d = a = L)", fontsize=7, color="grey")
    ax.set_xlabel("distance to the BEM boundary / element length")
    ax.set_ylabel("patch test: max |sigma - sigma0| / 1 MPa")
    ax.set_title("Evaluation points approaching the boundary (heptagon, a = 1 mm)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    out = os.path.join(os.path.dirname(csv_path), "validation_approach.png")
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
