"""inputs/uniaxial.in (the paper's section 4 test) runs to the quasi-static state and writes
a valid contact dump: octagons, the default (about 1 s on one core)."""

import numpy as np
import pytest

from conftest import REPO
from pybsem.dump import read_dump


@pytest.mark.parametrize("shape", ["octagon", "disk"])
def test_uniaxial_reaches_quasistatic(lmp, tmp_path, shape):
    out = tmp_path / "out"
    r = lmp.run(f"include {REPO / 'inputs' / 'uniaxial.in'}\n", tmp_path,
                variables={"shape": shape, "out": out, "shapes": REPO / "inputs" / "shapes.txt"},
                timeout=600).check()
    assert f"uniaxial.in: contact dump written to {out}/uniaxial_{shape}.dump" in r.output
    d = read_dump(out / f"uniaxial_{shape}.dump")
    assert d.quasistatic["flag"] == 1
    assert d.quasistatic["max_force"] <= 1e-6 * 1e-3 * 6e8
    assert d.quasistatic["max_velocity"] <= 1e-4 and d.quasistatic["max_omega"] <= 1e-4
    assert d.material["kn"] == 6e8 and d.material["kt"] == 1.2e7 and d.material["mu"] == 0.5
    assert d.material["density"] == 2500 and d.material["thickness"] == 1
    assert sorted(d.walls) == [-5, -3, -2, -1]
    assert len(d.particles["id"]) == 24
    idx = {"disk": 1, "dodecagon": 2, "decagon": 3, "octagon": 4}[shape]
    assert set(d.particles["shape"]) == {idx}
    C = d.contacts
    # the bar carries Fy: its rows' forces on the particles sum to -2e5 N
    bar = C["partner"] == -5
    assert C["fy"][bar].sum() == pytest.approx(-2e5, rel=1e-5)
    bottom = C["partner"] == -3
    assert C["fy"][bottom].sum() == pytest.approx(2e5, rel=0.01)
    # every particle's force balance (eq. 30) from the dump's own rows
    fx = np.zeros(24)
    fy = np.zeros(24)
    pos = {int(i): k for k, i in enumerate(d.particles["id"])}
    for i, a, b in zip(C["id"], C["fx"], C["fy"]):
        fx[pos[int(i)]] += a
        fy[pos[int(i)]] += b
    assert np.hypot(fx, fy).max() <= 0.6


def test_uniaxial_octagons_same_packing_on_two_ranks(lmp, tmp_path):
    """The orientations are drawn the same way on any number of ranks, so 1 and 2 ranks
    end in the same packing: same contact rows, forces equal to the round-off that grows
    over a chaotic run of a few thousand steps."""
    dumps = []
    for n in (1, 2):
        out = tmp_path / f"out{n}"
        lmp.run(f"include {REPO / 'inputs' / 'uniaxial.in'}\n", tmp_path, nprocs=n,
                name=f"in.uni{n}",
                variables={"shape": "octagon", "out": out,
                           "shapes": REPO / "inputs" / "shapes.txt"}, timeout=600).check()
        dumps.append(read_dump(out / "uniaxial_octagon.dump"))
    a, b = dumps
    assert a.quasistatic["flag"] == 1 and b.quasistatic["flag"] == 1
    np.testing.assert_allclose(a.particles["theta"], b.particles["theta"], rtol=0, atol=1e-6)
    for key in ("id", "partner", "vertex", "edge"):
        assert np.array_equal(a.contacts[key], b.contacts[key]), key
    assert list(a.contacts["role"]) == list(b.contacts["role"])
    fa = np.c_[a.contacts["fx"], a.contacts["fy"]]
    fb = np.c_[b.contacts["fx"], b.contacts["fy"]]
    assert np.abs(fa - fb).max() <= 1e-5 * np.abs(fa).max()


