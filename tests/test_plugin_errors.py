"""Wrong inputs stop LAMMPS with a clear message naming the problem (never a crash)."""

import pytest

from bsem_scenes import DISK, SQUARE, header, particles, physics, write_shapes

BASE = None


def base(parts=((0.0, 0.0, SQUARE, 0.0),)):
    return header((-0.1, 0.1, -0.1, 0.1)) + particles(list(parts))


CASES = [
    # fix bsem/wall
    ("wall_bad_keyword", base() + physics() + "fix w all bsem/wall zlo 0.0\n",
     "Illegal fix bsem/wall command: unknown keyword zlo"),
    ("wall_no_value", base() + physics() + "fix w all bsem/wall xlo\n",
     "keyword xlo needs a position"),
    ("wall_no_wall", base() + physics() + "fix w all bsem/wall\n",
     "at least one wall"),
    ("wall_bad_number", base() + physics() + "fix w all bsem/wall xlo abc\n",
     "abc"),
    ("wall_twice", base() + physics() + "fix w all bsem/wall xlo -0.05 xlo -0.04\n",
     "wall xlo given twice"),
    ("wall_crossed", base() + physics() + "fix w all bsem/wall xlo 0.05 xhi -0.05\n",
     "xlo = 0.05 is not below xhi = -0.05"),
    ("wall_no_pair", base() + "fix w all bsem/wall ylo -0.05\nfix move all bsem/nve2d\nrun 0\n",
     "fix w bsem/wall requires pair_style bsem"),
    ("wall_wrong_side", base() + physics() + "fix w all bsem/wall xlo 0.02\nrun 0\n",
     "particle 1 at (0, 0) is on the wrong side of the xlo wall at x = 0.02: its centre must "
     "have x > 0.02"),
    ("wall_wrong_side_yhi", base() + physics() + "fix w all bsem/wall yhi -0.02\nrun 0\n",
     "is on the wrong side of the yhi wall at y = -0.02: its centre must have y < -0.02"),
    ("wall_two_fixes", base() + physics()
     + "fix a all bsem/wall ylo -0.05\nfix b all bsem/wall ylo -0.06\nrun 0\n",
     "wall ylo is defined by both fix a and fix b"),
    ("wall_went_through", base([(0.0, 0.0, DISK, 0.0, -1000.0, 0.0, 0.0)]) + physics()
     + "fix w all bsem/wall xlo -0.02\nrun 100\n",
     "the centre of particle 1 (-0.02"),
    # fix bsem/bar
    ("bar_missing_mass", base() + physics() + "fix b all bsem/bar y 0.05 force -10\n",
     "Illegal fix bsem/bar command: missing mass"),
    ("bar_bad_mass", base() + physics() + "fix b all bsem/bar y 0.05 force -10 mass -1\n",
     "mass must be > 0"),
    ("bar_bad_keyword", base() + physics() + "fix b all bsem/bar y 0.05 force -10 mass 1 spring 3\n",
     "unknown keyword spring"),
    ("bar_no_value", base() + physics() + "fix b all bsem/bar y 0.05 force -10 mass\n",
     "keyword mass needs a value"),
    ("bar_below", base() + physics() + "fix b all bsem/bar y -0.05 force -10 mass 1\nrun 0\n",
     "is on the wrong side of the bar at y = -0.05"),
    ("bar_two", base() + physics()
     + "fix b all bsem/bar y 0.05 force -10 mass 1\nfix c all bsem/bar y 0.06 force -10 mass 1\nrun 0\n",
     "only one fix bsem/bar"),
    ("bar_no_pair", base() + "fix b all bsem/bar y 0.05 force -10 mass 1\nfix move all bsem/nve2d\nrun 0\n",
     "fix b bsem/bar requires pair_style bsem"),
    # fix bsem/quasistatic
    ("qs_every", base() + physics() + "fix q all bsem/quasistatic every 0\n",
     "every N needs N > 0"),
    ("qs_no_every", base() + physics() + "fix q all bsem/quasistatic 10\n",
     "Illegal fix bsem/quasistatic command: expected"),
    ("qs_bad_keyword", base() + physics() + "fix q all bsem/quasistatic every 10 speed 1\n",
     "unknown keyword speed"),
    ("qs_bad_threshold", base() + physics() + "fix q all bsem/quasistatic every 10 force -1\n",
     "force threshold must be > 0"),
    ("qs_no_pair", base() + "fix q all bsem/quasistatic every 10\nfix move all bsem/nve2d\nrun 0\n",
     "fix bsem/quasistatic requires pair_style bsem"),
    # fix bsem/nve2d
    ("nve2d_viscous_negative", base() + physics() + "fix v2 all bsem/nve2d damp_viscous -1\n",
     "damp_viscous must be a finite rate >= 0 (1/s), got -1"),
    ("nve2d_viscous_no_value", base() + physics() + "fix v2 all bsem/nve2d damp_viscous\n",
     "keyword damp_viscous needs a value"),
    ("nve2d_bad_keyword", base() + physics() + "fix v2 all bsem/nve2d drag 1\n",
     "unknown keyword drag (known: damp_local damp_viscous)"),
    # the per-step displacement check (contact-model.md 6): a disk of R = 1 cm (w = 2 cm)
    # at 6000 m/s, dt = 1e-6 s: 2 s = 1.2 cm > w/2, stopped at the first step
    ("nve2d_displacement", base([(0.0, 0.0, DISK, 0.0, 6000.0, 0.0, 0.0)]) + physics() + "run 5\n",
     "Fix bsem/nve2d: particle 1 moves 0.006 m in one step at step 1 (|v| = 6000 m/s, "
     "|omega| = 0 rad/s, bounding radius 0.01 m, dt = 1e-06 s): two such particles close by "
     "2 s = 0.012 m > w_min/2 = 0.01 m per step and can pass through each other (w_min the "
     "narrowest particle width); reduce the timestep below 8.33333e-07 s (below 4.16667e-07 s "
     "for overlaps under a_min)"),
    # rotation counts with the bounding radius (square: w = 0.022 m, r = 0.01 sqrt 2 + 0.001)
    ("nve2d_displacement_spin", base([(0.0, 0.0, SQUARE, 0.0, 0.0, 0.0, 400000.0)]) + physics()
     + "run 5\n", "particle 1 moves 0.00605685 m in one step at step 1 (|v| = 0 m/s, |omega| = 400000 rad/s"),
    # disk-disk pass-through (contact-model.md 6): delta > min(R1, R2)
    ("disk_in_disk", base([(0.0, 0.0, DISK, 0.0), (0.009, 0.0, DISK, 0.0)]) + physics() + "run 0\n",
     "the centre of disk 1 is inside disk 2: time step too large or kn too small"),
    # write_contact_dump
    ("dump_no_file", base() + physics() + "run 0\nwrite_contact_dump\n",
     "Illegal write_contact_dump command: expected 'write_contact_dump FILE'"),
    ("dump_extra", base() + physics() + "run 0\nwrite_contact_dump a.dump b\n",
     "got an extra argument b"),
    ("dump_no_run", base() + physics() + "run 0\nfix w all bsem/wall ylo -0.05\nwrite_contact_dump a.dump\n",
     "fix w bsem/wall has no contact records yet (no force evaluation since it was defined): run 0 first"),
    ("dump_before_run", base() + physics() + "write_contact_dump a.dump\n",
     "pair bsem has no contact records yet (no force evaluation since it was defined): run 0 first"),
    # stale records: a new pair style, another step, moved particles (PairBsem::records_step()
    # and the state hash of its last evaluation)
    ("dump_pair_redefined", base() + physics() + "run 0\npair_style bsem kn 1e7\npair_coeff * *\n"
     "write_contact_dump a.dump\n",
     "pair bsem has no contact records yet (no force evaluation since it was defined): run 0 first"),
    ("dump_stale_step", base() + physics() + "run 0\nreset_timestep 50\nwrite_contact_dump a.dump\n",
     "the contact records of pair bsem are from step 0, the current step is 50: run 0 first"),
    ("dump_moved", base() + physics() + "run 0\ndisplace_atoms all move 0.001 0 0 units box\n"
     "write_contact_dump a.dump\n",
     "the particles were moved, added or removed since the force evaluation of step 0"),
    ("dump_turned", base() + physics() + "run 0\nset atom 1 d_theta 0.3\nwrite_contact_dump a.dump\n",
     "the contact records are stale; run 0 first"),
    ("dump_bad_dir", base() + physics() + "run 0\nwrite_contact_dump no/such/dir/a.dump\n",
     "write_contact_dump: cannot open no/such/dir/a.dump.tmp"),
    ("dump_no_shape", header((-0.1, 0.1, -0.1, 0.1)) + "write_contact_dump a.dump\n",
     "write_contact_dump requires fix bsem/shape"),
    # compute bsem/contact/local
    ("compute_arg", base() + physics() + "compute c all bsem/contact/local extra\n",
     "unknown keyword extra"),
]


