"""Shared fixtures of the plugin tests: where the plugin under test is, and a runner of the
lammps wheel's `lmp` binary that loads exactly that plugin.

The plugin: the environment variable BSEM_PLUGIN if set (e.g. a development build,
build/dev/bsemplugin.so), else the installed one (pybsem.lammps_plugin.plugin_path()).

The runner calls the wheel's binary directly (not the `lmp` console script) with
LAMMPS_PLUGIN_PATH empty and `plugin load PATH` as the first input line, so that an
installed copy of the plugin cannot be auto-loaded in its place.
"""

import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from importlib import metadata
from importlib.util import find_spec
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def bsem_plugin_path():
    path = os.environ.get("BSEM_PLUGIN")
    if path:
        if not os.path.isfile(path):
            raise FileNotFoundError(f"BSEM_PLUGIN={path}: no such file")
        return os.path.abspath(path)
    from pybsem.lammps_plugin import plugin_path

    return plugin_path()


def _mpich_file(name):
    try:
        files = metadata.files("mpich") or []
    except metadata.PackageNotFoundError:
        return None
    for p in files:
        if p.name == name:
            return Path(p.locate()).resolve()
    return None


@dataclass
class LmpResult:
    returncode: int
    output: str      # stdout + stderr
    cwd: Path

    def check(self):
        assert self.returncode == 0, self.output[-6000:]
        return self


class LmpRunner:
    """Runs a LAMMPS input with the plugin under test: run(script, cwd, nprocs=1)."""

    def __init__(self, plugin):
        self.plugin = plugin
        spec = find_spec("lammps")
        if spec is None:
            raise RuntimeError("the lammps wheel is not installed")
        self.binary = str(Path(spec.origin).parent / "lmp")
        lib = _mpich_file("libmpi.so.12")
        env = {k: v for k, v in os.environ.items() if k != "LAMMPS_PLUGIN_PATH"}
        env["LAMMPS_PLUGIN_PATH"] = ""
        env["OMP_NUM_THREADS"] = "1"
        if lib is not None:
            old = env.get("LD_LIBRARY_PATH", "")
            env["LD_LIBRARY_PATH"] = str(lib.parent) + (":" + old if old else "")
        self.env = env
        mpiexec = _mpich_file("mpiexec")
        if mpiexec is None:
            w = shutil.which("mpiexec", path=str(Path(sys.executable).parent)) or shutil.which("mpiexec")
            mpiexec = Path(w) if w else None
        self.mpiexec = str(mpiexec) if mpiexec else None

    def run(self, script, cwd, nprocs=1, name="in.test", timeout=300, variables=None):
        cwd = Path(cwd)
        cwd.mkdir(parents=True, exist_ok=True)
        (cwd / name).write_text(f"plugin load {self.plugin}\n" + script)
        cmd = [self.binary, "-in", name, "-log", name + ".log", "-nocite"]
        for k, v in (variables or {}).items():
            cmd += ["-var", str(k), str(v)]
        if nprocs > 1:
            if self.mpiexec is None:
                pytest.skip("no mpiexec (mpich wheel) found")
            cmd = [self.mpiexec, "-n", str(nprocs)] + cmd
        out = subprocess.run(cmd, cwd=cwd, env=self.env, capture_output=True, text=True,
                             timeout=timeout)
        return LmpResult(out.returncode, out.stdout + out.stderr, cwd)


@pytest.fixture(scope="session")
def bsem_plugin():
    """Path of the bsemplugin.so under test."""
    return bsem_plugin_path()


@pytest.fixture(scope="session")
def lmp(bsem_plugin):
    """An LmpRunner: lmp.run(script, cwd, nprocs=1) -> LmpResult(returncode, output, cwd)."""
    return LmpRunner(bsem_plugin)
