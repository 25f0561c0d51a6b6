"""The core of the LAMMPS plugin against closed forms (docs/contact-model.md): the shape
library, fix bsem/shape, pair_style bsem and fix bsem/nve2d.

Run through the ``lammps`` Python module with the plugin of ``pybsem.lammps_plugin.plugin_path()``
(set ``BSEM_PLUGIN`` to test a fresh build, e.g. ``build/dev/bsemplugin.so``).
"""

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pybsem.lammps_plugin import plugin_path, preload_mpi

REPO = Path(__file__).resolve().parents[1]
KN, KT, MU = 6.0e8, 1.2e7, 0.5
RHO = 2500.0
H = 0.01    # half side of the square core
A_SQ = 0.001    # sphero-radius of the square
R_DISK = 0.02

SHAPES = f"""# test shapes
version 1
shape disk
sphero_radius {R_DISK}
vertices 1
0 0

shape square
sphero_radius {A_SQ}
vertices 4
{-H} {-H}
{H} {-H}
{H} {H}
{-H} {H}
"""


def _rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.fixture(scope="module")
def plugin():
    # only this plugin: no auto-load of another installed copy
    os.environ.pop("LAMMPS_PLUGIN_PATH", None)
    path = plugin_path()
    preload_mpi()
    return path


def new_lammps(plugin):
    from lammps import lammps

    lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    lmp.command(f"plugin load {plugin}")
    return lmp


HEADER = """units si
dimension 2
atom_style sphere
boundary f f p
newton {newton}
comm_modify vel yes
region box block -1 1 -1 1 -0.01 0.01
create_box 1 box
"""


def build(plugin, tmp_path, atoms, pair=f"kn {KN} kt {KT} mu {MU}", dt=1e-6, shapes=SHAPES,
          newton="off", integrate=False, fix_extra="", pair_cmd=True):
    """A LAMMPS instance with `atoms`: dicts x, y, shape, theta, vx, vy, w."""
    sf = tmp_path / "shapes.txt"
    sf.write_text(shapes)
    lmp = new_lammps(plugin)
    lmp.commands_string(HEADER.format(newton=newton))
    for a in atoms:
        lmp.command(f"create_atoms 1 single {float(a['x'])!r} {float(a['y'])!r} 0")
    lmp.command(f"fix shp all bsem/shape {sf} density {RHO} {fix_extra}")
    for k, a in enumerate(atoms, start=1):
        lmp.command(f"set atom {k} i_shape {a['shape']}")
        lmp.command(f"set atom {k} d_theta {float(a.get('theta', 0.0))!r}")
        lmp.command(f"set atom {k} vx {float(a.get('vx', 0.0))!r} vy {float(a.get('vy', 0.0))!r} "
                    f"omega 0 0 {float(a.get('w', 0.0))!r}")
    if pair_cmd:
        lmp.command(f"pair_style bsem {pair}")
        lmp.command("pair_coeff * *")
    lmp.command(f"timestep {dt!r}")
    if integrate:
        lmp.command(f"fix int all bsem/nve2d {integrate if isinstance(integrate, str) else ''}")
    return lmp


def per_atom(lmp, name):
    n = lmp.extract_global("nlocal")
    ids = np.array(lmp.numpy.extract_atom("id")[:n])
    order = np.argsort(ids)
    return np.array(lmp.numpy.extract_atom(name)[:n])[order]


def vertices(x, y, theta, vx, vy):
    c, s = math.cos(theta), math.sin(theta)
    return [(x + (c * a - s * b), y + (s * a + c * b)) for a, b in zip(vx, vy)]


SQ = ([-H, H, H, -H], [-H, -H, H, H])


# ------------------------------------------------------------------------------------------
# shape library (compiled alone: it has no LAMMPS types)
# ------------------------------------------------------------------------------------------

DRIVER = r"""
#include "shape_library.h"
#include <cstdio>
int main(int argc, char **argv) {
  try {
    auto shapes = read_shape_file(argv[1]);
    for (auto &s : shapes) {
      std::printf("%s %d %.17g %.17g %.17g %.17g", s.name.c_str(), s.nvertex, s.sphero_radius,
                  s.area, s.inertia_per_mass, s.bounding_radius);
      for (int k = 0; k < s.nvertex; k++) std::printf(" %.17g %.17g", s.x[k], s.y[k]);
      std::printf("\n");
    }
  } catch (std::exception &e) {
    std::printf("ERROR %s\n", e.what());
    return 1;
  }
  return 0;
}
"""


@pytest.fixture(scope="module")
def shape_tool(tmp_path_factory):
    cxx = shutil.which("c++") or shutil.which("g++")
    if cxx is None:
        pytest.skip("no C++ compiler to build the shape-library driver")
    d = tmp_path_factory.mktemp("shapetool")
    (d / "driver.cpp").write_text(DRIVER)
    exe = d / "shapetool"
    src = REPO / "lammps_plugin"
    subprocess.run([cxx, "-std=c++17", "-O1", f"-I{src}", str(d / "driver.cpp"),
                    str(src / "shape_library.cpp"), "-o", str(exe)], check=True)

    def run(text, tmp):
        f = tmp / "s.txt"
        f.write_text(text)
        out = subprocess.run([str(exe), str(f)], capture_output=True, text=True)
        return out.returncode, out.stdout, f

    return run


