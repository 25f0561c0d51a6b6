"""The DEM half of the stability matrix (pybsem/validate/stability_dem.py and
pybsem/validate/dem_matrix/, docs/stability.md "## DEM"): every case at a small size, on the
plugin (BSEM_PLUGIN or the installed one) and on the reference DEM, asserting the measured
numbers the section reports."""

import math
import time

import numpy as np
import pytest

from pybsem.validate import stability_dem as S

PLUGIN = S.plugin_available() is None
CODES = ["plugin", "reference"] if PLUGIN else ["reference"]


def _by(rows, **kw):
    return [r for r in rows if all(r[k] == v for k, v in kw.items())]


def test_plugin_is_measured():
    if not PLUGIN:
        pytest.skip(f"plugin not available: {S.plugin_available()}")
    assert [c[0] for c in S.codes()] == ["plugin", "reference"]


def test_kn_guard_refuses_before_the_run_blows_up():
    r = S.case_kn(kns=(1e9, 1e10, 1e11), phases=2, kinds=("disks",))
    for code in CODES:
        ok, refused, blow = (_by(r["rows"], code=code, kn=k)[0] for k in (1e9, 1e10, 1e11))
        assert ok["guard"] == "runs" and ok["unguarded"] == "ok"
        for row in (refused, blow):
            assert row["guard"].startswith("refused: ")
            assert "exceeds" in row["guard"] and "1e-05 s" in row["guard"]
        # the limit named in the message: 0.2 * 2 sqrt(m / kn), m = 2500 * pi * 0.02^2
        assert "7.08982e-06" in refused["guard"]
        assert refused["dt_limit"] == pytest.approx(0.4 * math.sqrt(math.pi / 1e10), rel=1e-12)
        # unguarded: inaccurate at omega dt = 0.8, multiplied energy past omega dt = 2
        assert 0.05 < abs(refused["E1_E0_max"] - 1) < 0.2
        assert blow["omega_dt"] > 2 and blow["E1_E0_max"] > 10
        assert blow["unguarded"].startswith("blows up")


def test_collision_error_orders():
    r = S.case_dt(dts=(2e-6, 1e-6, 5e-7, 2.5e-7), phases=8, durations=4)
    for code in CODES:
        for label in ("disks, elastic", "polygons, elastic", "polygons-offset, elastic"):
            row = _by(r["rows"], code=code, collision=label)[0]
            assert 1.9 < row["order"] < 2.1, row
        damped = _by(r["rows"], code=code, collision="disks, damp_normal 0.3")[0]
        assert 0.9 < damped["order"] < 1.4, damped
    if PLUGIN:     # the two codes agree on every error
        for label in {x["collision"] for x in r["rows"]}:
            a = _by(r["curves"], code="plugin", label=label)[0]["err"]
            b = _by(r["curves"], code="reference", label=label)[0]["err"]
            assert np.allclose(a, b, rtol=1e-6), label


def test_exact_rebound_of_the_clamped_dashpot():
    # zeta = 0: elastic; small zeta: close to the unclamped exp(-zeta pi / sqrt(1 - zeta^2))
    assert S.exact_rebound_disks(1.0, 6e8, 1.5, 0.0) == 1.0
    e = S.exact_rebound_disks(1.0, 6e8, 1.5, 0.01)
    assert e == pytest.approx(math.exp(-0.01 * math.pi / math.sqrt(1 - 1e-4)), rel=2e-3)
    assert S.exact_rebound_disks(1.0, 6e8, 1.5, 0.3) < math.exp(-0.3 * math.pi / math.sqrt(0.91)) + 0.1


