"""Result files get the permissions of any file the user writes (pybsem/_files.py).

Every writer goes through ``atomic_output`` (a temporary file beside the target, renamed
onto it): the file it leaves must have mode 0666 less the umask, as ``open(path, "w")``
gives, not the 0600 of ``tempfile.mkstemp``. Checked for two umasks, for atomic_output itself,
the shape file, the contact dump and the HDF5 file of a real ``python -m pybsem.stress``
run.
"""

import contextlib
import os
import stat
import subprocess
import sys

import pytest

import pybsem
from pybsem import dump as D
from pybsem._files import atomic_output, atomic_write_text
from pybsem.shapes import disk, paper_shapes, write_shape_file

# the child runs the same pybsem as this process (a source tree or an installed copy)
PYBSEM_PARENT = os.path.dirname(os.path.dirname(os.path.abspath(pybsem.__file__)))
UMASKS = [0o022, 0o077]


@contextlib.contextmanager
def process_umask(mask):
    """Set the process umask inside the block, restore the previous one afterwards."""
    old = os.umask(mask)
    try:
        yield mask
    finally:
        os.umask(old)


@pytest.fixture(params=UMASKS, ids=lambda m: f"umask{m:03o}")
def umask(request):
    with process_umask(request.param) as mask:
        yield mask


def mode_of(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def open_mode(tmp_path, umask) -> int:
    """The mode ``open(path, "w")`` gives a new file under the current umask (the oracle)."""
    p = tmp_path / "plain_open.txt"
    with open(p, "w") as fh:
        fh.write("x")
    return mode_of(p)


def test_oracle_is_0666_less_the_umask(tmp_path, umask):
    assert open_mode(tmp_path, umask) == 0o666 & ~umask


def test_atomic_write_text_mode(tmp_path, umask):
    p = tmp_path / "page.md"
    atomic_write_text(p, "text\n")
    assert p.read_text() == "text\n"
    assert mode_of(p) == open_mode(tmp_path, umask)
    assert sorted(os.listdir(tmp_path)) == ["page.md", "plain_open.txt"]


def test_atomic_output_mode_when_the_writer_reopens(tmp_path, umask):
    """A writer that removes and recreates the temporary file (as some libraries do) and
    one that truncates it both end with the open() mode."""
    for name, recreate in (("truncated.bin", False), ("recreated.bin", True)):
        p = tmp_path / name
        with atomic_output(p) as tmp:
            assert mode_of(tmp) == 0o666 & ~umask       # already while being written
            if recreate:
                os.unlink(tmp)
            with open(tmp, "wb") as fh:
                fh.write(b"\0" * 10)
        assert mode_of(p) == 0o666 & ~umask, name


def test_existing_target_keeps_its_mode(tmp_path, umask):
    p = tmp_path / "kept.txt"
    p.write_text("old")
    os.chmod(p, 0o640)
    atomic_write_text(p, "new")
    assert p.read_text() == "new"
    assert mode_of(p) == 0o640


def test_failed_write_leaves_nothing(tmp_path, umask):
    p = tmp_path / "never.txt"
    with pytest.raises(RuntimeError, match="boom"):
        with atomic_output(p) as tmp:
            with open(tmp, "w") as fh:
                fh.write("half")
            raise RuntimeError("boom")
    assert os.listdir(tmp_path) == []


def test_shape_file_mode(tmp_path, umask):
    p = tmp_path / "shapes.txt"
    write_shape_file(p, paper_shapes())
    assert mode_of(p) == open_mode(tmp_path, umask)


MATERIAL = dict(kn=6e8, kt=1.2e7, mu=0.5, damp_normal=0.2, density=2500.0, thickness=0.5)


def one_disk_dump(radius=0.02, force=5.0e3):
    """One quasi-static disk between the floor (wall -3) and the bar (wall -5), loaded by
    two opposite contact forces on its vertical diameter."""
    delta = 2e-9
    x0, y0 = 0.05, radius - delta / 2
    rows = [(1, -5, x0, y0 + radius - delta / 2, 0.0, -force, "disk", 0, -1, delta),
            (1, -3, x0, y0 - radius + delta / 2, 0.0, force, "disk", 0, -1, delta)]
    contacts = {k: [r[i] for r in rows] for i, k in enumerate(D.CONTACT_COLUMNS)}
    return D.ContactDump(
        timestep=100, time=1e-3, material=MATERIAL,
        quasistatic=dict(flag=1, max_force=0.0, max_torque=0.0, max_velocity=0.0,
                         max_omega=0.0),
        shapes=[disk(radius)], walls={-3: ("ylo", 0.0), -5: ("bar", 2 * radius)},
        particles=dict(id=[1], shape=[1], x=[x0], y=[y0], theta=[0.3]),
        contacts=contacts)


def test_dump_mode(tmp_path, umask):
    p = tmp_path / "one.dump"
    D.write_dump(p, one_disk_dump())
    assert mode_of(p) == open_mode(tmp_path, umask)
    assert len(D.read_dump(p).particles["id"]) == 1


@pytest.mark.parametrize("mask, layout", list(zip(UMASKS, ["per-particle", "stacked"])),
                         ids=[f"umask{m:03o}" for m in UMASKS])
def test_stress_command_hdf5_mode(tmp_path, mask, layout):
    """A real run of the stress command in a child process with the umask (each HDF5 layout
    under one of the two umasks); the file it leaves reads back as results (the finished
    file, not a leftover)."""
    from pybsem.results import read_results

    D.write_dump(tmp_path / "one.dump", one_disk_dump())
    out = tmp_path / "stress.h5"
    env = dict(os.environ, OMP_NUM_THREADS="1",
               PYTHONPATH=PYBSEM_PARENT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    with process_umask(mask):
        r = subprocess.run([sys.executable, "-m", "pybsem.stress", str(tmp_path / "one.dump"),
                            "-o", str(out), "--points", "centre", "--layout", layout, "-q"],
                           env=env, capture_output=True, text=True, timeout=600, umask=mask)
        assert r.returncode == 0, r.stderr
        expected = open_mode(tmp_path, mask)
    assert len(read_results(out)) == 1
    names = set(os.listdir(tmp_path))
    assert not [n for n in names if n.startswith(".")]           # no temporary file left
    written = names - {"one.dump", "plain_open.txt"}
    assert "stress.h5" in written
    for name in written:                  # the HDF5 file and what is written beside it
        assert mode_of(tmp_path / name) == expected, name