def regular_polygon_closed_form(n, rc, a):
    """Area and polar moment (about the centre, unit density) of a regular spheropolygon."""
    phi = 2.0 * math.pi / n
    L = 2.0 * rc * math.sin(phi / 2)
    apo = rc * math.cos(phi / 2)
    a0 = 0.5 * n * rc * rc * math.sin(phi)
    j0 = n * rc**4 / 4.0 * math.sin(phi) * (1.0 - 2.0 / 3.0 * math.sin(phi / 2) ** 2)
    area = a0 + n * L * a + math.pi * a * a
    j_rect = n * (L * a * (L * L + a * a) / 12.0 + L * a * (apo + a / 2) ** 2)
    sect_a = 0.5 * phi * a * a
    rsec = 4.0 * a * math.sin(phi / 2) / (3.0 * phi)
    j_sect = n * (phi * a**4 / 4.0 + sect_a * (rc * rc + 2.0 * rc * rsec))
    return area, j0 + j_rect + j_sect


def test_shape_library_regular_polygon_and_disk_closed_form(shape_tool, tmp_path):
    n, rc, a = 7, 0.018, 0.0013
    ang = [2 * math.pi * k / n + 0.3 for k in range(n)]
    # off-centre on purpose: the reader must centre the shape on its centroid
    verts = "\n".join(f"{0.05 + rc * math.cos(t)!r} {-0.02 + rc * math.sin(t)!r}" for t in ang)
    text = (f"version 1\nshape disk\nsphero_radius 0.02\nvertices 1\n0.3 0.4\n"
            f"shape hept\nsphero_radius {a}\nvertices {n}\n{verts}\n"
            f"shape seg\nsphero_radius 0.002\nvertices 2\n-0.01 0\n0.01 0\n")
    rc_, out, _ = shape_tool(text, tmp_path)
    assert rc_ == 0, out
    rows = [line.split() for line in out.splitlines()]
    disk, hept, seg = rows
    assert disk[:2] == ["disk", "1"]
    assert float(disk[3]) == pytest.approx(math.pi * 0.02**2, rel=1e-15)
    assert float(disk[4]) == pytest.approx(0.5 * 0.02**2, rel=1e-15)
    assert [float(v) for v in disk[6:8]] == [0.0, 0.0]
    area, polar = regular_polygon_closed_form(n, rc, a)
    assert float(hept[3]) == pytest.approx(area, rel=1e-13)
    assert float(hept[4]) == pytest.approx(polar / area, rel=1e-12)
    xy = np.array([float(v) for v in hept[6:]]).reshape(-1, 2)
    assert np.allclose(xy.mean(axis=0), 0.0, atol=1e-15)    # centred on the centroid
    assert float(hept[5]) == pytest.approx(rc + a, rel=1e-12)    # bounding radius
    # rounded segment: area 2 L a + pi a^2, I = rectangle + two half disks
    L, a2 = 0.02, 0.002
    area_s = 2 * L * a2 + math.pi * a2 * a2
    rsec = 4 * a2 / (3 * math.pi)    # half-disk centroid beyond the end point
    j_half = math.pi * a2**4 / 4 + (math.pi * a2 * a2 / 2) * ((L / 2) ** 2 + 2 * (L / 2) * rsec)
    j_s = (L * 2 * a2) * (L * L + 4 * a2 * a2) / 12 + 2 * j_half
    assert float(seg[3]) == pytest.approx(area_s, rel=1e-13)
    assert float(seg[4]) == pytest.approx(j_s / area_s, rel=1e-12)


def test_shape_library_matches_python_shapes(shape_tool, tmp_path):
    from pybsem import shapes as ps

    text = (REPO / "inputs" / "shapes.txt").read_text() if (REPO / "inputs" / "shapes.txt").exists() \
        else ps.format_shape_file(ps.paper_shapes())
    ell = ps.ellipse_polygon(2.0, 1.2e-3, 16, 1e-3, name="ell")
    text = ps.format_shape_file(ps.parse_shape_text(text) + [ell])
    rc_, out, f = shape_tool(text, tmp_path)
    assert rc_ == 0, out
    ref = ps.read_shape_file(f)
    rows = [line.split() for line in out.splitlines()]
    assert len(rows) == len(ref)
    for row, s in zip(rows, ref):
        assert row[0] == s.name and int(row[1]) == s.n_vertices
        assert float(row[3]) == pytest.approx(s.area, rel=1e-13)
        assert float(row[4]) == pytest.approx(s.inertia, rel=1e-12)
        assert float(row[5]) == pytest.approx(s.bounding_radius, rel=1e-13)
        xy = np.array([float(v) for v in row[6:]]).reshape(-1, 2)
        assert np.allclose(xy, s.vertices, rtol=0, atol=1e-15)