def test_mass_ratio_stable_at_the_guard_and_the_predicted_limit():
    f_disk, k_disk = S.predicted_factor("disks")
    assert f_disk == pytest.approx(1 / math.sqrt(2), rel=1e-6)    # two springs kn on m_min
    assert k_disk == pytest.approx(2.0, rel=1e-6)
    r = S.case_mass(factors=(0.2, 0.45, 0.55), steps=1500, kinds=("squares",))
    for code in CODES:
        rows = {x["factor"]: x for x in _by(r["rows"], code=code)}
        assert rows[0.2]["mass_ratio"] == pytest.approx(1000, rel=1e-9)
        assert rows[0.2]["outcome"] == "stable" and rows[0.45]["outcome"] == "stable"
        assert rows[0.55]["outcome"] != "stable"
        assert 0.45 < rows[0.2]["predicted"] < 0.55


def test_near_parallel_edges_are_continuous():
    r = S.case_parallel(angles=(-1e-3, 0.0, 1e-6, 1e-3))
    for code in CODES:
        rows = _by(r["rows"], code=code)
        assert all(x["continuous"] for x in rows), [x for x in rows if not x["continuous"]]
        off0 = _by(rows, layout="offset", angle=0.0)[0]
        al0 = _by(rows, layout="aligned", angle=0.0)[0]
        assert off0["Fy"] == pytest.approx(2 * S.KN * 1e-4, rel=1e-9)     # two contacts
        assert al0["Fy"] == pytest.approx(4 * S.KN * 1e-4, rel=1e-9)      # v2: corners twice
        # first order in the angle: dF(1e-6) is 1e-3 of dF(1e-3)
        a, b = _by(rows, layout="offset", angle=1e-6)[0], _by(rows, layout="offset", angle=1e-3)[0]
        assert a["dF"] / b["dF"] == pytest.approx(1e-3, rel=0.01)
    v1 = _by(r["rows"], code="reference v1", layout="aligned", angle=1e-6)[0]
    assert not v1["continuous"] and v1["dF"] == pytest.approx(2 * S.KN * 1e-4, rel=1e-3)


def test_vertex_over_a_corner():
    r = S.case_corner(n=61)
    for code in CODES:
        row = _by(r["rows"], code=code)[0]
        assert row["jump_over_kn_delta"] < 1e-4
        assert row["max_dF_per_kn_step"] < 2.0
    v1 = _by(r["rows"], code="reference v1")[0]
    assert v1["jump_over_kn_delta"] == pytest.approx(1.0, rel=1e-2)


def test_overlap_warning_then_core_error():
    r = S.case_overlap(ratios=(0.99, 1.01, 1.99, 2.01))
    for code in CODES:
        rows = {x["delta_a"]: x for x in _by(r["rows"], code=code)}
        assert rows[0.99]["outcome"] == "ok"
        assert rows[1.01]["outcome"] == "warning" and "1.01" in rows[1.01]["message"]
        assert rows[1.99]["outcome"] == "warning"
        for k in (0.99, 1.01, 1.99):
            assert rows[k]["Fy_over_2kn_delta"] == pytest.approx(1.0, rel=1e-9)
        assert rows[2.01]["outcome"] == "error"
        assert ("inside the core of particle" in rows[2.01]["message"] and
                "time step too large or kn too small" in rows[2.01]["message"])
        assert not any(x["outcome"] == "NaN" for x in rows.values())


