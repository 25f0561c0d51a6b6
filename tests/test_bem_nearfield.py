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
from pybsem.validate.oracles import diametral_point_loads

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
        # the closed form at the points themselves (on the true circle for depth 0: the
        # Flamant fields there, the remainder on the chords); measured 1.4e-4 at depth 0
        # (it was 0.12 when the points were moved onto the chords), 2e-6 below
        assert np.abs(sig - diametral_point_loads(p, P, R)).max() < 5e-4 * scale, depth
        if depth == 0.0:
            # traction-free: sigma . e_r = 0 on the boundary away from the loads
            tr = np.c_[sig[:, 0] * e_r[:, 0] + sig[:, 2] * e_r[:, 1],
                       sig[:, 2] * e_r[:, 0] + sig[:, 1] * e_r[:, 1]]
            assert np.abs(tr).max() < 5e-4 * scale


@pytest.mark.parametrize("rotation", [0.0, np.pi / 2], ids=["between-nodes", "at-nodes"])
def test_disk_point_forces_under_the_contact_against_the_closed_form(rotation):
    """Loads at chord midpoints (126 elements, rotation 0: 90 deg is mid-element), where
    the chord lies a sagitta (6.2 um) inside the circle, and at nodes. The forces act on
    the true circle: before (origin on the chord) the error 0.1 / 0.5 / 1 mm under a
    mid-element load was 27 / 1.0 / 0.25 of P / (pi R); measured now 1.4e-5 / 3.2e-6 /
    2.0e-6 (at nodes 1.6e-5 / 2.5e-6 / 2.0e-6, on the boundary 2.6e-5 and 1.4e-4)."""
    R, P = 0.02, 2.5e4
    s = pybsem.StressSolver(pybsem.Disk(R, 126, rotation=rotation), load_model="point")
    ang = np.pi / 2 + np.array([0.0, 3e-4, -7e-4, 1e-3, 2e-3, -2e-3, 5e-3, 0.25]) / R
    scale = P / (np.pi * R)
    for depth in (1e-7, 1e-4, 5e-4, 1e-3, 2e-3, 5e-3):
        p = (R - depth) * np.c_[np.cos(ang), np.sin(ang)]
        if depth < 1e-6:
            p = p[3:]                   # on the boundary: 1 mm or more from the load
        sig = s.stress(p, forces=[[0, -P], [0, P]], at=[[0, R], [0, -R]], roles="disk",
                       outside="raise")
        err = np.abs(sig - diametral_point_loads(p, P, R)).max() / scale
        assert err < (5e-4 if depth < 1e-6 else 1e-4), depth


