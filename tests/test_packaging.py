"""The install route of the README: `pip install .` builds the plugin and a plain `lmp`
(the lammps wheel's console script) auto-loads it through the `lammps.plugins` entry point,
with no `plugin load` line and no path set by hand."""

import os
import shutil
import subprocess
from importlib import metadata

import pytest


def test_entry_point_names_the_plugin_directory():
    eps = [ep for ep in metadata.entry_points(group="lammps.plugins") if ep.name == "bsem"]
    assert len(eps) == 1, "pybsem is not installed (run the README's set-up command)"
    directory = eps[0].load()()
    assert os.path.isfile(os.path.join(directory, "bsemplugin.so"))


def test_plain_lmp_autoloads_the_plugin(tmp_path):
    lmp = shutil.which("lmp")
    assert lmp is not None, "no lmp on PATH: the lammps wheel is not installed"
    env = {k: v for k, v in os.environ.items() if k not in ("LAMMPS_PLUGIN_PATH", "BSEM_PLUGIN")}
    (tmp_path / "in.info").write_text("bsem_info\n")
    out = subprocess.run([lmp, "-in", "in.info", "-log", "none"], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "pybsem LAMMPS plugin" in out.stdout
    assert "built for LAMMPS 22 Jul 2025, running LAMMPS 22 Jul 2025" in out.stdout


def test_bsem_info_rejects_arguments(tmp_path):
    lmp = shutil.which("lmp")
    (tmp_path / "in.bad").write_text("bsem_info extra\n")
    out = subprocess.run([lmp, "-in", "in.bad", "-log", "none"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode != 0
    assert "Illegal bsem_info command" in out.stdout + out.stderr


@pytest.mark.skipif(shutil.which("mpiexec") is None, reason="mpiexec of the mpich wheel not found")
def test_lmp_under_mpiexec_two_ranks(tmp_path):
    (tmp_path / "in.info").write_text("bsem_info\n")
    out = subprocess.run(["mpiexec", "-n", "2", "lmp", "-in", "in.info", "-log", "none"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.count("pybsem LAMMPS plugin") == 1    # printed by rank 0 only