def test_fast_particles():
    r = S.case_fast(vdt_a=(0.1, 0.3, 0.5, 2.0, 300.0))
    for code in CODES:
        rows = {x["vdt_over_a"]: x for x in _by(r["rows"], code=code, scene="octagons")}
        assert rows[0.1]["outcome"] == "ok" and rows[0.1]["E1_E0"] == pytest.approx(1, abs=1e-3)
        # the warning reports the overlap the energy balance predicts
        assert rows[0.3]["outcome"] == "warning"
        assert rows[0.3]["warned_delta_a"] == pytest.approx(rows[0.3]["predicted_delta_a"], rel=0.01)
        assert rows[0.5]["outcome"] == "error" and "inside the core" in rows[0.5]["message"]
        # 30 cm per step: the octagons used to jump over each other silently; the per-step
        # displacement check (contact-model.md 6) stops the run at the first step
        assert rows[300.0]["outcome"] == "error"
        assert "moves 0.15 m in one step at step 1" in rows[300.0]["message"]
        assert "can pass through each other" in rows[300.0]["message"]
        disks = {x["vdt_over_a"]: x for x in _by(r["rows"], code=code, scene="disks")}
        assert disks[0.1]["outcome"] == "ok"
        # disks used to pass through each other warned only: now the disk-in-disk error...
        for q in (0.3, 0.5):
            assert disks[q]["outcome"] == "error"
            assert "the centre of disk 1 is inside disk 2" in disks[q]["message"]
        # ...or, faster, the displacement check before they meet
        for q in (2.0, 300.0):
            assert disks[q]["outcome"] == "error" and "in one step" in disks[q]["message"]
        # a failure is a clear error, never a silent (or warned) pass-through or a NaN
        for x in list(rows.values()) + list(disks.values()):
            assert x["outcome"] in ("ok", "warning", "error"), x


def test_quasistatic_small_uniaxial():
    r = S.case_quasistatic(variants=((0.7, 0.3, 50.0),), maxsteps=40000)
    rows = r["rows"]
    ref = _by(rows, code="reference (uniaxial_scene, seed 1)")[0]
    assert isinstance(ref["steps"], int) and ref["steps"] <= 20000
    if PLUGIN and S.uniaxial_drag_keyword() == "damp_viscous":
        plug = [x for x in rows if x["code"].startswith("plugin")][0]
        assert isinstance(plug["steps"], int) and plug["steps"] <= 40000, plug


def test_write_section_keeps_the_other_sections(tmp_path):
    p = tmp_path / "stability.md"
    head = "# Stability matrix\n\nintro\n\n## BEM (x)\n\nbem text | a |\n"
    tail = "## Later\n\nkept\n"
    p.write_text(head + "\n## DEM (old)\n\nold text\n\n" + tail)
    S.write_section(str(p), "## DEM (new)\n\nnew text\n")
    text = p.read_text()
    assert text.startswith(head) and text.endswith(tail)
    assert "old text" not in text and "new text" in text
    # appended when absent
    q = tmp_path / "b.md"
    q.write_text(head)
    S.write_section(str(q), "## DEM\n\nx\n")
    assert q.read_text() == head + "\n## DEM\n\nx\n"


def test_command_writes_the_section_and_figure(tmp_path):
    (tmp_path / "stability.md").write_text("# Stability matrix\n\n## BEM (kept)\n\nbem\n")
    res = S.run(out=str(tmp_path), quick=True, cases=["corner", "overlap"], log=lambda *a: None,
                isolate=True, timeout=300)
    assert not any(r.get("failed") for r in res), res
    text = (tmp_path / "stability.md").read_text()
    assert text.startswith("# Stability matrix\n\n## BEM (kept)\n\nbem\n")
    assert "## DEM" in text and "A vertex crossing a corner" in text
    assert "inside the core of particle" in text
    assert (tmp_path / "figures" / "stability_dem_corner.png").stat().st_size > 10000
    assert (tmp_path / "figures" / "stability_dem_rows.csv").exists()
    with pytest.raises(ValueError, match="unknown DEM stability cases"):
        S.run(out=str(tmp_path), cases=["nope"])


@pytest.mark.parametrize("mode, timeout, expected", [
    ("hang", 2, "timeout after 2 s (a hang)"),
    # a crash is seen when the process dies, long before the timeout (which only has to
    # cover the child's start-up on a loaded machine)
    ("crash", 120, "the process died (exit code 3: a crash)")])
def test_isolation_records_hangs_and_crashes(mode, timeout, expected):
    t = time.time()
    r = S.run_isolated("_selftest", {"mode": mode}, timeout=timeout)
    assert r["failed"].startswith(expected), r
    if mode == "crash":
        assert time.time() - t < timeout / 2
