"""A crushing run interrupted after a cycle and resumed (--stop-after, --resume) gives the
same breakage events and statistics as the uninterrupted run, bit for bit; the friction
history of a parent's contacts continues on its fragments (docs/breakage.md 4, 6c); the
stress file of a chosen cycle; bad --resume input ends in clear errors."""

import csv
import json
import math
import shutil

import numpy as np
import pytest

from pybsem.crush.__main__ import main
from pybsem.dump import read_dump
from test_breakage_lammps import plugin_adds_shapes  # noqa: F401  (fixture)
from test_crush_packing import INPUT, REPO, SMALL

RUN = [str(INPUT), "--strength", "1.2e6", "--criterion", "average", "--min-diameter", "0.03",
       "--levels", "2e4", "1e5", "3e5", "--quiet"]


@pytest.fixture(scope="module")
def full_run(tmp_path_factory, plugin_adds_shapes):
    out = tmp_path_factory.mktemp("crush") / "full"
    assert main(RUN + ["--out", str(out)] + SMALL) == 0
    return out


def _rows(path):
    return list(csv.DictReader(open(path)))


def _summary(out):
    s = json.load(open(out / "summary.json"))
    s.pop("criterion_work")          # times
    return s


def test_resumed_run_gives_the_same_events(full_run, tmp_path, monkeypatch):
    monkeypatch.chdir(REPO)
    out = tmp_path / "interrupted"
    assert main(RUN + ["--out", str(out), "--stop-after", "3"] + SMALL) == 0
    part = _summary(out)
    assert part["complete"] is False and part["cycles"] == 3
    state = json.load(open(out / "restart" / "state.json"))
    assert state["total"] == 3 and (out / "restart" / state["restart_file"]).is_file()
    assert len(list((out / "restart").glob("*.restart"))) == 1
    assert main(["--resume", str(out), "--quiet"]) == 0
    for name in ("breakage.csv", "levels.csv", "grading.csv"):
        assert (out / name).read_bytes() == (full_run / name).read_bytes(), name
    assert _summary(out) == _summary(full_run)
    events = _rows(out / "breakage.csv")
    # events on both sides of the interruption (dump 5: the one after cycle 3's splits)
    assert any(int(e["dump"]) <= 5 for e in events) and any(int(e["dump"]) > 5 for e in events)
    last = sorted((out / "dumps").glob("cycle_*.dump"))[-1].name
    assert (out / "dumps" / last).read_bytes() == (full_run / "dumps" / last).read_bytes()
    log = (out / "crush.log").read_text()
    assert "stopped after 3 cycles" in log and "resumed at level 3, cycle 2" in log


def test_resume_keeps_the_restarts_history_slots(full_run, tmp_path, monkeypatch):
    """A run whose input had 24 history slots resumes with 24 after the input moved to 64
    (the restart's history array keeps its width), also from a state written before the
    state recorded them (24, the plugin's default); the slot count changes no result."""
    monkeypatch.chdir(REPO)
    scene = tmp_path / "crushing.in"
    text = INPUT.read_text()
    assert "variable hslots  index 64 " in text
    scene.write_text(text.replace("variable hslots  index 64 ", "variable hslots  index 24 "))
    out = tmp_path / "slots24"
    assert main([str(scene)] + RUN[1:] + ["--out", str(out), "--stop-after", "3"] + SMALL) == 0
    path = out / "restart" / "state.json"
    state = json.load(open(path))
    assert state["history_slots"] == 24
    del state["history_slots"]
    path.write_text(json.dumps(state))
    scene.write_text(text)
    assert main(["--resume", str(out), "--quiet"]) == 0
    for name in ("breakage.csv", "levels.csv", "grading.csv"):
        assert (out / name).read_bytes() == (full_run / name).read_bytes(), name


def test_restart_every_keeps_the_last_state(full_run, tmp_path, monkeypatch):
    monkeypatch.chdir(REPO)
    out = tmp_path / "every"
    assert main(RUN + ["--out", str(out), "--restart-every", "2"] + SMALL) == 0
    state = json.load(open(out / "restart" / "state.json"))
    assert state["total"] == 4 and state["restart_file"] == "cycle_0004.restart"
    assert [p.name for p in (out / "restart").glob("*.restart")] == ["cycle_0004.restart"]
    assert (out / "breakage.csv").read_bytes() == (full_run / "breakage.csv").read_bytes()
    # resuming the restart of cycle 4 replays the last cycle (which breaks nothing)
    assert main(["--resume", str(out), "--quiet"]) == 0
    assert (out / "breakage.csv").read_bytes() == (full_run / "breakage.csv").read_bytes()


def test_programme_continued_past_its_end(full_run, tmp_path, monkeypatch):
    """A finished run of the first two levels, resumed with --levels giving a third, ends
    with the events, levels and gradings of the three-level run, bit for bit."""
    monkeypatch.chdir(REPO)
    out = tmp_path / "two"
    i = RUN.index("--levels")
    assert main(RUN[:i + 3] + RUN[i + 4:] + ["--out", str(out), "--restart-every", "1"]
                + SMALL) == 0
    assert len(_rows(out / "levels.csv")) == 2
    assert main(["--resume", str(out), "--quiet", "--levels"] + RUN[i + 1:i + 4]) == 0
    for name in ("breakage.csv", "levels.csv", "grading.csv"):
        assert (out / name).read_bytes() == (full_run / name).read_bytes(), name
    assert _summary(out) == _summary(full_run)
    state = json.load(open(out / "restart" / "state.json"))
    assert state["levels"] == [2e4, 1e5, 3e5]
    assert state["argv"][state["argv"].index("--levels"):][:4] == ["--levels", "20000.0",
                                                                   "100000.0", "300000.0"]


