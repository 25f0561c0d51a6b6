"""The stability-matrix driver: outcomes are classified, never NaN-silent (fast cases only)."""

import math

from pybsem.validate import stability_bem as sb


def test_few_elements_outcomes():
    rows = sb.case_few(None)
    by = {r["variant"]: r for r in rows}
    two = by["disk n=2 default"]
    assert two["outcome"] == "error" and "n_elements" in two["detail"]
    for r in rows:
        assert r["outcome"] in ("ok", "error", "inaccurate", "warning")
        if r["outcome"] == "ok":
            assert math.isfinite(r["value"])


def test_imbalance_is_reported():
    rows = sb.case_imbalance(None)
    by = {r["variant"].split(" default")[0]: r for r in rows}
    assert by["disk 224 single force"]["outcome"] == "warning"
    assert "reported" in by["disk 224 1% force imbalance"]["detail"]
    assert all(r["outcome"] != "NaN" for r in rows)


def test_subprocess_wrapper_reports_a_crash():
    rows = sb.run_case("no-such-case", None, True, timeout=60)
    assert rows[0]["outcome"] == "killed" and "KeyError" in rows[0]["detail"]
