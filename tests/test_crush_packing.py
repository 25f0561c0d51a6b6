"""Crushing of a small packing (python -m pybsem.crush INPUT, docs/breakage.md): mass
conserved over the run, no particle lost, fragments never deeper than the sphero-radius in
a neighbour, the comminution limit, the breakage log; a scene without walls and other bad
input end in clear errors."""

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from pybsem.crush.__main__ import main
from pybsem.dump import read_dump
from test_breakage_lammps import plugin_adds_shapes  # noqa: F401  (fixture)

REPO = Path(__file__).resolve().parents[1]
INPUT = REPO / "inputs" / "crushing.in"
SMALL = ["--var", "nx", "4", "--var", "nlayer", "3", "--var", "shapes",
         str(REPO / "inputs" / "shapes.txt")]


def test_small_packing_breaks_with_mass_and_particles_kept(tmp_path, plugin_adds_shapes):
    out = tmp_path / "out"
    assert main([str(INPUT), "--strength", "1.2e6", "--criterion", "average",
                 "--min-diameter", "0.03", "--levels", "2e4", "1e5", "3e5", "--out", str(out),
                 "--quiet", "--plot"] + SMALL) == 0
    summary = json.load(open(out / "summary.json"))
    events = list(csv.DictReader(open(out / "breakage.csv")))
    levels = list(csv.DictReader(open(out / "levels.csv")))
    assert summary["broken"] == len(events) > 0
    assert abs(summary["relative_mass_change"]) < 1e-12
    assert summary["particles"] == 12 + len(events)                 # no particle lost
    assert [int(r["particles"]) for r in levels][0] == 12
    assert all(float(a["void_ratio"]) > float(b["void_ratio"]) for a, b in zip(levels, levels[1:]))
    # the particles' own area: each split loses the corners at its crack's ends (breakage.md
    # 4), so the area falls by the log's parent - fragment areas (mass stays, by density)
    lost = sum(float(e["area_parent"]) - float(e["area_minus"]) - float(e["area_plus"])
               for e in events)
    area = [float(r["particle_area"]) for r in levels]
    assert area[0] == pytest.approx(float(levels[0]["solid_area"]), rel=1e-12)
    assert area[0] - area[-1] == pytest.approx(lost, rel=1e-9) and lost > 0
    for r in levels:
        box = float(r["width"]) * float(r["height"])
        e_particles = box / float(r["particle_area"]) - 1
        assert float(r["void_ratio_particles"]) == pytest.approx(e_particles, rel=1e-12)
    ids = set()
    for e in events:
        assert float(e["criterion_value"]) >= float(e["strength"]) == 1.2e6
        pid, new = map(int, e["fragments"].split())
        assert pid == int(e["particle"]) and new not in ids and new > 12
        ids.add(new)
        parent, am, ap = (float(e[k]) for k in ("area_parent", "area_minus", "area_plus"))
        assert (am + ap) * float(e["density_factor"]) == pytest.approx(parent, rel=1e-13)
        # the comminution limit: nothing below 0.03 m broke
        assert math.sqrt(4 * parent / math.pi) >= 0.03
    # the last quasi-static dump: every particle, no overlap beyond the sphero-radius
    last = read_dump(sorted((out / "dumps").glob("cycle_*.dump"))[-1])
    assert last.n_particles == 12 + len(events) and len(set(last.ids.tolist())) == last.n_particles
    assert float(np.max(last.contacts["delta"])) < 1e-3
    assert float(np.sum(last.particles["mass"])) == pytest.approx(summary["initial_mass"],
                                                                   rel=1e-12)
    assert (out / "compression.png").stat().st_size > 0 and (out / "grading.png").exists()


def without(tmp_path, prefix):
    text = "".join(line for line in INPUT.read_text().splitlines(True)
                   if not line.startswith(prefix))
    path = tmp_path / "scene.in"
    path.write_text(text)
    return path


@pytest.mark.parametrize("prefix, message", [
    ("fix             box", "the scene has no xlo, xhi, ylo wall"),
    ("fix             bar", "no fix with ID bar"),
    ("variable Mbar", "illegal variable Mbar"),
])
def test_scene_errors(tmp_path, capsys, prefix, message, plugin_adds_shapes):
    path = without(tmp_path, prefix)
    code = main([str(path), "--strength", "1e6", "--criterion", "average", "--levels", "2e4",
                 "--out", str(tmp_path / "out"), "--quiet"] + SMALL)
    assert code == 1
    assert message in capsys.readouterr().err