@pytest.mark.parametrize("name,script,message", CASES, ids=[c[0] for c in CASES])
def test_error_message(lmp, tmp_path, name, script, message):
    write_shapes(tmp_path)
    r = lmp.run(script, tmp_path)
    assert r.returncode != 0, r.output[-3000:]
    assert "ERROR" in r.output, r.output[-3000:]
    assert message in r.output, r.output[-3000:]
    assert "Segmentation" not in r.output and "signal" not in r.output.lower()
    if name == "dump_bad_dir":
        assert not (tmp_path / "no").exists()


def test_failed_dump_leaves_no_partial_file(lmp, tmp_path):
    """A dump into a directory that cannot be written leaves neither FILE nor FILE.tmp."""
    write_shapes(tmp_path)
    ro = tmp_path / "ro"
    ro.mkdir()
    (ro / "c.dump").mkdir()    # FILE is a directory: the rename fails after writing FILE.tmp
    r = lmp.run(base() + physics() + "run 0\nwrite_contact_dump ro/c.dump\n", tmp_path)
    assert r.returncode != 0
    assert "write_contact_dump: cannot rename ro/c.dump.tmp to ro/c.dump" in r.output
    assert not (ro / "c.dump.tmp").exists()


def test_star_is_the_step(lmp, tmp_path):
    write_shapes(tmp_path)
    r = lmp.run(base() + physics() + "run 7\nwrite_contact_dump c.*.dump\n", tmp_path).check()
    assert (tmp_path / "c.7.dump").is_file()
    assert "wrote contact dump c.7.dump (1 particles, 0 contacts)" in r.output


