"""Contact model v2 (docs/contact-model.md section 2): the plugin against the reference DEM
(pybsem.dem, its default rules = v2) on the cases that v2 changed, and on batches of
random static configurations.

Every comparison is row by row in the dump order (id, partner, vertex, edge; ties: the
vertex owner's row first, then the partner's vertex index), so the order rule, the roles
and the number of contacts are checked along with the forces. Batches are many isolated
groups (pairs, clusters) in one box, evaluated in one LAMMPS run.

Tolerance of a force: 1e-10 relative, plus an absolute floor of kn * FLOOR_M = kn * 1e-18 m
(far below an ulp of the coordinates: in practice the static batches agree bit for bit,
overlaps down to 1e-9 a included)."""

import math

import numpy as np
import pytest

from bsem_scenes import header
from pybsem import dem
from pybsem import shapes as ps
from pybsem.dump import read_dump


REL = 1e-10
FLOOR_M = 1e-18    # m

SHAPES = [
    ps.disk(0.01, name="disk"),                                                     # 1
    ps.make_shape("square", [[-0.01, -0.01], [0.01, -0.01], [0.01, 0.01], [-0.01, 0.01]], 1e-3),
    ps.regular_polygon(8, 4 * math.pi * 1e-4, 1e-3, name="octagon"),                # 3
    ps.make_shape("triangle", [[-0.012, -0.008], [0.013, -0.006], [0.001, 0.012]], 1.5e-3),
    ps.make_shape("segment", [[-0.012, 0.0], [0.012, 0.0]], 3e-3),                  # 5
    ps.disk(0.004, name="smalldisk"),                                               # 6
    ps.make_shape("pentagon", [[0.0, -0.011], [0.01, -0.004], [0.007, 0.009], [-0.006, 0.01],
                               [-0.011, -0.002]], 8e-4),                            # 7
    ps.make_shape("diamond", [[0, -0.01], [0.01, 0], [0, 0.01], [-0.01, 0]], 1e-3),  # 8
    ps.make_shape("bigsquare", [[-0.02, -0.02], [0.02, -0.02], [0.02, 0.02], [-0.02, 0.02]], 1e-3),
]
DISK, SQUARE, OCTAGON, TRIANGLE, SEGMENT, SMALLDISK, PENTAGON, DIAMOND, BIGSQUARE = range(1, 10)
POLY = [SQUARE, OCTAGON, TRIANGLE, SEGMENT, PENTAGON]
ANY = POLY + [DISK, SMALLDISK]
KN, KT, MU = 1e7, 2e6, 0.5


# ------------------------------------------------------------------------------------------
# geometry for placing the groups (numpy, independent of both codes)
# ------------------------------------------------------------------------------------------

def gverts(k, s, th):
    v = SHAPES[k - 1].vertices
    c, sn = math.cos(th), math.sin(th)
    return np.column_stack([s[0] + c * v[:, 0] - sn * v[:, 1], s[1] + sn * v[:, 0] + c * v[:, 1]])


def vertices_on_core(X, core):
    """For points X (m, 2): (distance to the core boundary (m,), strictly inside (m,))."""
    n = len(core)
    if n == 1:
        return np.hypot(*(X - core[0]).T), np.zeros(len(X), bool)
    ne = n if n >= 3 else 1
    A = core[:ne]
    AB = np.roll(core, -1, axis=0)[:ne] - A
    W = X[:, None, :] - A[None]                                   # (m, ne, 2)
    t = np.clip((W * AB).sum(2) / (AB * AB).sum(1), 0, 1)
    D = W - t[..., None] * AB
    d = np.sqrt((D * D).sum(2)).min(1)
    cross = AB[:, 0] * W[..., 1] - AB[:, 1] * W[..., 0]
    return d, (n >= 3) & np.all(cross > 0, axis=1)


def pair_overlap(pa, pb):
    """Largest overlap of the v2 vertex tests between two placed particles (k, s, th), or
    None if a vertex is inside (or within 1e-9 m of) a core."""
    (ka, sa, ta), (kb, sb, tb) = pa, pb
    na, nb = len(SHAPES[ka - 1].vertices), len(SHAPES[kb - 1].vertices)
    aa, ab = SHAPES[ka - 1].sphero_radius, SHAPES[kb - 1].sphero_radius
    va, vb = gverts(ka, sa, ta), gverts(kb, sb, tb)
    if nb == 1 and na > 1:
        dirs = [(vb, va)]
    elif na == 1:
        dirs = [(va, vb)]
    else:
        dirs = [(va, vb), (vb, va)]
    best = -np.inf
    for X1, core in dirs:
        d, inside = vertices_on_core(X1, core)
        if inside.any() or d.min() < 1e-9:
            return None
        best = max(best, aa + ab - d.min())
    return best