def test_too_few_history_slots_is_a_clear_error(tmp_path, capsys, plugin_adds_shapes):
    """A particle with more contacts than history slots stops the run with an error that
    names the input, the step and how to raise the slots (no traceback)."""
    out = tmp_path / "out"
    assert main([str(INPUT), "--strength", "1.2e6", "--criterion", "average", "--levels",
                 "2e4", "--out", str(out), "--quiet", "--var", "hslots", "1"] + SMALL) == 1
    err = capsys.readouterr().err
    assert f"{INPUT}: LAMMPS stopped at step" in err and "more than 1 contacts" in err
    assert "--var hslots N" in err and "Traceback" not in err


@pytest.mark.parametrize("args, message", [
    ([str(INPUT), "--single", "--strength", "1e6"], "either an INPUT file"),
    ([str(INPUT), "--strength", "1e6", "--levels", "1e5", "0"], "--levels must be > 0 N"),
    (["nonexistent.in", "--strength", "1e6"], "nonexistent.in: no such input file"),
    ([str(INPUT), "--strength", "1e6", "--min-diameter=-1"], "--min-diameter must be >= 0"),
    ([str(INPUT), "--strength", "1e6", "--bem-cache-mb", "0"], "--bem-cache-mb must be > 0"),
])
def test_bad_packing_arguments(tmp_path, capsys, args, message):
    out = tmp_path / "never"
    with pytest.raises(SystemExit) as exc:
        main(args + ["--out", str(out)])
    assert exc.value.code == 2 and message in capsys.readouterr().err
    assert not out.exists()


def test_small_packing_bem_criterion(tmp_path, plugin_adds_shapes):
    """The BEM criterion in a packing: the particles that break are those whose largest
    principal stress over the trusted core reaches the strength."""
    out = tmp_path / "out"
    assert main([str(INPUT), "--strength", "3e6", "--criterion", "bem-paper", "--min-diameter",
                 "0.03", "--levels", "3e5", "4e5", "--out", str(out), "--quiet"] + SMALL) == 0
    summary = json.load(open(out / "summary.json"))
    events = list(csv.DictReader(open(out / "breakage.csv")))
    assert len(events) >= 1 and abs(summary["relative_mass_change"]) < 1e-12
    assert all(float(e["criterion_value"]) >= 3e6 for e in events)
    # a fragment broke again (its parent's own density carries over: mass still exact)
    seen, again = set(), False
    for e in events:
        again |= int(e["particle"]) in seen
        seen.update(map(int, e["fragments"].split()))
    assert again
    levels = list(csv.DictReader(open(out / "levels.csv")))
    assert int(levels[-1]["evaluated_so_far"]) + int(levels[-1]["screened_so_far"]) > 0
    # the cost of the per-shape solvers, per cycle: one for the octagon in the first
    # cycle, one per new fragment shape evaluated later, and the cached ones reused
    cycles = list(csv.DictReader(open(out / "cycles.csv")))
    assert int(cycles[0]["solvers_built"]) == 1 and float(cycles[0]["build_seconds"]) > 0
    assert sum(int(c["solves_reused"]) for c in cycles) > 0
    assert sum(int(c["evaluated"]) for c in cycles) == int(levels[-1]["evaluated_so_far"])
    shapes = {int(k) for e in events for k in e["shapes"].split()}
    assert sum(int(c["solvers_built"]) for c in cycles) <= 1 + len(shapes)
    assert summary["criterion_work"]["solvers_built"] == sum(int(c["solvers_built"])
                                                            for c in cycles)
    # the default cache bound (2 GiB) evicts nothing here; the bytes held are counted
    assert sum(int(c["evicted"]) for c in cycles) == summary["criterion_work"]["evicted"] == 0
    assert 1e6 < summary["criterion_work"]["cache_bytes"] < 2 ** 31