def test_friction_history_continues_on_the_fragments(full_run):
    """Contacts of a parent away from its crack continue on the fragment on their side
    with the same force, the tangential part included (|F_t| estimated as
    sqrt(|F|^2 - (kn delta)^2): the normal force is kn delta up to the damping of the
    nearly resting packing); a lost history would drop F_t."""
    events = _rows(full_run / "breakage.csv")
    kn = read_dump(full_run / "dumps" / "cycle_0001.dump").material["kn"]
    checked = frictional = 0
    for k in sorted({int(e["dump"]) for e in events}):
        pre = read_dump(full_run / "dumps" / f"cycle_{k:04d}.dump")
        post = read_dump(full_run / "dumps" / f"cycle_{k + 1:04d}.dump")
        cycle = [e for e in events if int(e["dump"]) == k]
        parents = {int(e["particle"]) for e in cycle}
        for e in cycle:
            pid, plus = map(int, e["fragments"].split())
            p0 = np.array([float(e["crack_x"]), float(e["crack_y"])])
            n = np.array([float(e["normal_x"]), float(e["normal_y"])])
            a = post.shape_of(pid).sphero_radius
            c, d = pre.contacts_of(pid), None
            for i in range(len(c["id"])):
                q = int(c["partner"][i])
                p = np.array([c["px"][i], c["py"][i]])
                s = float(np.dot(p - p0, n))
                if q in parents or abs(s) < 3 * a:
                    continue
                frag = pid if s < 0 else plus
                d = post.contacts_of(frag)
                j = np.flatnonzero((d["partner"] == q) & (np.hypot(d["px"] - p[0],
                                                                   d["py"] - p[1]) < 1e-9))
                assert j.size == 1, (pid, q, p)
                f0 = np.array([c["fx"][i], c["fy"][i]])
                f1 = np.array([d["fx"][j[0]], d["fy"][j[0]]])
                assert np.hypot(*(f1 - f0)) <= 1e-5 * np.hypot(*f0), (pid, frag, q, f0, f1)
                ft = math.sqrt(max(0.0, f0 @ f0 - (kn * c["delta"][i]) ** 2))
                checked += 1
                frictional += ft > 0.05 * np.hypot(*f0)
    assert checked >= 10 and frictional >= 3
    s = json.load(open(full_run / "summary.json"))["history"]
    assert 0 < s["continued"] <= s["parent_contacts"] and s["continued"] <= s["fragment_contacts"]


def test_stress_file_of_a_chosen_cycle(tmp_path, plugin_adds_shapes):
    from pybsem.results import read_results

    out = tmp_path / "stress"
    assert main(RUN[:-1] + ["--levels", "3e5", "--save-cycles", "1", "--out", str(out),
                            "--quiet"] + SMALL) == 0
    res = read_results(out / "stress" / "cycle_0001.h5")
    dump = read_dump(out / "dumps" / "cycle_0002.dump")
    with_contacts = sorted(int(i) for i in dump.ids if dump.particle(i)["ncontacts"] > 0)
    assert sorted(pid for _, pid in res) == with_contacts
    s1 = [float(np.max(r["max_principal"])) for r in res.values()]
    assert all(math.isfinite(v) for v in s1) and max(s1) > 1e5      # Pa, loaded grains
    assert not (out / "stress" / "cycle_0002.h5").exists()


@pytest.fixture(scope="module")
def stopped_run(tmp_path_factory, plugin_adds_shapes):
    """A run of the first two levels stopped after its first cycle (a state to resume)."""
    out = tmp_path_factory.mktemp("crush") / "stopped"
    i = RUN.index("--levels")
    assert main(RUN[:i + 3] + RUN[i + 4:] + ["--out", str(out), "--stop-after", "1"]
                + SMALL) == 0
    return out


@pytest.mark.parametrize("extra, message", [
    (["--resume", "DIR"], "state.json: no such file"),
    (["--resume", "DIR", "--strength", "1e6"], "only --quiet, --plot, --restart-every"),
    (["--resume", "RUN", "--levels", "2e4", "3e5"], "must begin with the run's own 2"),
    (["--resume", "RUN", "--levels", "2e4", "1e5"], "and add at least one"),
    (["--resume", "RUN", "--levels", "2e4", "1e5", "-5"], "must be > 0 N"),
    (["--stop-after=-1", "--strength", "1e6", str(INPUT)], "--stop-after must be >= 0"),
    (["--save-cycles", "0", "--strength", "1e6", str(INPUT)], "--save-cycles must be >= 1"),
    (["--single", "--strength", "1e6", "--restart-every", "2"], "options of the packing mode"),
    (["--single", "--strength", "1e6", "--density-scaling"], "options of the packing mode"),
    (["--resume", "RUN", "--density-scaling"], "only --quiet, --plot, --restart-every"),
])
def test_bad_resume_input(tmp_path, capsys, extra, message, stopped_run):
    args = [str(tmp_path / "run") if x == "DIR" else str(stopped_run) if x == "RUN" else x
            for x in extra]
    with pytest.raises(SystemExit) as exc:
        main(args + ["--out", str(tmp_path / "never")] if "--resume" not in args else args)
    assert exc.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "never").exists()


def test_corrupt_state_file(tmp_path, capsys, full_run):
    out = tmp_path / "bad"
    shutil.copytree(full_run, out, ignore=shutil.ignore_patterns("dumps"))
    (out / "restart").mkdir(exist_ok=True)
    (out / "restart" / "state.json").write_text("{not json")
    with pytest.raises(SystemExit):
        main(["--resume", str(out)])
    assert "not a state file of the crushing driver" in capsys.readouterr().err