def test_uniaxial_parameters_are_overridden_with_var(lmp, tmp_path):
    """Every parameter is an index-style variable: `-var dt 5e-6 -var kn 3e8` is used, not
    refused ("Cannot redefine variable"). Read back from LAMMPS' own report of the time step,
    the thermo time column and the dump's TIMESTEP line and MATERIAL section."""
    out = tmp_path / "out"
    r = lmp.run(f"include {REPO / 'inputs' / 'uniaxial.in'}\n", tmp_path,
                variables={"out": out, "shapes": REPO / "inputs" / "shapes.txt", "dt": "5e-6",
                           "kn": "3e8", "mu": "0.4", "nthermo": "1000"}, timeout=600).check()
    assert "Time step     : 5e-06" in r.output
    d = read_dump(out / "uniaxial_octagon.dump")
    assert d.quasistatic["flag"] == 1 and d.timestep > 0
    assert d.time == pytest.approx(d.timestep * 5e-6, rel=1e-12)
    assert d.material["kn"] == 3e8 and d.material["mu"] == 0.4 and d.material["kt"] == 1.2e7
    # the thermo lines (step, time, ...) every 1000 steps: time = step * dt
    rows = [ln.split() for ln in r.output.splitlines()
            if ln.split()[:1] and ln.split()[0].isdigit() and len(ln.split()) == 14]
    assert [int(x[0]) for x in rows[:3]] == [0, 1000, 2000]
    for x in rows:
        assert float(x[1]) == pytest.approx(int(x[0]) * 5e-6, rel=1e-5)


def test_uniaxial_bigger_scene(lmp, tmp_path):
    """-var nlayer 6 -var nx 20: 120 particles in six hex layers reach the quasi-static
    criteria; the dump holds every particle, the bar carries Fy."""
    out = tmp_path / "out"
    r = lmp.run(f"include {REPO / 'inputs' / 'uniaxial.in'}\n", tmp_path,
                variables={"out": out, "shapes": REPO / "inputs" / "shapes.txt", "nlayer": 6,
                           "nx": 20}, timeout=900).check()
    assert "(120 particles," in r.output
    d = read_dump(out / "uniaxial_octagon.dump")
    assert d.quasistatic["flag"] == 1
    assert sorted(d.particles["id"]) == list(range(1, 121))
    # six layers: the particles started on six rows (y = s/2 + row * s sqrt(3)/2)
    s = 2 * 0.021 + 0.001
    assert d.walls[-5][0] == "bar" and d.walls[-5][1] < s + 5 * s * np.sqrt(3) / 2
    C = d.contacts
    assert C["fy"][C["partner"] == -5].sum() == pytest.approx(-2e5, rel=1e-5)
    assert C["fy"][C["partner"] == -3].sum() == pytest.approx(2e5, rel=0.01)


def test_uniaxial_big_scales_the_bar(lmp, tmp_path):
    """inputs/uniaxial_big.in at a small size (nx 24, nlayer 5: 120 particles): the bar's
    force, mass and damping are uniaxial.in's times nx / 8, so the bar carries 3 x 2e5 N,
    and the packing reaches the criteria."""
    out = tmp_path / "out"
    r = lmp.run(f"variable uniaxial index {REPO / 'inputs' / 'uniaxial.in'}\n"
                f"include {REPO / 'inputs' / 'uniaxial_big.in'}\n", tmp_path,
                variables={"out": out, "shapes": REPO / "inputs" / "shapes.txt", "nlayer": 5,
                           "nx": 24}, timeout=900).check()
    assert "(120 particles," in r.output
    d = read_dump(out / "uniaxial_octagon.dump")
    assert d.quasistatic["flag"] == 1
    assert len(d.particles["id"]) == 120
    C = d.contacts
    assert C["fy"][C["partner"] == -5].sum() == pytest.approx(-6e5, rel=1e-5)
    assert C["fy"][C["partner"] == -3].sum() == pytest.approx(6e5, rel=0.01)


@pytest.mark.parametrize("layout", ["hex", "square"])
def test_uniaxial_lattice_sites_are_the_loop_sites(lmp, tmp_path, layout):
    """-var sites lattice (one create_atoms, for big packings) puts the particles on the
    sites of the default loop; the orientations (a hash of the position) lie in [0, 2 pi)
    and differ from site to site."""
    pos = {}
    for sites in ("loop", "lattice"):
        out = tmp_path / sites
        lmp.run(f"include {REPO / 'inputs' / 'uniaxial.in'}\n", tmp_path, name=f"in.{sites}",
                variables={"out": out, "shapes": REPO / "inputs" / "shapes.txt", "nx": 7,
                           "nlayer": 4, "layout": layout, "sites": sites, "maxsteps": 0},
                timeout=300).check()
        d = read_dump(out / "uniaxial_octagon.dump")
        p = np.c_[d.particles["x"], d.particles["y"]]
        pos[sites] = p[np.lexsort(p.T[::-1])]
        theta = d.particles["theta"]
    assert len(pos["loop"]) == len(pos["lattice"]) == 28
    np.testing.assert_allclose(pos["lattice"], pos["loop"], rtol=0, atol=1e-12)
    assert theta.min() >= 0 and theta.max() < 2 * np.pi and len(set(np.round(theta, 9))) == 28