def _on_ranks(tmp_path, lmp, bsem_plugin, args):
    """Run the driver on 1 and 2 ranks: {n: (events, summary, cycles)}."""
    import subprocess
    import sys

    if lmp.mpiexec is None:
        pytest.skip("no mpiexec (mpich wheel) found")
    env = dict(lmp.env, BSEM_PLUGIN=bsem_plugin)
    runs = {}
    for n in (1, 2):
        out = tmp_path / f"np{n}"
        cmd = [lmp.mpiexec, "-n", str(n), sys.executable, "-m", "pybsem.crush", str(INPUT),
               *args, "--out", str(out), "--quiet"] + SMALL
        res = subprocess.run(cmd, env=env, cwd=REPO, capture_output=True, text=True,
                             timeout=600)
        assert res.returncode == 0, res.stderr[-3000:]
        runs[n] = (list(csv.DictReader(open(out / "breakage.csv"))),
                   json.load(open(out / "summary.json")),
                   list(csv.DictReader(open(out / "cycles.csv"))))
    log = (tmp_path / "np2" / "lammps.log").read_text()
    assert "2 by 1 by 1" in log     # processors * 1 1: both ranks own particles
    assert (tmp_path / "np2" / "crush.log").exists()
    return runs


def _same_events(runs):
    (e1, s1, _), (e2, s2, _) = runs[1], runs[2]
    key = ("level", "cycle", "dump", "particle", "fragments", "shapes")
    assert [tuple(e[k] for k in key) for e in e1] == [tuple(e[k] for k in key) for e in e2]
    # the two ranks each own half of the scene (2 by 1 by 1): the forces are summed in
    # another order, the quasi-static criteria hold some steps apart, and two quasi-static
    # states differ within the criteria's tolerance: the values agree to 5e-6 in the
    # first cycle and to 1.3e-3 after splits (measured on this scene), the events exactly
    for a, b in zip(e1, e2):
        assert float(a["criterion_value"]) == pytest.approx(float(b["criterion_value"]),
                                                            rel=1e-2)
    assert s1["particles"] == s2["particles"] and s1["broken"] == s2["broken"] > 0
    assert abs(s2["relative_mass_change"]) < 1e-12
    # a fragment contact at the detection threshold may be touching in one of the two
    # quasi-static states and not in the other (29 against 30 measured)
    assert s1["history"].keys() == s2["history"].keys()
    for k, n1 in s1["history"].items():
        assert abs(n1 - s2["history"][k]) <= 1, (k, n1, s2["history"][k])


def test_same_events_on_one_and_two_ranks(tmp_path, lmp, bsem_plugin, plugin_adds_shapes):
    """The DEM on 2 ranks (each owning half of the scene) sums forces in another order
    (last bits), and every rank reads the same dump: on this small scene the breakage
    events are the same."""
    _same_events(_on_ranks(tmp_path, lmp, bsem_plugin, [
        "--strength", "1.2e6", "--criterion", "average", "--min-diameter", "0.03",
        "--levels", "2e4", "1e5", "3e5"]))


def test_bem_divided_among_two_ranks(tmp_path, lmp, bsem_plugin, plugin_adds_shapes):
    """With a BEM criterion (bem-paper: the cheap one) the particles are divided among the
    ranks (particle id mod 2): the same
    events as on one rank, every candidate evaluated exactly once, and the octagon's
    solver built on both ranks (each evaluates octagons) instead of once."""
    runs = _on_ranks(tmp_path, lmp, bsem_plugin, [
        "--strength", "3e6", "--criterion", "bem-paper", "--min-diameter", "0.03", "--levels",
        "3e5", "4e5"])
    _same_events(runs)
    c1, c2 = runs[1][2], runs[2][2]
    for a, b in zip(c1, c2):
        assert a["candidates"] == b["candidates"] and int(a["candidates"]) > 0
        assert int(a["evaluated"]) + int(a["screened"]) == int(a["candidates"])
        assert int(b["evaluated"]) + int(b["screened"]) == int(b["candidates"])
    assert int(c1[0]["solvers_built"]) == 1 and int(c2[0]["solvers_built"]) == 2


def _time_scales(dump):
    """sqrt(I/kn) / r_b of every particle of a contact dump (pybsem.crush.scaling)."""
    kn = float(dump.material["kn"])
    rb = np.array([dump.shape_of(i).bounding_radius for i in dump.ids])
    return np.sqrt(np.asarray(dump.particles["inertia"], float) / kn) / rb


