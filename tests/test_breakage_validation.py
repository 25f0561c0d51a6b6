"""The breakage validation (python -m pybsem.validate.breakage, docs/breakage-validation.md):
the yield stress of a synthetic compression curve with a known break, the fractal
dimension of a synthetic grading with a known dimension, the survival statistics of
sampled Weibull strengths, and the --quick chain on a tiny scene (mass kept to 1e-12, no
particle lost, the page written; its levels rebuilt from the dumps equal levels.csv)."""

import csv
import json
import math
import shutil

import numpy as np
import pytest

from pybsem.breakage.weibull import Weibull
from pybsem.validate import breakage_data
from pybsem.validate.breakage import main
from pybsem.validate.breakage_analysis import (bilinear_fit, fractal_dimension,
                                               mcdowell_slope, straight_line,
                                               survival_statistics, yield_stress)
from test_breakage_lammps import plugin_adds_shapes  # noqa: F401  (fixture)


def test_yield_stress_of_a_two_part_curve():
    # e = 0.4 (sigma/sy)^-0.02 before sy = 0.73 MPa, 0.4 (sigma/sy)^-0.31 after; the levels
    # do not hit sy, so the break lies inside an interval
    sy, ey = 7.3e5, 0.4
    s = np.geomspace(1e5, 5e6, 11)
    e = np.where(s < sy, ey * (s / sy) ** -0.02, ey * (s / sy) ** -0.31)
    y = yield_stress(s, e)
    assert y.stress == pytest.approx(sy, rel=1e-6)        # the residual is flat (b - b*)^2
    assert y.void_ratio == pytest.approx(ey, rel=1e-8)
    assert y.k1 == pytest.approx(-0.02, abs=1e-7) and y.k2 == pytest.approx(-0.31, abs=1e-7)
    assert y.n_after == int(np.sum(s >= sy)) and y.sse < 1e-14
    # noise moves it, but not beyond the neighbouring levels
    rng = np.random.default_rng(3)
    noisy = yield_stress(s, e * np.exp(0.002 * rng.standard_normal(s.size)))
    assert 5e5 < noisy.stress < 1.1e6 and noisy.k2 == pytest.approx(-0.31, abs=0.02)


def test_straight_line_measures_how_straight_the_ncl_is():
    x = np.log(np.geomspace(1e6, 1e7, 5))
    k, r2, dev = straight_line(x, np.log(0.2) - 0.3 * x)
    assert k == pytest.approx(-0.3, abs=1e-12) and r2 == pytest.approx(1.0, abs=1e-12)
    assert dev < 1e-12
    # one level 1 % off a line of the other four: the free line through all five takes
    # part of it, the largest residual is 4/5 of it (least squares, the middle point)
    y = np.log(0.2) - 0.3 * x
    y[2] += 0.01
    k, r2, dev = straight_line(x, y)
    assert k == pytest.approx(-0.3, abs=1e-12) and dev == pytest.approx(0.008, rel=1e-9)
    with pytest.raises(ValueError, match=">= 3 points"):
        straight_line(x[:2], y[:2])


def test_a_run_as_it_stood_after_its_first_levels():
    run = breakage_data.PackingRun(
        "r", np.array([1e5, 2e5, 4e5]), np.array([0.2, 0.19, 0.17]), np.array([10, 12, 15]),
        np.full(3, 5.0), np.array([0, 2, 5]),
        [(k, np.full(3, 0.04), np.ones(3)) for k in (1, 2, 3)], 10, 5.0, True,
        {"cpu_s_per_rank": 60.0, "commit": "abc"}, 5, time_steps=(1e-5, 5e-6), cost=(1, 2, 3))
    two = run.first(2)
    assert list(two.stress) == [1e5, 2e5] and list(two.broken) == [0, 2]
    assert [g[0] for g in two.gradings] == [1, 2] and two.events == 2 and two.lost == 0
    assert "cpu_s_per_rank" not in two.record and two.record["commit"] == "abc"
    assert two.time_steps == () and two.cost == () and run.first(3) is run


