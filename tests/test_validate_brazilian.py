"""A quick run of ``python -m pybsem.validate brazilian`` and the BEM against the oracles."""

import csv
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pybsem.validate import brazilian as bz
from pybsem.validate.fem import fem_available

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """One quick run of the command (BEM rows, and FEM rows when the fem extra is there):
    (completed process, CSV rows)."""
    out = tmp_path_factory.mktemp("brazilian")
    cp = subprocess.run(
        [sys.executable, "-m", "pybsem.validate", "brazilian", "--quick", "--elements", "32,64",
         "--schemes", "constant,default", "--no-uniform",
         "--fem-sizes", "0.04", "--fem-solver", "splu", "--out", str(out)],
        capture_output=True, text=True, cwd=ROOT, timeout=120,
        env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert cp.returncode == 0, cp.stderr
    path = out / "figures" / "validation_brazilian.csv"
    return cp, list(csv.DictReader(path.open()))


def test_brazilian_quick_command_writes_csv(quick_run):
    """The BEM rows are always written; without the fem extra the FEM rows are left out and
    the log says why (the command does not fail)."""
    cp, rows = quick_run
    methods = {(r["method"], r["scheme"]) for r in rows}
    assert ("BEM", "constant") in methods
    assert any(m == "BEM" and "(default)" in s for m, s in methods)
    for r in rows:
        for k in ("t_setup", "t_load", "err_centre", "err_diameter"):
            assert math.isfinite(float(r[k])) and float(r[k]) >= 0
        assert int(r["dof"]) > 0
    ok, why = fem_available()
    assert any(m == "FEM" for m, _ in methods) == ok
    if not ok:
        assert f"FEM reference skipped: {why}" in cp.stdout


def test_brazilian_quick_command_fem_rows(quick_run):
    """The FEM row of the same run (h = 0.04 m, 88 P2 elements): its centre error against
    Hondros is that of a coarse second-order mesh (8.1e-2 measured), not a failed solve."""
    pytest.importorskip("skfem", reason="the FEM reference needs the 'fem' extra (scikit-fem)")
    pytest.importorskip("triangle", reason="the FEM reference needs the 'fem' extra (triangle)")
    _, rows = quick_run
    fem = [r for r in rows if r["method"] == "FEM"]
    assert len(fem) == 1
    assert 1e-2 < float(fem[0]["err_centre"]) < 0.2
    assert int(fem[0]["dof"]) > 100


def test_help():
    cp = subprocess.run([sys.executable, "-m", "pybsem.validate", "brazilian", "--help"],
                        capture_output=True, text=True, cwd=ROOT,
                        env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert cp.returncode == 0 and "--fem-sizes" in cp.stdout


@pytest.mark.parametrize("scheme", ["constant", "default"])
def test_bem_brazilian_converges_towards_hondros(scheme):
    e = [bz.bem_case(n, scheme, repeats=1)["err_centre"] for n in (56, 224)]
    assert e[1] < e[0]
    assert e[1] < (1e-2 if scheme == "constant" else 2e-3)


def test_bem_flamant_centre():
    r = bz.flamant_case(224, None, on_node=True)
    assert r["err_centre"] < 1e-2


def test_speed_ratio_interpolation():
    rows = [{"method": "FEM", "scheme": "P2", "load": "x", "t_total": t, "err_centre": e}
            for t, e in ((0.1, 1e-1), (1.0, 1e-2), (10.0, 1e-3))]
    rows += [{"method": "BEM", "scheme": "c", "load": "x", "t_total": t, "err_centre": e}
             for t, e in ((0.01, 1e-1), (0.1, 1e-2), (1.0, 1e-3))]
    r = bz.speed_ratios(rows, levels=[3e-2, 1e-2, 3e-3])
    assert list(r) == ["c (x)"]
    assert np.allclose([x[1] for x in r["c (x)"]], 10.0)
