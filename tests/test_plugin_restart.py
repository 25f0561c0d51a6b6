"""A run continued from write_restart / read_restart matches the uninterrupted run: the
particles, the contacts and their tangential history (the forces depend on it), the bar's
position and velocity.

damp_normal 0 (the normal damping force would be re-evaluated at the restarted run's setup
with full-step velocities: see docs/commands/fix_bsem_bar.md); local damping on."""

import numpy as np
import pytest

from bsem_scenes import jammed_scene, write_shapes
from pybsem.dump import read_dump

N1, N2 = 1000, 1000


def scene():
    return jammed_scene(zeta=0.0, alpha=0.3, fy=-8000.0, twist=0.1)


def redefine():
    """After read_restart: the fixes again, with the same IDs (the pair style is in the
    restart file; its settings are given again, as LAMMPS allows)."""
    text = scene()
    keep = ["newton off", "comm_modify vel yes"]    # not in restart files
    for line in text.splitlines():
        if line.startswith(("fix ", "pair_style", "pair_coeff", "timestep", "neighbor",
                            "neigh_modify", "thermo")):
            keep.append(line)
    return "\n".join(keep) + "\n"


def compare(a, b, what):
    Ca, Cb = a.contacts, b.contacts
    for k in ("id", "partner", "role", "vertex", "edge"):
        assert list(Ca[k]) == list(Cb[k]), f"{what}: contact column {k}"
    fscale = np.abs(np.concatenate([Ca["fx"], Ca["fy"]])).max()
    for k in ("fx", "fy"):
        assert np.allclose(Ca[k], Cb[k], rtol=0, atol=1e-9 * fscale), f"{what}: {k}"
    for k in ("px", "py", "delta"):
        assert np.allclose(Ca[k], Cb[k], rtol=1e-9, atol=1e-15), f"{what}: {k}"
    Pa, Pb = a.particles, b.particles
    assert list(Pa["id"]) == list(Pb["id"])
    for k in ("x", "y", "theta"):
        assert np.allclose(Pa[k], Pb[k], rtol=0, atol=1e-12), f"{what}: {k}"
    for k, tol in (("vx", 1e-9), ("vy", 1e-9), ("omega", 1e-7)):
        assert np.allclose(Pa[k], Pb[k], rtol=0, atol=tol), f"{what}: {k}"
    assert (a.timestep, a.walls.keys()) == (b.timestep, b.walls.keys())
    assert a.time == pytest.approx(b.time, rel=1e-12)
    assert a.walls[-5][1] == pytest.approx(b.walls[-5][1], rel=1e-12, abs=1e-15)


def test_restart_continues_the_run(lmp, tmp_path):
    write_shapes(tmp_path)
    # the uninterrupted run
    ref = scene() + f"""run {N1 + N2}
print "BAR $(f_bar[1]:%.17g) $(f_bar[2]:%.17g)"
write_contact_dump ref.dump
"""
    r0 = lmp.run(ref, tmp_path, name="in.ref").check()
    # the first half, then a restart file
    first = scene() + f"""run {N1}
write_restart half.restart
write_contact_dump half.dump
"""
    lmp.run(first, tmp_path, name="in.first").check()
    # the second half from the restart file
    second = "read_restart half.restart\n" + redefine() + f"""run {N2}
print "BAR $(f_bar[1]:%.17g) $(f_bar[2]:%.17g)"
write_contact_dump cont.dump
"""
    r2 = lmp.run(second, tmp_path, name="in.second").check()

    ref_d = read_dump(tmp_path / "ref.dump")
    cont = read_dump(tmp_path / "cont.dump")
    half = read_dump(tmp_path / "half.dump")
    assert ref_d.timestep == N1 + N2 == cont.timestep
    # the contacts are loaded and frictional: the history matters
    C = ref_d.contacts
    assert len(C["id"]) > 150
    # bottom-wall rows: fx is the tangential (history) force
    tangential = np.abs(C["fx"][C["partner"] == -3])
    assert np.count_nonzero(tangential > 1.0) >= 5
    # the scene moved between the two halves (the bar pushed, contacts changed)
    assert not np.allclose(half.particles["y"], ref_d.particles["y"], rtol=0, atol=1e-9)
    compare(ref_d, cont, "restarted vs uninterrupted")
    b0 = [l for l in r0.output.splitlines() if l.startswith("BAR")][-1].split()[1:]
    b2 = [l for l in r2.output.splitlines() if l.startswith("BAR")][-1].split()[1:]
    assert float(b2[0]) == pytest.approx(float(b0[0]), rel=1e-13)
    assert float(b2[1]) == pytest.approx(float(b0[1]), rel=1e-6, abs=1e-12)


def test_run0_after_read_restart_gives_the_same_forces(lmp, tmp_path):
    """`run 0` right after read_restart recomputes the forces of the end of the first run:
    the tangential history (tens of N here) comes back from the restart file and is not
    advanced at setup."""
    write_shapes(tmp_path)
    first = scene() + f"""run {N1}
write_restart half.restart
write_contact_dump half.dump
"""
    lmp.run(first, tmp_path, name="in.first").check()
    second = "read_restart half.restart\n" + redefine() + """run 0
write_contact_dump kept.dump
"""
    lmp.run(second, tmp_path, name="in.kept").check()
    kept = read_dump(tmp_path / "kept.dump")
    half = read_dump(tmp_path / "half.dump")
    # run 0 after read_restart: the same contacts and forces as at the end of the first run
    compare(half, kept, "run 0 after read_restart vs the end of the first run")