def test_bilinear_fit_bad_input():
    with pytest.raises(ValueError, match=">= 4 points"):
        bilinear_fit([1, 2, 3], [1, 2, 3])
    with pytest.raises(ValueError, match="distinct"):
        bilinear_fit([1, 1, 2, 3], [1, 2, 3, 4])
    with pytest.raises(ValueError, match="> 0"):
        yield_stress([1, 2, 3, 4], [0.1, 0.1, 0.0, 0.1])


def self_similar(dim, ratio=0.5, classes=400, d0=0.04):
    """Class k: size d0 r^k, N_k = r^(-k D) grains (multiplicities): the mass passing at a
    class size is exactly (d/d0)^(2 - D) times a constant for an infinite series."""
    k = np.arange(classes)
    return d0 * ratio ** k, ratio ** (-k * dim)


@pytest.mark.parametrize("dim", [1.3, 1.6, 1.85])
def test_fractal_dimension_of_a_self_similar_grading(dim):
    d, n = self_similar(dim)
    # sizes a hair above the class sizes: d < D passes the class itself
    at = d[10:30] * (1 + 1e-9)
    got, r2 = fractal_dimension(d, at, weights=n * d * d, method="mass")
    assert got == pytest.approx(dim, abs=1e-6) and r2 == pytest.approx(1.0, abs=1e-10)
    # counts N(d >= D) = sum_j<=k r^(-jD), a power law up to r^((k+1)D) (k >= 10)
    got, r2 = fractal_dimension(d, d[10:30] * (1 - 1e-9), weights=n, method="number")
    assert got == pytest.approx(dim, abs=2e-4) and r2 > 0.999999


def test_fractal_dimension_of_sampled_grains():
    # grains drawn from N(d >= D) ~ D^-1.5 on [1 mm, 40 mm]: by count, fitted well inside
    rng = np.random.default_rng(5)
    lo, hi, dim = 1e-3, 4e-2, 1.5
    u = rng.random(400000)
    d = lo * (1 - u * (1 - (lo / hi) ** dim)) ** (-1 / dim)
    at = np.geomspace(2e-3, 8e-3, 10)
    got, _ = fractal_dimension(d, at, method="number")
    # the truncation at hi bends N(>=D) by (D/hi)^1.5 <= 9 %: its exact slope at 4.5 mm
    assert got == pytest.approx(dim, abs=0.05)
    with pytest.raises(ValueError, match="'number' or 'mass'"):
        fractal_dimension(d, at, method="volume")
    with pytest.raises(ValueError, match="no particle"):
        fractal_dimension(d, [1.0, 2.0], method="number")


def test_mcdowell_slope():
    # 2D: -(2 - D) m / 2; the 3D form at D = 2.5 is -1/(2b), b = 3/m: the same for m = 3 when
    # the 2D dimension is one less (1.5)
    assert mcdowell_slope(1.5, 3.0) == pytest.approx(-0.75)
    assert mcdowell_slope(2.0, 3.0) == 0.0


def test_survival_statistics_of_sampled_strengths():
    w = Weibull(3.0, 1e6, 0.04)
    s = w.sample(np.full(2000, math.pi * 0.04 ** 2 / 4), np.random.default_rng(2))
    st = survival_statistics(s, 2000)
    assert st["m_mle"] == pytest.approx(3.0, rel=0.1) and st["m_regression"] == pytest.approx(3.0, rel=0.1)
    assert st["sigma_37"] == pytest.approx(1e6, rel=0.05)
    # unbroken particles count as the strongest: 63 % of 2000 must have broken
    with pytest.raises(ValueError, match="63 %"):
        survival_statistics(np.sort(s)[:1000], 2000)