def group_ok(parts, amax_ratio=0.95):
    for i in range(len(parts)):
        for j in range(i + 1, len(parts)):
            ov = pair_overlap(parts[i], parts[j])
            if ov is None:
                return False
            amin = min(SHAPES[parts[i][0] - 1].sphero_radius, SHAPES[parts[j][0] - 1].sphero_radius)
            if ov > amax_ratio * amin:
                return False
    return True


def place_touching(rng, pa, kb, target, direction=None, tb=None):
    """Particle kb placed against pa along a random direction with largest overlap
    `target` (bisection on the distance of the centres), or None."""
    ka, sa, _ = pa
    u = direction if direction is not None else rng.normal(size=2)
    u = u / np.linalg.norm(u)
    tb = rng.uniform(0, 2 * math.pi) if tb is None else tb
    rb = lambda k: SHAPES[k - 1].bounding_radius
    hi = rb(ka) + rb(kb) + 1e-4
    step = 0.25 * min(SHAPES[ka - 1].sphero_radius, SHAPES[kb - 1].sphero_radius)
    r = hi
    while True:
        r -= step
        if r <= 0:
            return None
        ov = pair_overlap(pa, (kb, sa + r * u, tb))
        if ov is None:
            return None
        if ov > target:
            break
        hi = r
    lo = r
    for _ in range(45):
        mid = 0.5 * (lo + hi)
        ov = pair_overlap(pa, (kb, sa + mid * u, tb))
        if ov is None:
            lo = mid    # too deep: move out
            continue
        if ov > target:
            lo = mid
        else:
            hi = mid
    ov = pair_overlap(pa, (kb, sa + lo * u, tb))
    return None if ov is None else (kb, sa + lo * u, tb)


def log_target(rng, a):
    return a * 10 ** rng.uniform(-6, math.log10(0.9))


# ------------------------------------------------------------------------------------------
# LAMMPS side
# ------------------------------------------------------------------------------------------

def lammps_input(parts, box, vel=None, walls="", bar="", pair=f"kn {KN} kt {KT} mu {MU}",
                 dt=1e-5, body="run 0\nwrite_contact_dump c0.dump\n"):
    """parts: list of (shape, (x, y), theta); vel: (vx, vy, omega) per part or None."""
    s = header(box)
    for k, (_, p, _) in enumerate(parts):
        s += f"create_atoms 1 single {float(p[0])!r} {float(p[1])!r} 0.0 units box\n"
    s += "fix shapes all bsem/shape shapes.txt density 1000 history_slots 40\n"
    for k, (sh, _, th) in enumerate(parts, start=1):
        s += f"set atom {k} i_shape {sh}\nset atom {k} d_theta {float(th)!r}\n"
        if vel is not None:
            vx, vy, w = vel[k - 1]
            s += f"set atom {k} vx {float(vx)!r} vy {float(vy)!r} omega 0 0 {float(w)!r}\n"
    s += f"pair_style bsem {pair}\npair_coeff * *\nneighbor 0.002 bin\n"
    s += f"neigh_modify delay 0 every 1 check yes\ntimestep {dt!r}\n"
    s += walls + bar + body
    return s


def write_shapes(d):
    d.mkdir(parents=True, exist_ok=True)
    ps.write_shape_file(d / "shapes.txt", SHAPES)


def compare_rows(C, ref, floor_m=FLOOR_M, kn=KN, what=""):
    """Row by row: the same rows in the same order, forces to REL (+ kn * floor_m), overlaps
    to REL (+ floor_m), contact points to 1e-14 m."""
    fscale_floor = kn * floor_m
    n = len(C["id"])
    assert n == len(ref), f"{what}: {n} rows against the reference's {len(ref)}"
    for k in ("id", "partner", "vertex", "edge"):
        bad = np.nonzero(np.asarray(C[k]) != ref[k])[0]
        assert len(bad) == 0, (what, k, [(C["id"][i], C["partner"][i], C[k][i], ref[k][i]) for i in bad[:5]])
    assert list(C["role"]) == list(ref["role"]), what
    F = np.hypot(ref["fx"], ref["fy"])
    err = np.hypot(C["fx"] - ref["fx"], C["fy"] - ref["fy"])
    tol = REL * F + fscale_floor
    worst = int(np.argmax(err / tol)) if n else 0
    assert np.all(err <= tol), (what, "force", err[worst], F[worst], C["delta"][worst])
    for k in ("px", "py"):
        assert np.allclose(C[k], ref[k], rtol=0, atol=1e-14), (what, k)
    assert np.allclose(C["delta"], ref["delta"], rtol=REL, atol=floor_m), what
    return float((err / np.maximum(F, 1e-300)).max()) if n else 0.0


