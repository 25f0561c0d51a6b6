"""The plugin's contacts (pair, walls, bar) against the independent reference DEM
(pybsem.dem) at the same state, force by force: a frictionless scene (the dump carries no
tangential history) with damp_normal 0 (forces depend on positions only)."""

import numpy as np
import pytest

from bsem_scenes import jammed_scene, write_shapes
from pybsem import dem
from pybsem.dump import read_dump


def test_contacts_match_the_reference_dem(lmp, tmp_path):
    write_shapes(tmp_path)
    script = jammed_scene(zeta=0.0, alpha=0.3, twist=0.1).replace("mu 0.5", "mu 0.0") + """run 300
print "BAR $(f_bar[3]:%.17g)"
write_contact_dump c.dump
"""
    r = lmp.run(script, tmp_path).check()
    d = read_dump(tmp_path / "c.dump")
    scene = dem.Scene.from_dump(d, bar=dict(mass=0.5, force=-5000.0, damping=4000),
                                backend="numpy")
    res = scene.compute_forces(update_history=False)
    ref = res.contacts
    C = d.contacts

    def key(t, i):
        return (int(t["id"][i]), int(t["partner"][i]), int(t["vertex"][i]), int(t["edge"][i]))

    mine = {key(C, i): i for i in range(len(C["id"]))}
    theirs = {key(ref, i): i for i in range(len(ref))}
    assert len(mine) == len(C["id"]) > 150
    assert set(mine) == set(theirs)
    assert {k[1] for k in mine if k[1] < 0} == {-1, -2, -3, -5}
    fscale = np.abs(np.concatenate([C["fx"], C["fy"]])).max()
    for k, i in mine.items():
        j = theirs[k]
        for c in ("fx", "fy"):
            assert C[c][i] == pytest.approx(ref[c][j], abs=1e-12 * fscale), (k, c)
        for c in ("px", "py", "delta"):
            assert C[c][i] == pytest.approx(ref[c][j], rel=1e-12, abs=1e-17), (k, c)
        assert C["role"][i] == ref["role"][j], k
    # particle sums and the bar's reaction
    order = np.argsort(scene.ids)
    assert np.allclose(d.particles["fx"], res.force[order, 0], rtol=0, atol=1e-12 * fscale)
    assert np.allclose(d.particles["fy"], res.force[order, 1], rtol=0, atol=1e-12 * fscale)
    assert np.allclose(d.particles["torque"], res.torque[order], rtol=0, atol=1e-12 * fscale)
    bar = float([l for l in r.output.splitlines() if l.startswith("BAR")][-1].split()[1])
    assert bar == pytest.approx(res.bar_reaction, rel=1e-12)


def test_trajectory_matches_the_reference_dem(lmp, tmp_path):
    """1000 steps of the jammed scene with friction, normal and local damping, walls and the
    damped bar, in LAMMPS and in pybsem.dem from the same start: the same contacts and forces
    to round-off (the tangential history of pair, walls and bar included; the bar's viscous
    force taken at the force evaluation in both)."""
    write_shapes(tmp_path)
    n = 1000
    script = jammed_scene(zeta=0.2, alpha=0.3, twist=0.1, bar_damping=4000.0) + f"""run 0
write_contact_dump c0.dump
run {n}
print "BAR $(f_bar[1]:%.17g) $(f_bar[2]:%.17g) $(f_bar[3]:%.17g)"
write_contact_dump c1.dump
"""
    r = lmp.run(script, tmp_path).check()
    d0 = read_dump(tmp_path / "c0.dump")
    d1 = read_dump(tmp_path / "c1.dump")
    scene = dem.Scene.from_dump(d0, bar=dict(mass=0.5, force=-5000.0, damping=4000.0),
                                damp_local=0.3, damp_normal=0.2, dt=1e-5, backend="numba")
    scene.setup()
    scene.step(n)
    res = scene.result()
    ref, C = res.contacts, d1.contacts

    def key(t, i):
        return (int(t["id"][i]), int(t["partner"][i]), int(t["vertex"][i]), int(t["edge"][i]))

    mine = {key(C, i): i for i in range(len(C["id"]))}
    theirs = {key(ref, i): i for i in range(len(ref))}
    assert set(mine) == set(theirs) and len(mine) > 150
    fscale = np.abs(np.concatenate([C["fx"], C["fy"]])).max()
    # the walls' tangential forces are real (tens of N): the history is exercised
    assert np.abs(C["fx"][C["partner"] == -3]).max() > 1.0
    for k, i in mine.items():
        j = theirs[k]
        for c in ("fx", "fy"):
            assert C[c][i] == pytest.approx(ref[c][j], abs=1e-10 * fscale), (k, c)
    ybar, vbar, react = map(float, [l for l in r.output.splitlines()
                                    if l.startswith("BAR")][-1].split()[1:])
    assert ybar == pytest.approx(scene.bar_y, rel=1e-13)
    assert vbar == pytest.approx(scene.bar_velocity, rel=1e-6, abs=1e-9)
    assert react == pytest.approx(res.bar_reaction, rel=1e-9)