def test_overlap_beyond_the_sphero_radius_warns(lmp, tmp_path):
    """A square pressed 1.5 a into a wall (its core went past the line, its centre did not):
    a warning at the end of the run with the count and the largest delta/a."""
    write_shapes(tmp_path)
    from bsem_scenes import A, SQUARE_H
    y = SQUARE_H + A - 1.5 * A
    r = lmp.run(base([(0.0, y, SQUARE, 0.0)]) + physics()
                + "fix w all bsem/wall ylo 0.0\nrun 0\n", tmp_path).check()
    assert "WARNING: fix w bsem/wall: 2 wall contact evaluations this run had an overlap beyond " \
           "the sphero-radius (largest delta/a = 1.5)" in r.output


def test_displacement_warning_once_per_run(lmp, tmp_path):
    """2 s > a_min/2 (a disk of R = 1 cm at 3000 m/s, dt = 1e-6 s: 2 s = 6 mm > 5 mm): one
    warning per run, naming the particle, its speed, dt and the dt to use."""
    write_shapes(tmp_path)
    r = lmp.run(base([(0.0, 0.0, DISK, 0.0, 3000.0, 0.0, 0.0)]) + physics()
                + "run 3\nrun 3\n", tmp_path).check()
    msg = ("WARNING: Fix bsem/nve2d: particle 1 moves 0.003 m in one step at step 1 (|v| = 3000 "
           "m/s, |omega| = 0 rad/s, dt = 1e-06 s): 2 s = 0.006 m > a_min/2 = 0.005 m, so a "
           "collision may overlap by more than the sphero-radius; reduce the timestep below "
           "8.33333e-07 s (warned once per run)")
    assert msg in r.output, r.output[-3000:]
    assert r.output.count("WARNING: Fix bsem/nve2d") == 2
    assert "at step 4 (|v| = 3000" in r.output
    # below the threshold: no warning
    r = lmp.run(base([(0.0, 0.0, DISK, 0.0, 2400.0, 0.0, 0.0)]) + physics() + "run 3\n",
                tmp_path).check()
    assert "WARNING: Fix bsem/nve2d" not in r.output


def test_displacement_error_is_collective(lmp, tmp_path):
    """The fast particle is on one of two ranks: every rank stops with the same message (no
    hang), naming the particle from its owner."""
    write_shapes(tmp_path)
    parts = [(-0.05, 0.0, DISK, 0.0), (0.05, 0.0, DISK, 0.0, 0.0, -6000.0, 0.0)]
    script = base(parts).replace("processors * 1 1", "processors 2 1 1") + physics() + "run 5\n"
    r = lmp.run(script, tmp_path, nprocs=2, timeout=120)
    assert r.returncode != 0
    assert "particle 2 moves 0.006 m in one step at step 1 (|v| = 6000 m/s" in r.output, \
        r.output[-3000:]