def test_disk_with_two_load_pairs_against_the_closed_form():
    """The disk_four case of the contact study (pairs of P and 0.6 P, 70 deg apart): the
    superposition of two rotated diametral closed forms, at the study's own 1 mm
    elements, 0.5-2 mm below the contacts (15 % of S there before the forces were put on
    the circle) and on the boundary."""
    from pybsem.validate import contact_cases as cc
    from pybsem.validate.oracles import rotated_diametral_point_loads

    case = cc.make_case("disk_four")
    R, P = cc.DISK_RADIUS, cc.LOAD
    s = pybsem.StressSolver(case.shape, element_length=1e-3, load_model="point")
    pts, band, depth = cc.sample_points(case)
    pts = pts[band != "deep"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sig = s.stress(pts, forces=case.forces, at=case.points, roles=case.roles)
    ex = rotated_diametral_point_loads(pts, P, R, 0.0) + \
        rotated_diametral_point_loads(pts, 0.6 * P, R, np.radians(20 - 90))
    S = 2.63e6                          # the study's normaliser (the FEM's deep peak)
    # measured 1.1e-5 of S at most (0.5-2 mm and boundary bands)
    assert np.abs(sig - ex).max() < 1e-4 * S


def test_arc_remainder_closed_form_and_its_resultant():
    """The remainder of a point force on a circle, ``(F . e) e / (pi rho)`` on the same
    circle (pybsem.bem.arcs), equals the Flamant traction ``(2/pi)(F.x)(x.n) x / r^4``
    integrated with the graded rule, and it carries the force and its moment (on the circle
    the Flamant field alone leaves exactly -F on the rest of the boundary)."""
    from pybsem.bem import arcs

    R = 0.02
    b = pybsem.StressSolver(pybsem.Disk(R, 64), load_model="point").boundary
    al = 1.234
    src = R * np.array([[math.cos(al), math.sin(al)]] * 2)
    F = np.array([[3.0, -2.0], [-1.0, 5.0]])
    same, ms = arcs.arc_element_forces(b, src, F, np.zeros(2, np.int64))
    gen, mg = arcs.arc_element_forces(b, src, F, np.full(2, -1))
    # the general rule, graded towards the closest point, off the source's own element
    # (on it x . n = r^2 / (2 rho) is lost to rounding next to the source)
    k = int(al / (2 * math.pi / 64))
    off = np.arange(64) != k
    assert np.abs(same - gen)[:, off].max() < 1e-10 * np.abs(same).max()
    assert np.abs(ms - mg)[:, off].max() < 1e-10 * np.abs(same).max()
    assert np.allclose(same.sum(1), F, rtol=0, atol=1e-12 * np.abs(F).max())
    # moment about the centre: int y x t ds = O x F; with the element means at the
    # chords' midpoints and the first moments the chords carry it to O(dphi^2)
    arcs_ = arcs.element_arcs(b)
    assert arcs_.radius.min() == R and np.allclose(arcs_.span, 2 * math.pi / 64)


def test_contacts_are_placed_on_the_circle():
    from pybsem.bem import arcs

    R = 0.02
    s = pybsem.StressSolver(pybsem.Disk(R, 126), load_model="point")
    b = s.boundary
    from pybsem.bem.loads import place_contacts
    d = np.array([[0.0, 1.0], [math.cos(0.3), math.sin(0.3)]])
    at = (R - 1e-5) * d                      # inside the overlap, on the line of action
    f = -1e3 * d
    o, e, xi, moved = place_contacts(b, f, at)
    assert np.hypot(*o[0]) < R - 6e-6        # 90 deg: mid-chord, the sagitta inside
    o2, e2, xi2 = arcs.arc_placement(b, o, e, xi, moved, f, at)
    assert np.allclose(o2, R * d, rtol=0, atol=1e-15)
    beta = arcs.element_arcs(b).start[e2] + xi2 * arcs.element_arcs(b).span[e2]
    assert np.allclose(np.c_[np.cos(beta), np.sin(beta)], d, atol=1e-14)


def test_contacts_on_vertex_arcs_any_direction():
    """Active contacts on the true vertex arcs, at their ends and inside, pushing along the
    inward normal, along the tangent (the line of action touches the arc) or tilted: each
    enters at its given point (on the arc), the batched call equals the loop, and the
    reported imbalance is the data's (moment to 1e-6 of |F| times the size: the cubic
    interpolation of the table between its four points on an arc chord)."""
    oc = octagon()
    s = pybsem.StressSolver(oc, load_model="point")
    pts, roles = [], []
    for v in range(8):
        n0, n1 = oc.edge_normals[v - 1], oc.edge_normals[v]
        a0 = math.atan2(n0[1], n0[0])
        span = (math.atan2(n1[1], n1[0]) - a0) % (2 * np.pi)
        for t in (0.0, 1e-9, 0.3, 1 - 1e-6, 1.0):
            phi = a0 + t * span
            pts.append(oc.vertices[v] + oc.sphero_radius * np.array([math.cos(phi),
                                                                     math.sin(phi)]))
            roles.append(("active", v))
    pts = np.array(pts)
    k = len(pts)
    d = pts - oc.vertices[[r[1] for r in roles]]
    n_in = -d / np.hypot(*d.T)[:, None]
    tan = np.c_[-n_in[:, 1], n_in[:, 0]]
    kind = np.arange(k) % 3
    f = 1e4 * np.where((kind == 0)[:, None], n_in,
                       np.where((kind == 1)[:, None], tan, n_in + 0.8 * tan))
    q = np.array([[0.0, 0.0], [0.005, 0.003], [0.0, 0.0195 * math.cos(math.pi / 8) + 5e-4]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        loop = np.array([s.stress(q, forces=f[i:i + 1], at=pts[i:i + 1], roles=[roles[i]])
                         for i in range(k)])
        many, info = s.stress_many(q, forces=f, at=pts, roles=roles, particle=np.arange(k),
                                   return_info=True)
    assert np.isfinite(many).all()
    assert np.abs(many - loop).max() <= 1e-12 * np.abs(loop).max()
    cl = s._contact_set(f, pts, np.arange(k), k, roles, None, None)
    assert np.abs(cl.origins - pts).max() < 1e-12
    scale = 1e4 * s.boundary.size
    for i in info:                                     # measured 4e-7 of the scale at most
        assert np.abs(i.force - i.contact_force).max() < 1e-9 * 1e4
        assert abs(i.moment - i.contact_moment) < 1e-6 * scale


def test_traction_free_boundary_stations():
    """On the boundary stations of the contact validation (0.1 um deep, at least 1 mm from
    every contact) the traction is zero: ``|sigma . n|`` there is an exact error measure
    (point model, quadratic). Measured 2026-12-18 (5cddaa3): three_passive at 1 mm 5.6e-4
    of S, active_corner at 0.5 mm 1.1e-3 (the remainder traction's per-element mean and
    linear part next to the loaded vertex arc; 7.1e-3 at 1 mm); the FEM reference's own
    is 1.6e-3 and 3.8e-3 (docs/validation.md, "The boundary band, what limits it")."""
    import warnings
    from pybsem.validate import contact_cases as cc, contacts
    for name, h, tol in (("three_passive", 1e-3, 1e-3), ("active_corner", 5e-4, 2e-3)):
        case = cc.make_case(name)
        pts, band, _ = cc.sample_points(case)
        m = band == "boundary"
        o = case.outline
        _, n, _ = o.frame(o.project(pts[m]))
        s = contacts._solver(case.shape, "point", "quadratic", h)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sig = s.stress(pts[m], forces=case.forces, at=case.points, roles=case.roles)
        t = np.c_[sig[:, 0] * n[:, 0] + sig[:, 2] * n[:, 1],
                  sig[:, 2] * n[:, 0] + sig[:, 1] * n[:, 1]]
        S = {"three_passive": 2.64e6, "active_corner": 2.03e6}[name]
        assert np.hypot(*t.T).max() < tol * S, name