def test_shape_library_rejects_non_convex_with_name_and_line(shape_tool, tmp_path):
    text = ("version 1\nshape ok\nsphero_radius 0.001\nvertices 3\n0 0\n1 0\n0 1\n"
            "# a dart\nshape dart\nsphero_radius 0.001\nvertices 4\n0 0\n2 1\n0 0.2\n-2 1\n")
    rc_, out, f = shape_tool(text, tmp_path)
    assert rc_ == 1
    assert f"{f}:9:" in out and "'dart'" in out and "convex" in out
    rc_, out, f = shape_tool("version 1\nshape cw\nsphero_radius 0.001\nvertices 3\n0 0\n0 1\n1 0\n",
                             tmp_path)
    assert rc_ == 1 and ":2:" in out and "'cw'" in out and "clockwise" in out
    rc_, out, _ = shape_tool("version 1\nshape z\nsphero_radius 0\nvertices 1\n0 0\n", tmp_path)
    assert rc_ == 1 and ":3:" in out and "sphero_radius" in out
    rc_, out, _ = shape_tool("version 1\nshape z\nradius 1\n", tmp_path)
    assert rc_ == 1 and ":3:" in out and "unknown keyword 'radius'" in out


# ------------------------------------------------------------------------------------------
# fix bsem/shape
# ------------------------------------------------------------------------------------------


def test_shape_fix_sets_mass_and_radius(plugin, tmp_path):
    lmp = build(plugin, tmp_path, [dict(x=0.0, y=0.0, shape=1), dict(x=0.5, y=0.0, shape=2)],
                fix_extra="thickness 0.5")
    lmp.command("run 0")
    m = per_atom(lmp, "rmass")
    r = per_atom(lmp, "radius")
    a_sq = 4 * H * H + 8 * H * A_SQ + math.pi * A_SQ**2
    assert m[0] == pytest.approx(RHO * math.pi * R_DISK**2 * 0.5, rel=1e-15)
    assert m[1] == pytest.approx(RHO * a_sq * 0.5, rel=1e-14)
    assert r[0] == R_DISK and r[1] == pytest.approx(H * math.sqrt(2) + A_SQ, rel=1e-15)
    lmp.close()


def test_shape_index_out_of_range(plugin, tmp_path):
    lmp = build(plugin, tmp_path, [dict(x=0.0, y=0.0, shape=1), dict(x=0.5, y=0.0, shape=3)])
    with pytest.raises(Exception, match=r"Atom 2 has i_shape 3.*2 shape\(s\)"):
        lmp.command("run 0")
    lmp.close()
    lmp = build(plugin, tmp_path, [dict(x=0.0, y=0.0, shape=1), dict(x=0.5, y=0.0, shape=0)])
    with pytest.raises(Exception, match=r"Atom 2 has i_shape 0"):
        lmp.command("run 0")
    lmp.close()


def test_shape_fix_reports_bad_file(plugin, tmp_path):
    bad = "version 1\nshape dart\nsphero_radius 0.001\nvertices 4\n0 0\n2 1\n0 0.2\n-2 1\n"
    with pytest.raises(Exception, match=r"shapes.txt:2: shape 'dart'.*not strictly convex"):
        build(plugin, tmp_path, [dict(x=0.0, y=0.0, shape=1)], shapes=bad)


# ------------------------------------------------------------------------------------------
# pair_style bsem: closed forms
# ------------------------------------------------------------------------------------------


def test_two_disks_normal_force_along_line_of_centres(plugin, tmp_path):
    delta, ang = 3e-4, 0.7
    d = 2 * R_DISK - delta
    p2 = (d * math.cos(ang), d * math.sin(ang))
    lmp = build(plugin, tmp_path, [dict(x=0.0, y=0.0, shape=1), dict(x=p2[0], y=p2[1], shape=1)])
    lmp.command("run 0")
    f, t = per_atom(lmp, "f"), per_atom(lmp, "torque")
    dd = math.hypot(*p2)
    n = np.array(p2) / dd
    expect = -KN * (2 * R_DISK - dd) * n    # on disk 1 (lower id), pushed away from disk 2
    assert _rel(f[0, :2], expect) < 1e-13
    assert np.array_equal(f[1, :2], -f[0, :2])    # exactly opposite
    assert np.all(np.abs(t[:, 2]) < 1e-15 * np.abs(expect).max())    # r parallel to F
    lmp.close()