def test_quick_chain_keeps_mass_and_particles(tmp_path, plugin_adds_shapes):
    runs, out = tmp_path / "runs", tmp_path / "docs"
    assert main(["--quick", "--ranks", "1", "--runs", str(runs), "--out", str(out), "--quiet",
                 "--only", "compression", "single-average"]) == 0
    rec = json.loads((runs / "compression" / "run.json").read_text())
    assert rec["returncode"] == 0 and rec["ranks"] == 1
    assert 0 < rec["cpu_s_per_rank"] <= 2 * rec["wall_s"]      # the run's own CPU time
    summary = json.loads((runs / "compression" / "summary.json").read_text())
    assert summary["broken"] > 0
    run = breakage_data.packing(runs / "compression")
    assert run.complete and run.lost == 0 and run.mass_change < 1e-12
    assert run.particles[-1] == 12 + summary["broken"]
    # the reader of a stopped run (dumps and lammps.log) gives the finished levels of levels.csv
    cut = tmp_path / "cut"
    shutil.copytree(runs / "compression", cut)
    (cut / "summary.json").unlink()
    partial = breakage_data.packing(cut)
    n = len(partial.stress)
    assert not partial.complete and n == len(run.stress) - 1
    assert np.allclose(partial.stress, run.stress[:n], rtol=1e-12)
    assert np.allclose(partial.void_ratio, run.void_ratio[:n], rtol=1e-12)
    assert np.array_equal(partial.particles, run.particles[:n])
    # e_p, the void ratio of the particles' own area, read from each level's last dump
    # (lammps.log's map of levels), equals the driver's levels.csv, and the area lost is
    # the breakage log's parent - fragment areas
    levels = list(csv.DictReader(open(runs / "compression" / "levels.csv")))
    e_p = [float(r["void_ratio_particles"]) for r in levels]
    assert np.allclose(run.void_ratio_particles, e_p, rtol=1e-12)
    assert np.allclose(partial.void_ratio_particles, e_p[:n], rtol=1e-12)
    events = list(csv.DictReader(open(runs / "compression" / "breakage.csv")))
    lost = sum(float(e["area_parent"]) - float(e["area_minus"]) - float(e["area_plus"])
               for e in events)
    assert run.area_lost[-1] * run.initial_area == pytest.approx(lost, rel=1e-9) and lost > 0
    # the page and its data
    page = (out / "breakage-validation.md").read_text()
    assert "## 3. One-dimensional compression" in page and "--quick" in page
    rows = list(csv.DictReader(open(out / "figures" / "breakage_packings.csv")))
    row = next(r for r in rows if r["run"] == "compression")
    assert float(row["mass_change"]) < 1e-12 and int(row["lost"]) == 0
    assert (out / "figures" / "breakage_compression.png").stat().st_size > 0
    # compression-scaled (--density-scaling, a lower comminution limit): its fragments kept
    # the input's time step, its true mass is kept, and the page has its section
    scaled = json.loads((runs / "compression-scaled" / "summary.json").read_text())
    assert scaled["density_scaling"]["fragments_scaled"] > 0 and scaled["broken"] > 0
    state = json.loads((runs / "compression-scaled" / "restart" / "state.json").read_text())
    assert state["dt"] == 1.0e-5                         # inputs/compression1d.in's dt
    row = next(r for r in rows if r["run"] == "compression-scaled")
    assert float(row["mass_change"]) < 1e-12 and int(row["lost"]) == 0
    assert "### 3b." in page and (out / "figures" / "breakage_grading_scaled.png").exists()
    single = list(csv.DictReader(open(out / "figures" / "breakage_single.csv")))
    assert single[0]["criterion"] == "average" and int(single[0]["level"]) == 21
    # kept on a second call: the command recorded is the same, nothing runs again
    assert main(["--quick", "--ranks", "1", "--runs", str(runs), "--out", str(out), "--quiet",
                 "--only", "compression"]) == 0
    assert json.loads((runs / "compression" / "run.json").read_text())["start"] == rec["start"]
    # a run of the same command stopped from outside after its last restart (every cycle
    # writes one) is resumed, not started again, and ends with the same outputs
    done = {f: (runs / "compression" / f).read_bytes()
            for f in ("breakage.csv", "levels.csv", "grading.csv")}
    stopped = dict(rec, returncode=-15, parts=[dict(rec["parts"][0], returncode=-15)])
    (runs / "compression" / "run.json").write_text(json.dumps(stopped))
    assert main(["--quick", "--ranks", "1", "--runs", str(runs), "--out", str(out), "--quiet",
                 "--only", "compression"]) == 0
    again = json.loads((runs / "compression" / "run.json").read_text())
    assert again["returncode"] == 0 and again["start"] == rec["start"]
    assert [p["returncode"] for p in again["parts"]] == [-15, 0]
    assert again["cpu_s_per_rank"] > rec["cpu_s_per_rank"]
    for f, text in done.items():
        assert (runs / "compression" / f).read_bytes() == text, f


