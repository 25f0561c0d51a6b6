"""The shape library grows at run time (fix_modify ID add_shape, docs/commands/
fix_bsem_shape.md): a shape added between runs, an atom created with it, a run, a restart
file, read back on 2 ranks with the shape, its density and the atom's mass."""

import math
import re

import pytest

from bsem_scenes import OCTAGON, SQUARE, header, particles, physics, write_shapes
from pybsem.breakage.lammps_shapes import add_shape_command
from pybsem.breakage.splitter import split_shape
from pybsem.shapes import read_shape_file

RHO, RHO_FRAG = 1000.0, 1003.5


@pytest.fixture(scope="session")
def plugin_adds_shapes(lmp, tmp_path_factory):
    """Skip when the plugin under test predates fix_modify add_shape (a build older than
    this test: rebuild it, or set BSEM_PLUGIN to a current build)."""
    d = tmp_path_factory.mktemp("probe")
    write_shapes(d)
    res = lmp.run(header((0.0, 0.2, 0.0, 0.2)) + particles([(0.05, 0.05, OCTAGON, 0.1)], RHO)
                  + "fix_modify shapes add_shape probe sphero_radius 0.001 vertices 1 0 0\n", d)
    if res.returncode != 0 and "does not support fix_modify add_shape" in res.output:
        pytest.skip(f"the plugin under test ({lmp.plugin}) has no fix_modify add_shape: "
                    "it was built before it; rebuild it or set BSEM_PLUGIN")
    res.check()


def fragment(tmp_path):
    """A half of the test octagon (the splitter's plus fragment)."""
    octagon = read_shape_file(write_shapes(tmp_path))[OCTAGON - 1]
    return split_shape(octagon, [0.0, 0.0], [1.0, 0.0], names=("m", "half_oct")).plus.shape


def first_run(tmp_path, frag):
    parts = [(0.05, 0.05, OCTAGON, 0.1), (0.09, 0.05, SQUARE, 0.2), (0.05, 0.09, OCTAGON, 0.0)]
    return (header((0.0, 0.2, 0.0, 0.2)) + particles(parts, RHO) + physics() + f"""
run 50
{add_shape_command("shapes", frag, RHO_FRAG)}
create_atoms 1 single 0.13 0.13 0.0 units box
set atom 4 i_shape 4
set atom 4 d_theta 0.4
velocity all set 0.01 -0.02 0.0 units box
set atom 4 omega 0 0 3.0
run 50
variable ns equal f_shapes
variable m4 equal mass[4]
variable x4 equal x[4]
print "SHAPES ${{ns}} MASS4 ${{m4}} X4 ${{x4}}"
write_restart half.restart
""")


def second_run():
    return ("read_restart half.restart\nnewton off\ncomm_modify vel yes\n"
            f"fix shapes all bsem/shape shapes.txt density {RHO}\n" + physics() + """
variable ns equal f_shapes
variable m4 equal mass[4]
run 0
print "SHAPES ${ns} MASS4 ${m4}"
run 50
variable x4 equal x[4]
print "X4 ${x4}"
""")


def printed(output, key):
    return [float(v) for v in re.findall(rf"^.*{key} (\S+)", output, re.M)]


@pytest.mark.parametrize("nprocs", [1, 2])
def test_shape_added_at_run_time_survives_restart(lmp, tmp_path, nprocs, plugin_adds_shapes):
    write_shapes(tmp_path)
    frag = fragment(tmp_path)
    out1 = lmp.run(first_run(tmp_path, frag), tmp_path, nprocs=nprocs).check().output
    assert re.search(r"shape half_oct added as index 4 \(area", out1)
    mass = RHO_FRAG * frag.area                   # thickness 1; area by pybsem.shapes
    assert printed(out1, "SHAPES") == [4.0]
    assert printed(out1, "MASS4")[0] == pytest.approx(mass, rel=1e-12)
    # the atom moved with its velocity in the second run (it touches nothing)
    assert printed(out1, "X4")[0] == pytest.approx(0.13 + 0.01 * 50 * 1e-6, rel=1e-9)
    out2 = lmp.run(second_run(), tmp_path, nprocs=2, name="in.second").check().output
    assert printed(out2, "SHAPES") == [4.0]
    assert printed(out2, "MASS4")[0] == pytest.approx(mass, rel=1e-12)
    assert printed(out2, "X4")[0] == pytest.approx(0.13 + 0.01 * 100 * 1e-6, rel=1e-9)


def test_restart_with_another_shape_file_is_an_error(lmp, tmp_path, plugin_adds_shapes):
    write_shapes(tmp_path)
    lmp.run(first_run(tmp_path, fragment(tmp_path)), tmp_path).check()
    text = (tmp_path / "shapes.txt").read_text()
    (tmp_path / "shapes.txt").write_text(text + "\nshape extra\nsphero_radius 0.01\nvertices 1\n0 0\n")
    res = lmp.run(second_run(), tmp_path, name="in.second")
    assert res.returncode != 0
    assert "shapes.txt has 4 shapes, the restarted run's file had 3 and 1 shapes were added" \
        in res.output


@pytest.mark.parametrize("command, message", [
    ("fix_modify shapes add_shape octagon sphero_radius 0.001 vertices 3 0 0 0.01 0 0 0.01",
     "shape name octagon exists already (index 3)"),
    ("fix_modify shapes add_shape cw sphero_radius 0.001 vertices 3 0 0 0 0.01 0.01 0",
     "shape 'cw': core polygon is clockwise"),
    ("fix_modify shapes add_shape t sphero_radius 0.001 vertices 3 0 0 0.01 0",
     "vertices 3 needs 6 coordinates, got 4"),
    ("fix_modify shapes add_shape t vertices 3 0 0 0.01 0 0 0.01",
     "sphero_radius A is required"),
    ("fix_modify shapes add_shape t sphero_radius 0.001 density -2 vertices 1 0 0",
     "density must be > 0, got -2"),
    ("fix_modify shapes add_shape t+1 sphero_radius 0.001 vertices 1 0 0",
     "invalid shape name t+1"),
])
def test_bad_add_shape(lmp, tmp_path, command, message, plugin_adds_shapes):
    write_shapes(tmp_path)
    res = lmp.run(header((0.0, 0.2, 0.0, 0.2)) + particles([(0.05, 0.05, OCTAGON, 0.1)], RHO)
                  + command + "\n", tmp_path)
    assert res.returncode != 0 and message in res.output, res.output[-2000:]


def test_add_shape_command_text():
    octagon = read_shape_file(write_shapes_tmp())[OCTAGON - 1]
    cmd = add_shape_command("shapes", octagon.renamed("o2"), 1500.0)
    words = cmd.split()
    assert words[:8] == ["fix_modify", "shapes", "add_shape", "o2", "sphero_radius",
                         "0.001", "density", "1500"]
    assert words[8:10] == ["vertices", "8"]
    assert [float(w) for w in words[10:]] == list(octagon.vertices.ravel())
    with pytest.raises(ValueError, match="density must be > 0"):
        add_shape_command("shapes", octagon, 0.0)


def write_shapes_tmp():
    import tempfile
    from pathlib import Path

    return write_shapes(Path(tempfile.mkdtemp()))