def test_square_vertex_on_edge_force_and_torque(plugin, tmp_path):
    # a diamond (square at 45 deg) pokes its vertex 1 into the left edge of a square
    gap, yo = 0.0015, 0.004
    th = math.pi / 4
    sA = (-H - H * math.sqrt(2) - gap, yo)
    lmp = build(plugin, tmp_path, [dict(x=sA[0], y=sA[1], shape=2, theta=th),
                                   dict(x=0.0, y=0.0, shape=2)])
    lmp.command("run 0")
    f, t = per_atom(lmp, "f"), per_atom(lmp, "torque")
    X = np.array(vertices(sA[0], sA[1], th, *SQ)[1])
    Y = np.array([-H, X[1]])    # its projection on the edge x = -H
    dist = np.linalg.norm(Y - X)
    delta = 2 * A_SQ - dist
    u = (Y - X) / dist
    p = X + (A_SQ - delta / 2) * u
    F = KN * delta * (-u)
    assert _rel(f[0, :2], F) < 1e-12 and np.array_equal(f[1, :2], -f[0, :2])
    rA, rB = p - np.array(sA), p
    tauA = rA[0] * F[1] - rA[1] * F[0]
    tauB = rB[0] * (-F[1]) - rB[1] * (-F[0])
    assert t[0, 2] == pytest.approx(tauA, rel=1e-10, abs=1e-12 * abs(tauB))
    assert t[1, 2] == pytest.approx(tauB, rel=1e-10)
    assert abs(tauB) > 1.0    # the offset yo gives a real torque
    lmp.close()


def test_corner_corner_contact_counted_twice(plugin, tmp_path):
    """Contact model v2: a mutual corner is found from both vertices (no deduplication), two
    identical contacts (v2's price for a continuous, conservative model)."""
    delta = 4e-4
    g = (2 * A_SQ - delta) / math.sqrt(2)    # corner to corner distance 2a - delta
    s = 2 * H + g
    lmp = build(plugin, tmp_path, [dict(x=0.0, y=0.0, shape=2), dict(x=s, y=s, shape=2)])
    lmp.command("run 0")
    f = per_atom(lmp, "f")
    d = math.hypot(s - 2 * H, s - 2 * H)
    expect = -2 * KN * (2 * A_SQ - d) / math.sqrt(2) * np.array([1.0, 1.0])
    assert _rel(f[0, :2], expect) < 1e-12    # twice: vertex 2 of 1 and vertex 0 of 2
    assert np.array_equal(f[1, :2], -f[0, :2])
    lmp.close()


def test_parallel_edges_give_two_contacts(plugin, tmp_path):
    delta, yo = 5e-4, 0.005
    s = 2 * H + 2 * A_SQ - delta
    lmp = build(plugin, tmp_path, [dict(x=0.0, y=0.0, shape=2), dict(x=s, y=yo, shape=2)])
    lmp.command("run 0")
    f, t = per_atom(lmp, "f"), per_atom(lmp, "torque")
    # vertex (H, H) of 1 on the left edge of 2, vertex (s-H, yo-H) of 2 on the right edge of
    # 1: two vertex-edge contacts, each kn delta along x, at heights H and yo - H
    dn = s - 2 * H
    F = KN * (2 * A_SQ - dn)
    assert f[0, 0] == pytest.approx(-2 * F, rel=1e-12) and abs(f[0, 1]) < 1e-9 * F
    assert np.array_equal(f[1, :2], -f[0, :2])
    # torque on 1: -r_y F_x summed = H F + (yo - H) F = yo F
    assert t[0, 2] == pytest.approx(yo * F, rel=1e-9)
    lmp.close()


def test_friction_first_step_history_and_coulomb_cap(plugin, tmp_path):
    delta, vy = 1e-3, 0.1
    d = 2 * R_DISK - delta
    dt = 1e-6
    lmp = build(plugin, tmp_path, [dict(x=0.0, y=0.0, shape=1), dict(x=d, y=0.0, shape=1, vy=vy)],
                dt=dt)
    lmp.command("run 0")    # setup: the history is read, not advanced
    assert per_atom(lmp, "f")[0, 1] == 0.0
    lmp.command("run 1")    # no integrator: positions and velocities stay
    f, t = per_atom(lmp, "f"), per_atom(lmp, "torque")
    # N on disk 1 = (-1, 0), T = (0, -1), v_t = (v1 - v2) . T = vy: F_t = -kt vy dt along T
    ft = KT * vy * dt
    assert f[0, 1] == pytest.approx(ft, rel=1e-12)
    assert f[0, 0] == pytest.approx(-KN * delta, rel=1e-12)
    assert t[0, 2] == pytest.approx((R_DISK - delta / 2) * ft, rel=1e-12)
    assert t[1, 2] == pytest.approx((R_DISK - delta / 2) * ft, rel=1e-12)
    lmp.command("run 2")    # xi accumulates: three evaluations beyond setups
    assert per_atom(lmp, "f")[0, 1] == pytest.approx(3 * ft, rel=1e-12)
    hist = per_atom(lmp, "d2_bsem_history")
    assert hist[0, 0] == 2 and hist[1, 0] == 1 and hist[0, 3] == hist[1, 3]
    assert hist[0, 5] == 0.0    # one slot used
    # Coulomb cap: |F_t| <= mu kn delta
    lmp.command("set atom 2 vy 1e5")
    lmp.command("run 1")
    assert per_atom(lmp, "f")[0, 1] == pytest.approx(MU * KN * delta, rel=1e-12)
    assert per_atom(lmp, "d2_bsem_history")[0, 3] == pytest.approx(MU * KN * delta / KT, rel=1e-12)
    # separated: the history is forgotten
    lmp.command("set atom 2 x 0.5")
    lmp.command("run 1")
    assert np.all(per_atom(lmp, "d2_bsem_history") == 0.0)
    lmp.close()