def test_validate_command_hands_breakage_on(capsys):
    """``python -m pybsem.validate breakage ...`` is the breakage validation's own command
    line (its options, its errors)."""
    from pybsem.validate.__main__ import main as validate_main

    with pytest.raises(SystemExit) as exc:
        validate_main(["breakage", "--help"])
    assert exc.value.code == 0
    assert "--report-only" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        validate_main(["breakage", "--ranks", "3"])
    assert exc.value.code == 2
    assert "--ranks" in capsys.readouterr().err


def test_runs_need_the_checkouts_inputs(tmp_path, monkeypatch, capsys):
    """An installed pybsem lives away from inputs/: without them the runs stop with an error
    naming the file, before anything is written."""
    from pybsem.validate import breakage

    monkeypatch.setattr(breakage, "INPUT", tmp_path / "inputs" / "compression1d.in")
    assert main(["--quick", "--runs", str(tmp_path / "runs"), "--out", str(tmp_path / "docs"),
                 "--only", "compression"]) == 2
    assert "compression1d.in not found" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists() and not (tmp_path / "docs").exists()


def test_sections_without_runs_are_carried_over(tmp_path):
    """A page regenerated from some of its runs keeps the sections 1 and 2 whose runs are
    not in the runs directory (their text and CSVs), with a note saying so."""
    from pybsem.validate.breakage import Plan, crush_runs
    from pybsem.validate.breakage_report import write_report

    out = tmp_path / "docs"
    (out / "figures").mkdir(parents=True)
    (out / "figures" / "breakage_weibull.csv").write_text("diameter\n0.04\n")
    (out / "breakage-validation.md").write_text(
        "# head\n\n## 1. Deterministic single particle\n\nlevel 21 kept\n\n"
        "## 2. Weibull statistics\n\nm = 2.999 kept\n\n## 3. One-dimensional compression\n\nold\n")
    plan = Plan()
    page = write_report(plan, crush_runs(plan), tmp_path / "runs", out).read_text()
    assert "level 21 kept" in page and "m = 2.999 kept" in page and "\nold\n" not in page
    assert page.count("carried over") == 2
    assert (out / "figures" / "breakage_weibull.csv").read_text() == "diameter\n0.04\n"
    again = write_report(plan, crush_runs(plan), tmp_path / "runs", out).read_text()
    assert again.count("carried over") == 2 and page.index("## 3.") < page.index("## 4.")


def test_a_longer_programme_continues_the_run():
    """run_one resumes a run whose command gains levels after its own (and only then)."""
    from pybsem.validate.breakage import _more_levels

    old = ["-m", "pybsem.crush", "in", "--seed", "7", "--levels", "1.0", "2.0", "--d0", "0.04"]
    new = old[:6] + ["1.0", "2.0", "4.0"] + old[8:]
    assert _more_levels(old, new) == ["1.0", "2.0", "4.0"]
    assert _more_levels(old, old) is None                                   # the same
    assert _more_levels(old, new[:6] + ["1.0", "3.0", "4.0"] + old[8:]) is None  # changed
    assert _more_levels(old, new[:4] + ["8"] + new[5:]) is None             # other seed
    assert _more_levels(new, old) is None                                   # shorter