def compare_particles(d, res, scene, what=""):
    order = np.argsort(scene.ids)
    P = d.particles
    f_ref = res.force[order]
    t_ref = res.torque[order]
    Fm = np.hypot(f_ref[:, 0], f_ref[:, 1])
    # a particle's force is a sum of contact forces: the tolerance of the sum
    scale = np.zeros(len(P["id"]))
    tscale = np.zeros(len(P["id"]))
    pos = {int(i): k for k, i in enumerate(P["id"])}
    C = d.contacts
    for i, fx, fy, px, py in zip(C["id"], C["fx"], C["fy"], C["px"], C["py"]):
        k = pos[int(i)]
        f = math.hypot(fx, fy)
        scale[k] += REL * f + KN * FLOOR_M
        tscale[k] += (REL * f + KN * FLOOR_M) * (math.hypot(px - P["x"][k], py - P["y"][k]) + 1e-3)
    err = np.hypot(P["fx"] - f_ref[:, 0], P["fy"] - f_ref[:, 1])
    assert np.all(err <= scale + 1e-300), (what, "particle force", err.max(), Fm.max())
    terr = np.abs(P["torque"] - t_ref)
    assert np.all(terr <= tscale + 1e-300), (what, "particle torque", terr.max())


# ------------------------------------------------------------------------------------------
# 1. random static configurations: pairs, clusters, corner and parallel cases, walls, bar
# ------------------------------------------------------------------------------------------

def build_random_batch(seed=11, npairs=240, nclusters=40, ncorner=120, nparallel=60):
    rng = np.random.default_rng(seed)
    groups = []
    # random pairs of every kind
    while len(groups) < npairs:
        ka, kb = rng.choice(ANY, 2)
        pa = (int(ka), np.zeros(2), rng.uniform(0, 2 * math.pi))
        amin = min(SHAPES[ka - 1].sphero_radius, SHAPES[kb - 1].sphero_radius)
        pb = place_touching(rng, pa, int(kb), log_target(rng, amin))
        if pb is not None and group_ok([pa, pb]):
            groups.append([pa, pb])
    # clusters of 3 to 5
    tries = 0
    while len(groups) < npairs + nclusters and tries < 2000:
        tries += 1
        g = [(int(rng.choice(ANY)), np.zeros(2), rng.uniform(0, 2 * math.pi))]
        for _ in range(int(rng.integers(2, 5))):
            kb = int(rng.choice(ANY))
            base = g[int(rng.integers(len(g)))]
            amin = min(SHAPES[base[0] - 1].sphero_radius, SHAPES[kb - 1].sphero_radius)
            pb = place_touching(rng, base, kb, log_target(rng, amin))
            if pb is None or not group_ok(g + [pb]):
                break
            g.append(pb)
        if len(g) >= 3:
            groups.append(g)
    # a vertex near a corner: just inside or outside the vertex's feature wedge
    n0 = len(groups)
    while len(groups) < n0 + ncorner:
        kb = int(rng.choice([SQUARE, OCTAGON, TRIANGLE, PENTAGON, SEGMENT]))
        ka = int(rng.choice([SQUARE, OCTAGON, TRIANGLE, PENTAGON, DISK, SMALLDISK]))
        tb = rng.uniform(0, 2 * math.pi)
        pb = (kb, np.zeros(2), tb)
        V = gverts(kb, pb[1], tb)
        nb = len(V)
        w = int(rng.integers(nb))
        prev, nxt = V[w - 1], V[(w + 1) % nb]
        e_in, e_out = V[w] - prev, nxt - V[w]
        n_in = np.array([e_in[1], -e_in[0]]) / np.linalg.norm(e_in)      # outward (ccw)
        n_out = np.array([e_out[1], -e_out[0]]) / np.linalg.norm(e_out)
        base = n_in if rng.random() < 0.5 else n_out
        eps = 10 ** rng.uniform(-9, -3) * rng.choice([-1, 1])
        ang = math.atan2(base[1], base[0]) + eps
        u = np.array([math.cos(ang), math.sin(ang)])
        S = SHAPES[ka - 1].sphero_radius + SHAPES[kb - 1].sphero_radius
        amin = min(SHAPES[ka - 1].sphero_radius, SHAPES[kb - 1].sphero_radius)
        X = V[w] + (S - log_target(rng, amin)) * u
        va = SHAPES[ka - 1].vertices
        v = int(rng.integers(len(va)))
        # A's vertex v at X, A's centre beyond it along u (+ a small random turn)
        phi = math.atan2(u[1], u[0]) + math.pi + rng.uniform(-0.3, 0.3)
        ta = 0.0 if len(va) == 1 else phi - math.atan2(va[v, 1], va[v, 0]) + math.pi
        c, sn = math.cos(ta), math.sin(ta)
        sa = X - np.array([c * va[v, 0] - sn * va[v, 1], sn * va[v, 0] + c * va[v, 1]])
        g = [pb, (ka, sa, ta)]
        if group_ok(g):
            groups.append(g)
    # parallel edges (squares, octagons, pentagon/triangle faces) at an overlap
    n0 = len(groups)
    while len(groups) < n0 + nparallel:
        ka, kb = (int(k) for k in rng.choice([SQUARE, OCTAGON, TRIANGLE, PENTAGON, SEGMENT], 2))
        VA = SHAPES[ka - 1].vertices
        VB = SHAPES[kb - 1].vertices
        ea, eb = int(rng.integers(len(VA) if len(VA) > 2 else 1)), int(rng.integers(len(VB) if len(VB) > 2 else 1))
        da = VA[(ea + 1) % len(VA)] - VA[ea]
        db = VB[(eb + 1) % len(VB)] - VB[eb]
        tb = rng.uniform(0, 2 * math.pi)
        # A's edge antiparallel to B's edge
        ta = tb + math.atan2(db[1], db[0]) + math.pi - math.atan2(da[1], da[0])
        pb = (kb, np.zeros(2), tb)
        gb = gverts(kb, pb[1], tb)
        nrm = gb[(eb + 1) % len(VB)] - gb[eb]
        nrm = np.array([nrm[1], -nrm[0]]) / np.linalg.norm(nrm)
        amin = min(SHAPES[ka - 1].sphero_radius, SHAPES[kb - 1].sphero_radius)
        # A's edge midpoint on B's edge midpoint line, slid along the edge at random
        ga0 = gverts(ka, np.zeros(2), ta)
        mida = 0.5 * (ga0[ea] + ga0[(ea + 1) % len(VA)])
        midb = 0.5 * (gb[eb] + gb[(eb + 1) % len(VB)])
        along = np.array([-nrm[1], nrm[0]]) * rng.uniform(-0.006, 0.006)
        S = SHAPES[ka - 1].sphero_radius + SHAPES[kb - 1].sphero_radius
        sa = midb + (S - log_target(rng, amin)) * nrm + along - mida
        g = [pb, (ka, sa, ta)]
        if group_ok(g):
            groups.append(g)
    # mutual corners (two squares, diagonal) and a disk at a corner
    for delta in (1e-6, 1e-4, 5e-4, 9e-4):
        g = (2 * 1e-3 - delta) / math.sqrt(2)
        groups.append([(SQUARE, np.zeros(2), 0.0), (SQUARE, np.array([0.02 + g, 0.02 + g]), 0.0)])
        r = 0.011 - delta
        groups.append([(SQUARE, np.zeros(2), 0.0), (DISK, np.array([0.01 + r / math.sqrt(2)] * 2), 0.0)])
    return groups