def test_frictionless_keeps_no_history(plugin, tmp_path):
    d = 2 * R_DISK - 1e-3
    for pair in (f"kn {KN} kt {KT} mu 0", f"kn {KN} kt 0 mu 0.5"):
        lmp = build(plugin, tmp_path, [dict(x=0.0, y=0.0, shape=1),
                                       dict(x=d, y=0.0, shape=1, vy=0.1)], pair=pair)
        lmp.command("run 3")
        assert per_atom(lmp, "f")[0, 1] == 0.0
        assert np.all(per_atom(lmp, "d2_bsem_history") == 0.0)
        lmp.close()


def test_normal_damping(plugin, tmp_path):
    delta, vx, zeta = 1e-3, -0.01, 0.3
    d = 2 * R_DISK - delta
    lmp = build(plugin, tmp_path, [dict(x=0.0, y=0.0, shape=1), dict(x=d, y=0.0, shape=1, vx=vx)],
                pair=f"kn {KN} kt {KT} mu {MU} damp_normal {zeta}")
    lmp.command("run 0")
    m = per_atom(lmp, "rmass")[0]
    cn = 2 * zeta * math.sqrt(KN * m / 2)
    vn = (0 - vx) * -1.0    # (v1 - v2) . N, N = (-1, 0): approaching
    assert per_atom(lmp, "f")[0, 0] == pytest.approx(-(KN * delta - cn * vn), rel=1e-12)
    lmp.close()


def test_newton_third_law_exact_polygon_pair(plugin, tmp_path):
    rng = np.random.default_rng(3)
    for _ in range(5):
        th1, th2 = rng.uniform(0, 2 * math.pi, 2)
        # 2's leftmost vertex faces 1's rightmost one, 2a - 3e-4 apart in x: touching
        right = max(vertices(0.0, 0.0, th1, *SQ))
        left = min(vertices(0.0, 0.0, th2, *SQ))
        x2 = right[0] - left[0] + 2 * A_SQ - 3e-4
        yo = right[1] - left[1] + rng.uniform(-5e-4, 5e-4)
        lmp = build(plugin, tmp_path, [dict(x=0.0, y=0.0, shape=2, theta=th1, vx=0.01, w=0.3),
                                       dict(x=x2, y=yo, shape=2, theta=th2, vy=-0.02)])
        lmp.command("run 3")
        f = per_atom(lmp, "f")
        assert np.any(f[0] != 0.0)
        assert np.array_equal(f[1], -f[0])
        lmp.close()


# ------------------------------------------------------------------------------------------
# fix bsem/nve2d
# ------------------------------------------------------------------------------------------


def test_nve2d_velocity_verlet_and_local_damping(plugin, tmp_path):
    delta, dt, alpha = 1e-3, 1e-6, 0.4
    d = 2 * R_DISK - delta
    for damp in (0.0, alpha):
        lmp = build(plugin, tmp_path, [dict(x=0.0, y=0.0, shape=1, w=2.0),
                                       dict(x=d, y=0.0, shape=1)],
                    pair=f"kn {KN} kt 0 mu 0", dt=dt, integrate=f"damp_local {damp}")
        m = RHO * math.pi * R_DISK**2
        lmp.command("run 1")
        # by hand, disk 2 (pushed to +x): v starts at 0, so sign(v) = 0 in the first half kick
        F0 = KN * delta
        vh = 0.5 * dt * F0 / m
        x1 = d + dt * vh
        gap = x1 - (0.0 - dt * vh)
        F1 = KN * (2 * R_DISK - gap)
        v1 = vh + 0.5 * dt * (F1 - damp * abs(F1)) / m
        x = per_atom(lmp, "x")
        v = per_atom(lmp, "v")
        assert x[1, 0] == pytest.approx(x1, rel=1e-15)
        assert v[1, 0] == pytest.approx(v1, rel=1e-13)
        assert v[0, 0] == pytest.approx(-v1, rel=1e-13)
        assert per_atom(lmp, "f")[1, 0] == pytest.approx(F1, rel=1e-12)    # undamped in atom->f
        # a free spin: theta += dt omega, omega unchanged (no torque)
        assert per_atom(lmp, "d_theta")[0] == pytest.approx(2.0 * dt, rel=1e-15)
        assert per_atom(lmp, "omega")[0, 2] == 2.0
        lmp.close()


