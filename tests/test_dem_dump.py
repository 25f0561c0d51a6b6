"""pybsem.dem: contact dumps written with pybsem.dump (dump-format.md), read back."""

import math

import numpy as np
import pytest

from pybsem.dem import Scene, uniaxial_scene
from pybsem.dump import read_dump
from pybsem.shapes import disk, regular_polygon


@pytest.fixture(scope="module")
def packed():
    shapes = [disk(0.02), regular_polygon(8, 4e-4 * math.pi, 1e-3, "octagon")]
    sc = uniaxial_scene(shapes, n_per_layer=3, layers=2, seed=3, gap=-0.03, mu=0.5,
                        arrangement="square", damp_normal=0.0)
    sc.velocity = np.random.default_rng(0).normal(0, 0.3, (sc.n, 2))
    sc.step(4000)
    assert sc.result().raw_int.shape[0] > 8
    return sc


def test_dump_round_trip(packed, tmp_path):
    sc = packed
    path = tmp_path / "c.dump"
    sc.to_dump(path)
    d = read_dump(path)
    assert d.timestep == sc.step_count and d.time == pytest.approx(sc.time)
    assert d.material["kn"] == sc.kn and d.material["mu"] == sc.mu
    assert d.walls[-5][0] == "bar" and d.walls[-5][1] == pytest.approx(sc.bar_y, rel=1e-15)
    assert {k: v[0] for k, v in d.walls.items()} == {-1: "xlo", -2: "xhi", -3: "ylo", -5: "bar"}
    rows = sc.contact_table()
    c = d.contacts
    assert d.n_contacts == rows.size
    for name in ("id", "partner", "vertex", "edge"):
        assert np.array_equal(c[name], rows[name])
    assert list(c["role"]) == list(rows["role"])
    for name in ("px", "py", "fx", "fy", "delta"):
        assert np.allclose(c[name], rows[name], rtol=1e-15, atol=0)
    P = d.particles
    assert np.array_equal(P["id"], np.sort(sc.ids))
    assert np.allclose(P["fx"], sc.force[:, 0], rtol=1e-15, atol=0)
    assert np.allclose(P["torque"], sc.torque, rtol=1e-15, atol=0)
    assert np.allclose(P["mass"], sc.mass, rtol=1e-15)
    q = sc.quasistatic()
    assert d.quasistatic["flag"] == int(q[0])
    assert d.quasistatic["max_force"] == pytest.approx(q[1], rel=1e-15)
    assert P["ncontacts"].sum() == rows.size


def test_from_dump_reproduces_forces(packed, tmp_path):
    sc = packed
    path = tmp_path / "c.dump"
    sc.to_dump(path)
    sc2 = Scene.from_dump(path, bar=dict(mass=sc.bar["mass"], force=sc.bar["force"],
                                         damping=sc.bar["damping"]))
    sc2.history = sc.history  # the history is not in a dump
    sc2.bar_velocity = sc.bar_velocity
    r1 = sc.compute_forces(update_history=False)
    r2 = sc2.compute_forces(update_history=False)
    assert np.allclose(r1.force, r2.force, rtol=1e-12, atol=1e-9)
    assert r1.bar_reaction == pytest.approx(r2.bar_reaction, rel=1e-12)