def test_density_scaling_keeps_the_time_step_and_the_true_masses(tmp_path, plugin_adds_shapes):
    """With --density-scaling the fragments below twice the packing's rotational time scale
    T0 are made heavier so that they sit at 2 T0: the time step stays the input's, the void
    ratio comes from the true masses (the solid area agrees with the particles' areas), the
    true mass is kept exactly, and a run resumed from its restart (the factors restored)
    gives the same events and levels."""
    args = [str(INPUT), "--strength", "1.2e6", "--criterion", "average", "--min-diameter",
            "0.015", "--levels", "2e4", "1e5", "3e5", "--quiet", "--density-scaling",
            "--restart-every", "1"] + SMALL
    out = tmp_path / "scaled"
    assert main(args + ["--out", str(out)]) == 0
    summary = json.load(open(out / "summary.json"))
    assert summary["broken"] > 10 and summary["density_scaling"]["fragments_scaled"] > 10
    assert summary["density_scaling"]["largest_factor"] > 2.0
    assert abs(summary["relative_mass_change"]) < 1e-12
    # the step of the restart is the input's dt (without scaling these splits shorten it
    # to a fifth: docs/breakage.md 6c)
    assert json.load(open(out / "restart" / "state.json"))["dt"] == 1.0e-5
    dumps = sorted((out / "dumps").glob("cycle_*.dump"))
    first, last = read_dump(dumps[0]), read_dump(dumps[-1])
    t0 = float(np.min(_time_scales(first)))
    t = _time_scales(last)
    # they sit at 2 T0 (scaling.MARGIN); LAMMPS computes I from the shape's density: rounding
    assert float(np.min(t)) >= t0 * (1 - 1e-12)
    assert np.sum(np.isclose(t, 2.0 * t0, rtol=1e-12, atol=0)) > 10
    # LAMMPS holds the scaled masses: heavier than the packing's
    assert float(np.sum(last.particles["mass"])) > 1.2 * summary["initial_mass"]
    # the void ratio from the true masses: the solid area m / (rho t) of the packing before
    # any split (within 1 % of the particles' own areas: fragments of a disk's polygon have
    # less area, and the density factor keeps their mass)
    level = list(csv.DictReader(open(out / "levels.csv")))[-1]
    mat = first.material
    solid = summary["initial_mass"] / (mat["density"] * mat["thickness"])
    assert float(level["solid_area"]) == pytest.approx(solid, rel=1e-12)
    assert sum(last.shape_of(i).area for i in last.ids) == pytest.approx(solid, rel=1e-2)
    assert float(level["mass"]) == pytest.approx(summary["initial_mass"], rel=1e-12)
    # stopped after 3 cycles and resumed: the same run
    part = tmp_path / "part"
    assert main(args + ["--out", str(part), "--stop-after", "3"]) == 0
    # stopped right after a cycle that split: the mass balance of the true masses still holds
    stopped = json.load(open(part / "summary.json"))
    assert not stopped["complete"] and stopped["density_scaling"]["fragments_scaled"] > 0
    assert abs(stopped["relative_mass_change"]) < 1e-12
    assert main(["--resume", str(part), "--quiet"]) == 0
    for name in ("breakage.csv", "levels.csv", "grading.csv"):
        assert (part / name).read_bytes() == (out / name).read_bytes(), name


def test_settle_in_pieces_is_the_unbroken_run(tmp_path, plugin_adds_shapes):
    """Scene.settle runs in pieces to tell progress; with ``pre no`` between them the run
    is the one a single ``run`` gives, to the last bit (oracle: the unbroken run)."""
    from pybsem.crush.packing import PackingSetup
    from pybsem.crush.scene import Scene

    setup = PackingSetup(str(INPUT), "average", variables=tuple(zip(SMALL[1::3], SMALL[2::3])))

    def settle(chunk, told):
        work = tmp_path / f"chunk{chunk}"
        work.mkdir()
        scene = Scene(setup, work)
        try:
            start = scene.step
            scene.settle(1e5, 100, 200000, progress=lambda *a: told.append(a), piece=chunk)
            lmp = scene.lmp
            order = np.argsort(lmp.numpy.extract_atom("id"))
            state = [np.array(lmp.numpy.extract_atom(k))[order] for k in ("x", "v", "omega")]
            return scene.step - start, state
        finally:
            scene.close()

    told_whole, told_pieces = [], []
    steps, whole = settle(10 ** 6, told_whole)
    steps_pieces, pieces = settle(300, told_pieces)
    assert steps_pieces == steps > 600 and told_whole == []
    assert [t[0] for t in told_pieces] == list(range(300, steps, 300))[:len(told_pieces)]
    assert len(told_pieces) == (steps - 1) // 300 and all(t[2] == 12 for t in told_pieces)
    assert all(t[1] >= 1 for t in told_pieces)
    for a, b in zip(whole, pieces):
        assert np.array_equal(a, b)