def test_elastic_energy_and_conservation_in_a_collision(plugin, tmp_path):
    # head-on collision of two disks, no damping: the spring energy is E_pair and the
    # total energy (kinetic + E_pair) is conserved by velocity-Verlet up to O(dt^2)
    v0, dt = 0.5, 1e-6
    lmp = build(plugin, tmp_path, [dict(x=0.0, y=0.0, shape=1, vx=v0),
                                   dict(x=2 * R_DISK + 1e-5, y=0.0, shape=1, vx=-v0)],
                pair=f"kn {KN} kt {KT} mu {MU}", dt=dt, integrate=True)
    lmp.command("thermo_style custom step pe")
    m = RHO * math.pi * R_DISK**2
    ke0 = m * v0 * v0
    emax, etot = 0.0, []
    for _ in range(40):
        lmp.command("run 10 post no")
        pe = lmp.get_thermo("pe")
        ke = float(np.sum(0.5 * per_atom(lmp, "rmass") * np.sum(per_atom(lmp, "v") ** 2, axis=1)))
        emax = max(emax, pe)
        etot.append(pe + ke)
        x = per_atom(lmp, "x")
        delta = 2 * R_DISK - (x[1, 0] - x[0, 0])
        if delta > 0:
            assert pe == pytest.approx(0.5 * KN * delta * delta, rel=1e-9)
    assert emax > 0.5 * ke0    # the spring took most of the energy at some point
    assert np.allclose(etot, ke0, rtol=1e-4)    # (omega dt)^2 / 8 = 5e-5 here
    v = per_atom(lmp, "v")
    assert v[0, 0] == pytest.approx(-v0, rel=1e-4) and v[1, 0] == pytest.approx(v0, rel=1e-4)
    lmp.close()