def layout(groups, pitch=None):
    """Groups on a square grid centred on the origin (pitch: twice the largest group's
    reach, so groups never touch); returns parts and the half width."""
    m = int(math.ceil(math.sqrt(len(groups))))
    if pitch is None:
        reach = max(max(np.linalg.norm(s - np.mean([p[1] for p in g], axis=0))
                        + SHAPES[sh - 1].bounding_radius for sh, s, _ in g) for g in groups)
        pitch = 2 * reach + 0.005
    parts = []
    for k, g in enumerate(groups):
        off = (np.array([k % m, k // m]) - 0.5 * (m - 1)) * pitch
        c = np.mean([p[1] for p in g], axis=0)
        for sh, s, th in g:
            parts.append((sh, s - c + off, th))
    half = 0.5 * m * pitch + 0.05
    return parts, half


def wall_particles(rng, half, n=30):
    """Particles against the xlo, xhi, ylo walls and under the bar (walls at +-half,
    the bar at y = half): overlaps log-uniform."""
    parts = []
    for k in range(n):
        sh = int(rng.choice(ANY))
        th = rng.uniform(0, 2 * math.pi)
        V = gverts(sh, np.zeros(2), th)
        a = SHAPES[sh - 1].sphero_radius
        side = k % 4
        delta = log_target(rng, a)
        t = -half + 0.15 + (k // 4) * 0.12
        if side == 0:    # xlo: min x of the vertices at -half + a - delta
            parts.append((sh, np.array([-half + a - delta - V[:, 0].min(), t]), th))
        elif side == 1:  # xhi
            parts.append((sh, np.array([half - a + delta - V[:, 0].max(), t]), th))
        elif side == 2:  # ylo
            parts.append((sh, np.array([t, -half + a - delta - V[:, 1].min()]), th))
        else:            # under the bar
            parts.append((sh, np.array([t, half - a + delta - V[:, 1].max()]), th))
    return parts


@pytest.fixture(scope="module")
def random_batch(lmp, tmp_path_factory):
    d = tmp_path_factory.mktemp("v2batch")
    write_shapes(d)
    rng = np.random.default_rng(5)
    groups = build_random_batch()
    parts, half = layout(groups)
    wall_half = float(half) + 0.2
    parts += wall_particles(rng, wall_half)
    vel = [(rng.normal(0, 0.5), rng.normal(0, 0.5), rng.normal(0, 20)) for _ in parts]
    walls = f"fix box all bsem/wall xlo {-wall_half!r} xhi {wall_half!r} ylo {-wall_half!r}\n"
    bar = f"fix bar all bsem/bar y {wall_half!r} force -10.0 mass 1e30 velocity 0.0\n"
    # damp_normal with random velocities; step 0: frictionless part (xi = 0); step 1 (no
    # integrator: the state is unchanged): F_t = -kt v_t dt, capped for the fast ones
    body = "run 0\nwrite_contact_dump c0.dump\nrun 1\nwrite_contact_dump c1.dump\n"
    script = lammps_input(parts, (-wall_half - 0.05, wall_half + 0.05, -wall_half - 0.05,
                                  wall_half + 0.1), vel=vel, walls=walls, bar=bar,
                          pair=f"kn {KN} kt {KT} mu {MU} damp_normal 0.3", dt=1e-5, body=body)
    r = lmp.run(script, d, timeout=300).check()
    return d, len(groups), len(parts), r


def test_random_static_batch_matches_reference(random_batch):
    d, ngroups, nparts, _ = random_batch
    assert ngroups > 450 and nparts > 1000
    worst = {}
    for name, update in (("c0.dump", False), ("c1.dump", True)):
        dump = read_dump(d / name)
        sc = dem.Scene.from_dump(dump, bar=dict(mass=1e30, force=-10.0, velocity=0.0),
                                 dt=1e-5, backend="numba")
        res = sc.compute_forces(update_history=update)
        C = dump.contacts
        worst[name] = compare_rows(C, res.contacts, what=name)
        compare_particles(dump, res, sc, what=name)
        # every kind of row is there
        assert set(C["role"]) == {"active", "passive", "disk"}
        assert {-1, -2, -3, -5} <= set(C["partner"][C["partner"] < 0])
        assert (C["delta"] / 1e-3).min() < 1e-4 and (C["delta"] > 5e-4).any()
        if update:
            # the friction step: sticking (|F_t| < mu kn delta) and capped contacts both
            ft, delta = np.abs(res.raw_float[:, 7]), res.raw_float[:, 4]
            cap = MU * KN * delta
            assert ((ft > 0) & (ft < 0.999 * cap)).sum() > 50
            assert (np.abs(ft - cap) <= 1e-12 * cap).sum() > 50


def test_random_batch_duplicate_keys_ordered_like_the_reference(random_batch):
    """v2 rows with equal (id, partner, vertex, edge) exist (mutual corners, two vertices
    on one edge) and come in the contact model's order (compared row by row above)."""
    d = random_batch[0]
    C = read_dump(d / "c0.dump").contacts
    keys = list(zip(C["id"], C["partner"], C["vertex"], C["edge"]))
    assert len(keys) - len(set(keys)) >= 4


# ------------------------------------------------------------------------------------------
# 2. the corner cases that v2 changed
# ------------------------------------------------------------------------------------------

GAP = 1.5e-3    # diamond vertex to the big square's top edge line: delta = 2a - GAP


def corner_sweep_groups(xs, tilt, diamond_first):
    groups = []
    for x in xs:
        big = (BIGSQUARE, np.zeros(2), 0.0)
        # the diamond's vertex 0, (0, -0.01) turned by tilt, at (x, 0.02 + GAP)
        dia = (DIAMOND, np.array([x - 0.01 * math.sin(tilt), 0.02 + GAP + 0.01 * math.cos(tilt)]), tilt)
        groups.append([dia, big] if diamond_first else [big, dia])
    return groups


@pytest.mark.parametrize("diamond_first, tilt", [(True, 0.0), (False, 0.07)])
def test_vertex_sliding_past_a_corner_is_continuous(lmp, tmp_path, diamond_first, tilt):
    """A diamond's vertex at 5e-4 m overlap slides along the big square's top edge and past
    its corner (feature edge -> vertex; the square's corner meanwhile against the diamond's
    edge), 300 positions 2 um apart, one group each: plugin = reference at every position,
    and the diamond's total force has no jump (v1 dropped a whole kn delta = 5e3 N at the
    corner; the bound here is 3 kn dx = 60 N)."""
    write_shapes(tmp_path)
    dx = 2e-6
    xs = 0.02 + np.arange(-150, 150) * dx
    groups = corner_sweep_groups(xs, tilt, diamond_first)
    parts, half = layout(groups, pitch=0.1)
    lmp.run(lammps_input(parts, (-half, half, -half, half), pair=f"kn {KN} kt {KT} mu 0"),
            tmp_path).check()
    dump = read_dump(tmp_path / "c0.dump")
    sc = dem.Scene.from_dump(dump, backend="numba")
    res = sc.compute_forces(update_history=False)
    compare_rows(dump.contacts, res.contacts, what="sweep")
    compare_particles(dump, res, sc, what="sweep")
    # the diamond's total force along the sweep
    P = dump.particles
    dia = np.array([k for k in range(len(P["id"])) if P["shape"][k] == DIAMOND])
    F = np.column_stack([P["fx"][dia], P["fy"][dia]])
    F = F[np.argsort(P["id"][dia])]    # ids in creation order = sweep order
    jumps = np.abs(np.diff(F, axis=0)).max()
    assert jumps < 3 * KN * dx
    assert np.abs(F).max() > 0.9 * KN * (2e-3 - GAP)
    # the feature of the diamond's contact changed edge -> vertex along the sweep
    C = dump.contacts
    roles = set(zip(C["role"][C["partner"] > 0], C["edge"][C["partner"] > 0] >= 0))
    assert ("passive", True) in roles and ("active", False) in roles


def test_mutual_corner_two_contacts_and_disk_corner_one(lmp, tmp_path):
    write_shapes(tmp_path)
    delta = 4e-4
    g = (2e-3 - delta) / math.sqrt(2)
    r = 0.011 - delta
    groups = [[(SQUARE, np.zeros(2), 0.0), (SQUARE, np.array([0.02 + g, 0.02 + g]), 0.0)],
              [(SQUARE, np.zeros(2), 0.0), (DISK, np.array([0.01 + r / math.sqrt(2)] * 2), 0.0)],
              # a disk on a face within sqrt(2 (R + a) delta) of the corner: one contact
              [(SQUARE, np.zeros(2), 0.0), (DISK, np.array([0.0099, 0.021 - delta]), 0.0)]]
    parts, half = layout(groups, pitch=0.1)
    lmp.run(lammps_input(parts, (-half, half, -half, half)), tmp_path).check()
    dump = read_dump(tmp_path / "c0.dump")
    C, P = dump.contacts, dump.particles
    sc = dem.Scene.from_dump(dump, backend="numpy")
    res = sc.compute_forces(update_history=False)
    compare_rows(C, res.contacts, what="corners")
    compare_particles(dump, res, sc, what="corners")
    assert list(P["ncontacts"]) == [2, 2, 1, 1, 1, 1]
    # mutual corner: vertex 2 of 1 on vertex 0 of 2, and vertex 0 of 2 on vertex 2 of 1
    rows1 = [(C["vertex"][k], C["edge"][k], C["role"][k]) for k in range(len(C["id"])) if C["id"][k] == 1]
    assert rows1 == [(2, -1, "active"), (2, -1, "active")]
    fx1 = P["fx"][0]
    assert fx1 == pytest.approx(-2 * KN * delta / math.sqrt(2), rel=1e-9)
    # disk at the corner: one contact, the disk's centre on vertex 2 of the square
    rows = [(C["id"][k], C["role"][k], C["vertex"][k]) for k in range(len(C["id"])) if C["id"][k] in (3, 4)]
    assert rows == [(3, "active", 2), (4, "disk", 0)]
    assert math.hypot(P["fx"][3], P["fy"][3]) == pytest.approx(KN * delta, rel=1e-9)
    assert math.hypot(P["fx"][5], P["fy"][5]) == pytest.approx(KN * delta, rel=1e-6)


# ------------------------------------------------------------------------------------------
# 3. friction history carried over edge -> corner -> edge (dynamics, plugin vs reference)
# ------------------------------------------------------------------------------------------

def corner_spin_scene():
    """Two big squares (half side 5 cm, a = 5 mm): B (id 1) at the origin spins clockwise at
    300 rad/s; A's vertex 0 (id 2) starts just off B's right edge (edge 1), near the corner
    (vertex 2). In B's frame the vertex moves round the corner: edge 1 -> vertex 2 -> edge
    2, one contact all along (overlap up to 4 mm at the corner), with friction. (B's corner
    also touches A near its vertex: a second contact, owned by B.)"""
    a, h = 5e-3, 0.05
    sq = ps.make_shape("sq5", [[-h, -h], [h, -h], [h, h], [-h, h]], a)
    rho = 2 * a + h * math.sqrt(2) - 4e-3      # centre of B to A's vertex
    phi0 = math.radians(36.0)                  # from B's right-edge normal; corner at 45 deg
    X = np.array([rho * math.cos(phi0), rho * math.sin(phi0)])
    u = X / np.linalg.norm(X)
    ta = math.atan2(-u[1], -u[0]) - math.atan2(-h, -h)    # A's vertex 0 points along -u
    c, s = math.cos(ta), math.sin(ta)
    sa = X - np.array([c * (-h) - s * (-h), s * (-h) + c * (-h)])
    return sq, [(1, np.zeros(2), 0.0), (1, sa, ta)]


def test_friction_history_carried_over_a_corner(lmp, tmp_path):
    sq, parts = corner_spin_scene()
    tmp_path.mkdir(parents=True, exist_ok=True)
    ps.write_shape_file(tmp_path / "shapes.txt", [sq])
    n, every, dt = 600, 10, 2.5e-6
    vel = [(0.0, 0.0, -300.0), (0.0, 0.0, 0.0)]
    body = "fix move all bsem/nve2d\nrun 0\nwrite_contact_dump c.0.dump\n"
    for k in range(every, n + 1, every):
        body += f"run {every} pre no post no\nwrite_contact_dump c.{k}.dump\n"
    script = lammps_input(parts, (-0.3, 0.3, -0.3, 0.3), vel=vel,
                          pair="kn 1e6 kt 2e4 mu 0.5", dt=dt, body=body)
    lmp.run(script, tmp_path).check()
    sc = dem.Scene.from_dump(read_dump(tmp_path / "c.0.dump"), dt=dt, backend="numba")
    sc.setup()
    assert len(sc.result().contacts) == 0    # the contact starts during the run
    seen = []       # B's row of the contact of A's vertex 0: its feature on B
    xi = []
    for k in range(every, n + 1, every):
        sc.step(every)
        res = sc.result()
        dk = read_dump(tmp_path / f"c.{k}.dump")
        compare_rows(dk.contacts, res.contacts, floor_m=1e-15, kn=1e6, what=f"step {k}")
        compare_particles(dk, res, sc, what=f"step {k}")
        # (rows equal to the reference's, whose `first` says which row owns the vertex)
        C, first = dk.contacts, res.contacts["first"]
        feats = [("e", int(C["edge"][i])) if C["role"][i] == "passive" else ("v", int(C["vertex"][i]))
                 for i in range(len(C["id"]))
                 if C["id"][i] == 1 and C["partner"][i] == 2 and not first[i]]
        seen.append(feats[0] if len(feats) == 1 else (None if not feats else tuple(feats)))
        xi.append(sc.history.get((2, 1, 0), 0.0))
    # one contact from the first touch to the last, feature edge 1 -> vertex 2 -> edge 2
    on = [k for k, f in enumerate(seen) if f is not None]
    assert on and all(seen[k] is not None for k in range(on[0], on[-1] + 1)), seen
    run = [seen[k] for k in range(on[0], on[-1] + 1)]
    changes = [f for k, f in enumerate(run) if k == 0 or f != run[k - 1]]
    assert changes == [("e", 1), ("v", 2), ("e", 2)], changes
    # the friction is carried over: |xi| at the first vertex sample is not that of a new
    # contact (v_t dt per step, tens of steps only when the history restarts)
    kv = next(k for k in range(on[0], on[-1] + 1) if seen[k] == ("v", 2))
    ke = next(k for k in range(kv, on[-1] + 1) if seen[k] == ("e", 2))
    assert abs(xi[kv]) > 0 and abs(xi[ke]) > 0
    assert abs(xi[kv - 1]) > 0 and np.sign(xi[kv]) == np.sign(xi[kv - 1])


# ------------------------------------------------------------------------------------------
# 4. two MPI ranks against the reference
# ------------------------------------------------------------------------------------------

def brick_scene(nx=10, ny=6, ov=3e-5, twist=0.03, seed=4):
    """Squares (half side 1 cm, a = 1 mm) in a brick pattern, each overlapping its
    neighbours by about `ov` and turned by up to +-twist (corners on faces, near-parallel
    faces, corners near corners), three walls and the bar: (parts, walls/bar text, box)."""
    rng = np.random.default_rng(seed)
    s = 0.022 - ov
    parts = []
    for j in range(ny):
        for i in range(nx - (j % 2)):
            parts.append((SQUARE, np.array([i * s + 0.5 * s * (j % 2), j * s]),
                          rng.uniform(-twist, twist)))
    e = 0.011 - ov
    xlo, xhi, ylo, ybar = -e, (nx - 1) * s + e, -e, (ny - 1) * s + e
    fix = (f"fix box all bsem/wall xlo {xlo!r} xhi {xhi!r} ylo {ylo!r}\n"
           f"fix bar all bsem/bar y {ybar!r} force -3000.0 mass 0.5 damping 2000.0\n")
    return parts, fix, (xlo - 0.02, xhi + 0.02, ylo - 0.02, 2 * ybar)


def test_two_ranks_match_the_reference(lmp, tmp_path):
    """The brick packing squeezed by the bar (friction, dashpot, local damping, viscous drag,
    walls, the damped bar) on 2 ranks (the box cut at mid-width, contacts across the cut), against
    the reference from the same start over 400 steps."""
    write_shapes(tmp_path)
    parts, fix, box = brick_scene()
    n = 400
    body = fix + f"""fix move all bsem/nve2d damp_local 0.3 damp_viscous 50
run 0
write_contact_dump c0.dump
run {n // 2} pre no post no
write_contact_dump c1.dump
run {n // 2} pre no post no
write_contact_dump c2.dump
"""
    script = lammps_input(parts, box, pair=f"kn {KN} kt {KT} mu {MU} damp_normal 0.2",
                          dt=1e-5, body=body)
    r = lmp.run(script, tmp_path, nprocs=2).check()
    assert "2 by 1 by 1 MPI processor grid" in r.output
    d0 = read_dump(tmp_path / "c0.dump")
    sc = dem.Scene.from_dump(d0, bar=dict(mass=0.5, force=-3000.0, damping=2000.0),
                             damp_local=0.3, damp_normal=0.2, damp_viscous=50.0, dt=1e-5,
                             backend="numba")
    sc.setup()
    compare_rows(d0.contacts, sc.result().contacts, what="c0")
    for name in ("c1.dump", "c2.dump"):
        sc.step(n // 2)
        res = sc.result()
        dk = read_dump(tmp_path / name)
        compare_rows(dk.contacts, res.contacts, floor_m=1e-15, what=name)
        compare_particles(dk, res, sc, what=name)
    P, C = dk.particles, dk.contacts
    x = dict(zip(P["id"], P["x"]))
    mid = 0.5 * (box[0] + box[1])
    cross = sum(1 for i, j in zip(C["id"], C["partner"]) if j > 0 and (x[i] - mid) * (x[j] - mid) < 0)
    assert cross >= 10
    assert set(C["role"]) == {"active", "passive"}
    assert (C["role"][C["partner"] > 0] == "passive").sum() > 100
    # corner-to-corner contacts (v2: found from both vertices, equal keys)
    keys = list(zip(C["id"], C["partner"], C["vertex"], C["edge"]))
    assert len(keys) - len(set(keys)) >= 10
    assert {-1, -2, -3, -5} <= set(C["partner"][C["partner"] < 0])
    assert abs(C["fx"][C["partner"] == -3]).max() > 1.0    # friction on the floor


# ------------------------------------------------------------------------------------------
# 5. fix bsem/nve2d damp_viscous (contact-model.md section 5)
# ------------------------------------------------------------------------------------------

def test_damp_viscous_free_particle_closed_form(lmp, tmp_path):
    """No contact: each half-kick is v += dt/2 (-gamma m v)/m with v before it, so one step
    gives v1 = v0 (1 - gamma dt/2)^2, x1 = x0 + dt v0 (1 - gamma dt/2); the same for omega;
    atom->f and atom->torque stay 0."""
    write_shapes(tmp_path)
    g, dt, n = 50.0, 1e-5, 7
    parts = [(SQUARE, np.array([0.0, 0.0]), 0.2), (DISK, np.array([0.3, 0.0]), 0.0)]
    vel = [(0.3, -0.2, 5.0), (-0.1, 0.4, -3.0)]
    body = (f"fix move all bsem/nve2d damp_local 0.7 damp_viscous {g!r}\nrun {n}\n"
            "write_contact_dump c.dump\n")
    lmp.run(lammps_input(parts, (-0.5, 0.5, -0.5, 0.5), vel=vel, dt=dt, body=body), tmp_path).check()
    P = read_dump(tmp_path / "c.dump").particles
    c = 1 - 0.5 * g * dt
    for k, (vx, vy, w) in enumerate(vel):
        assert P["vx"][k] == pytest.approx(vx * c ** (2 * n), rel=1e-13)
        assert P["vy"][k] == pytest.approx(vy * c ** (2 * n), rel=1e-13)
        assert P["omega"][k] == pytest.approx(w * c ** (2 * n), rel=1e-13)
        drift = dt * sum(c ** (2 * j + 1) for j in range(n))
        assert P["x"][k] == pytest.approx(parts[k][1][0] + vx * drift, rel=1e-13, abs=1e-15)
        assert P["theta"][k] == pytest.approx(parts[k][2] + w * drift, rel=1e-13, abs=1e-15)
    assert np.all(P["fx"] == 0) and np.all(P["fy"] == 0) and np.all(P["torque"] == 0)