def test_nve2d_deferred_second_kick_is_exact(plugin, tmp_path):
    # The second half-kick waits for the next step's pass when nothing reads v in between.
    # Oracle: the same run with an output at every step (thermo 1 and an end_of_step fix
    # every step: never deferred). Without outputs (thermo 0) the final state, and what an
    # end_of_step fix due every 7 steps reads (the kinetic energy), must be bitwise the same.
    rng = np.random.default_rng(3)
    n, sp = 16, 0.0405
    pos = np.array([[(k % 4) * sp, (k // 4) * sp] for k in range(n)]) + rng.uniform(-1e-3, 1e-3, (n, 2))
    atoms = [dict(x=pos[k, 0], y=pos[k, 1], shape=1 + k % 2, theta=rng.uniform(0, 6.3),
                  vx=-2.0 * (pos[k, 0] - 0.06), vy=-2.0 * (pos[k, 1] - 0.06), w=rng.normal(0, 2))
             for k in range(n)]
    states, ke = {}, {}
    for name, every in (("each", 1), ("deferred", 7)):
        lmp = build(plugin, tmp_path, atoms, pair=f"kn {KN} kt {KT} mu {MU} damp_normal 0.2",
                    dt=2e-6, integrate="damp_local 0.3")
        lmp.command("neighbor 0.005 bin")
        lmp.command("compute k all ke")
        rec = tmp_path / f"ke_{name}.txt"
        lmp.command(f"fix rec all ave/time {every} 1 {every} c_k file {rec} format ' %.17g'")
        lmp.command(f"thermo {1 if every == 1 else 0}")
        lmp.command("run 300")
        lmp.command("run 50 pre no post no")
        states[name] = [per_atom(lmp, q).copy() for q in ("x", "v", "omega", "d_theta", "f", "torque")]
        rows = [ln.split() for ln in rec.read_text().splitlines() if not ln.startswith("#")]
        ke[name] = {int(r[0]): r[1] for r in rows}
        lmp.close()
    for a, b in zip(states["each"], states["deferred"]):
        assert np.array_equal(a, b)
    assert np.any(states["each"][1] != 0.0)
    due = sorted(ke["deferred"])
    assert len(due) == 51 and due[:2] == [0, 7]    # the setup, then every 7 steps
    assert all(ke["deferred"][s] == ke["each"][s] for s in due)


# ------------------------------------------------------------------------------------------
# error cases
# ------------------------------------------------------------------------------------------


def test_unknown_keyword_and_bad_value(plugin, tmp_path):
    lmp = build(plugin, tmp_path, [dict(x=0.0, y=0.0, shape=1)], pair_cmd=False)
    with pytest.raises(Exception, match="unknown keyword kappa"):
        lmp.command("pair_style bsem kn 1e8 kappa 3")
    with pytest.raises(Exception, match="kn must be > 0"):
        lmp.command("pair_style bsem kn -1")
    with pytest.raises(Exception, match="Expected floating point"):
        lmp.command("pair_style bsem mu abc")
    with pytest.raises(Exception, match="unknown keyword damp"):
        lmp.command("fix int all bsem/nve2d damp 0.1")
    lmp.close()


def test_history_slot_overflow_names_atom_and_count(plugin, tmp_path):
    d = 2 * R_DISK - 1e-3
    atoms = [dict(x=0.0, y=0.0, shape=1), dict(x=d, y=0.0, shape=1, vy=0.1),
             dict(x=-d, y=0.0, shape=1, vy=0.1)]
    lmp = build(plugin, tmp_path, atoms, fix_extra="history_slots 1")
    with pytest.raises(Exception, match=r"Atom 1 has more than 1 contacts with tangential "
                                        r"history: raise history_slots of fix bsem/shape"):
        lmp.command("run 0")
    lmp.close()


def test_time_step_above_stable_limit(plugin, tmp_path):
    lmp = build(plugin, tmp_path, [dict(x=0.0, y=0.0, shape=1)], dt=1e-4)
    m = RHO * math.pi * R_DISK**2
    limit = 0.2 * 2 * math.sqrt(m / KN)
    assert 1e-4 > limit
    with pytest.raises(Exception, match=r"dt = 0.0001 s exceeds") as exc:
        lmp.command("run 0")
    assert "3.14159" in str(exc.value) and "6e+08" in str(exc.value)
    lmp.close()


def test_newton_on_refused(plugin, tmp_path):
    lmp = build(plugin, tmp_path, [dict(x=0.0, y=0.0, shape=1)], newton="on")
    with pytest.raises(Exception, match="requires newton off"):
        lmp.command("run 0")
    lmp.close()


def test_vertex_inside_core_is_an_error(plugin, tmp_path):
    lmp = build(plugin, tmp_path, [dict(x=0.0, y=0.0, shape=2), dict(x=0.012, y=0.005, shape=2)])
    with pytest.raises(Exception, match=r"vertex \d of particle \d inside the core of particle \d: "
                                        "time step too large or kn too small"):
        lmp.command("run 0")
    lmp.close()


# ------------------------------------------------------------------------------------------
# lmp binary: the once-per-run warning, two ranks
# ------------------------------------------------------------------------------------------


def _lmp_binary():
    import lammps

    return os.path.join(os.path.dirname(lammps.__file__), "lmp")


def _run_lmp(plugin, tmp_path, text, nproc=1):
    (tmp_path / "in.test").write_text(f"plugin load {plugin}\n" + text)
    env = dict(os.environ)
    env.pop("LAMMPS_PLUGIN_PATH", None)
    libdir = os.path.join(sys.prefix, "lib")
    env["LD_LIBRARY_PATH"] = libdir + os.pathsep + env.get("LD_LIBRARY_PATH", "")
    cmd = [_lmp_binary(), "-in", "in.test", "-log", "none", "-nocite"]
    if nproc > 1:
        cmd = ["mpiexec", "-n", str(nproc)] + cmd
    return subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)


def _deck(atoms, run="run 0"):
    lines = [HEADER.format(newton="off")]
    for a in atoms:
        lines.append(f"create_atoms 1 single {a[0]!r} {a[1]!r} 0")
    lines.append(f"fix shp all bsem/shape shapes.txt density {RHO}")
    for k, a in enumerate(atoms, start=1):
        lines.append(f"set atom {k} i_shape {a[2]} d_theta {a[3]!r}")
    lines.append(f"pair_style bsem kn {KN} kt {KT} mu {MU}")
    lines.append("pair_coeff * *\ntimestep 1e-6\nfix int all bsem/nve2d")
    lines.append("dump d all custom 1 forces.txt id fx fy tqz\n"
                 "dump_modify d format float %.17g sort id")
    lines.append(run)
    return "\n".join(lines) + "\n"


def _read_forces(path):
    blocks, cur = [], None
    for line in Path(path).read_text().splitlines():
        if line.startswith("ITEM: ATOMS"):
            cur = []
            blocks.append(cur)
        elif cur is not None and line and not line.startswith("ITEM"):
            cur.append([float(v) for v in line.split()])
        elif line.startswith("ITEM"):
            cur = None
    return [np.array(b) for b in blocks]


def test_extreme_overlap_warns_once_per_run(plugin, tmp_path):
    (tmp_path / "shapes.txt").write_text(SHAPES)
    out = _run_lmp(plugin, tmp_path, _deck([(0.0, 0.0, 1, 0.0), (0.0295, 0.0, 2, 0.0)],
                                           run="run 3\nrun 2"))
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    # the disk (a = 0.02) on the square's edge (a = 0.001): delta = 0.0015 > min(a1, a2)
    assert text.count("overlap beyond the smaller sphero-radius") == 2    # once per run
    assert "4 contact evaluation(s) this run" in text    # setup + 3 steps
    assert "largest delta/a" in text


@pytest.mark.skipif(shutil.which("mpiexec") is None, reason="no mpiexec")
def test_two_ranks_forces_exactly_opposite_across_the_boundary(plugin, tmp_path):
    (tmp_path / "shapes.txt").write_text(SHAPES)
    # the 2 x 1 grid splits the box at x = 0: each particle is a ghost on the other rank
    atoms = [(-0.0112, 0.003, 2, 0.05), (0.0112, -0.002, 2, -0.04)]
    out = _run_lmp(plugin, tmp_path, _deck(atoms, run="run 20"), nproc=2)
    assert out.returncode == 0, out.stdout + out.stderr
    blocks = _read_forces(tmp_path / "forces.txt")
    assert len(blocks) == 21
    nonzero = 0
    for b in blocks:
        assert np.array_equal(b[1, 1:3], -b[0, 1:3])
        nonzero += bool(np.any(b[0, 1:3] != 0.0))
    assert nonzero > 10


# ------------------------------------------------------------------------------------------
# restart: the pair settings and the history come back
# ------------------------------------------------------------------------------------------


def test_restart_continues_exactly(plugin, tmp_path):
    d = 2 * R_DISK - 1e-3
    atoms = [dict(x=0.0, y=0.0, shape=1, vy=-0.05), dict(x=d, y=0.0, shape=1, vy=0.05, w=1.0),
             dict(x=0.0, y=-0.0405, shape=2, theta=0.2)]
    lmp = build(plugin, tmp_path, atoms, pair=f"kn {KN} kt {KT} mu {MU} damp_normal 0.25",
                integrate="damp_local 0.3")
    lmp.command("run 10")
    lmp.command(f"write_restart {tmp_path / 'r.bin'}")
    hist0 = per_atom(lmp, "d2_bsem_history")
    assert np.any(hist0[:, 3] != 0.0)
    lmp.command("run 10")
    x_ref, f_ref = per_atom(lmp, "x"), per_atom(lmp, "f")
    lmp.close()

    lmp = new_lammps(plugin)
    lmp.command("newton off")
    lmp.command(f"read_restart {tmp_path / 'r.bin'}")
    lmp.command(f"fix shp all bsem/shape {tmp_path / 'shapes.txt'} density {RHO}")
    # no pair_style: it comes from the restart file
    assert lmp.extract_global("dt") == 1e-6
    lmp.command("comm_modify vel yes")
    lmp.command("fix int all bsem/nve2d damp_local 0.3")
    lmp.command("run 0")
    assert np.array_equal(per_atom(lmp, "d2_bsem_history")[:, :10], hist0[:, :10])
    lmp.command("run 10")
    assert np.array_equal(per_atom(lmp, "x"), x_ref)
    assert np.array_equal(per_atom(lmp, "f"), f_ref)
    lmp.close()

    # the history array keeps its width: another history_slots is refused
    lmp = new_lammps(plugin)
    lmp.command("newton off")
    lmp.command(f"read_restart {tmp_path / 'r.bin'}")
    with pytest.raises(Exception, match=r"history_slots 30 differs from the restart file's 24"):
        lmp.command(f"fix shp all bsem/shape {tmp_path / 'shapes.txt'} density {RHO} "
                    "history_slots 30")
    lmp.close()


# ------------------------------------------------------------------------------------------
# against the independent reference DEM (pybsem.dem, contact model v2 rules: its default)
# ------------------------------------------------------------------------------------------


def test_packing_matches_reference_dem(plugin, tmp_path):
    from pybsem import dem
    from pybsem import shapes as ps

    rng = np.random.default_rng(7)
    shapes = [ps.disk(0.02, name="disk"), ps.regular_polygon(8, 4 * math.pi * 1e-4, 1e-3, name="oct"),
              ps.make_shape("seg", [[-0.015, 0.0], [0.015, 0.0]], 0.004)]
    ps.write_shape_file(tmp_path / "mixed.txt", shapes)
    n, sp = 25, 0.0405
    pos = np.array([[(k % 5) * sp, (k // 5) * sp] for k in range(n)]) + rng.uniform(-1e-3, 1e-3, (n, 2))
    shp = rng.integers(0, 3, n)
    th = rng.uniform(0, 2 * math.pi, n)
    vel = -2.0 * (pos - pos.mean(axis=0)) + rng.normal(0, 0.02, (n, 2))
    om = rng.normal(0, 2.0, n)
    kn, kt, mu, zeta, alpha, dt = 6e8, 1.2e7, 0.5, 0.2, 0.3, 2e-6
    sc = dem.Scene(shapes, shp, pos, th, velocity=vel, omega=om, kn=kn, kt=kt, mu=mu,
                   damp_normal=zeta, damp_local=alpha, dt=dt, backend="numpy")
    atoms = [dict(x=pos[k, 0], y=pos[k, 1], shape=int(shp[k]) + 1, theta=th[k], vx=vel[k, 0],
                  vy=vel[k, 1], w=om[k]) for k in range(n)]
    lmp = build(plugin, tmp_path, atoms, pair=f"kn {kn} kt {kt} mu {mu} damp_normal {zeta}",
                dt=dt, shapes=(tmp_path / "mixed.txt").read_text(),
                integrate=f"damp_local {alpha}", fix_extra="history_slots 40")
    lmp.command("neighbor 0.005 bin")
    lmp.command("neigh_modify delay 0 every 1 check yes")
    lmp.command("run 0")
    sc.setup()
    r = sc.result()
    assert len(r.contacts) > 10
    assert _rel(per_atom(lmp, "f")[:, :2], r.force) < 1e-12
    ncontacts = 0
    for _ in range(3):
        sc.step(100)
        lmp.command("run 100 pre no post no")    # pre no: no re-evaluation at a new setup
        r = sc.result()
        ncontacts += len(r.contacts)
        assert _rel(per_atom(lmp, "x")[:, :2], sc.positions) < 1e-13
        assert _rel(per_atom(lmp, "d_theta"), sc.theta) < 1e-12
        if len(r.contacts):
            assert _rel(per_atom(lmp, "f")[:, :2], r.force) < 1e-10
            assert _rel(per_atom(lmp, "torque")[:, 2], r.torque) < 1e-10
    assert ncontacts > 0
    lmp.close()
