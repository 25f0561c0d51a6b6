"""The driver of the DEM stability matrix: each case in its own process with a timeout (a
crash or a hang becomes a recorded failure), the rows to CSV, then the figures and the
report section."""

import csv
import os
import time

from .cases_collision import case_dt, case_fast, case_kn
from .cases_contact import case_corner, case_mass, case_overlap, case_parallel
from .cases_quasistatic import case_quasistatic
from .figures import figures
from .report import markdown, write_section
from .scenes import CASES, fmt_g, plugin_available

FUNCS = {"kn": case_kn, "dt": case_dt, "mass": case_mass, "parallel": case_parallel,
         "corner": case_corner, "overlap": case_overlap, "fast": case_fast,
         "quasistatic": case_quasistatic}

QUICK = {"kn": dict(kns=(1e6, 1e8, 1e10, 1e11), phases=2), "dt": dict(dts=(2e-6, 1e-6, 5e-7), phases=4, durations=2),
         "mass": dict(factors=(0.2, 0.5, 0.8), steps=1000), "corner": dict(n=61),
         "fast": dict(vdt_a=(0.3, 2.0, 100.0)),
         "quasistatic": dict(variants=((0.7, 0.3, 50.0),), maxsteps=40000)}


def _selftest(mode="ok"):
    """For the tests of the isolation harness: 'ok', 'hang', 'crash', 'raise'."""
    if mode == "hang":
        time.sleep(3600)
    if mode == "crash":
        os._exit(3)
    if mode == "raise":
        raise RuntimeError("selftest")
    return dict(name="_selftest", rows=[])


FUNCS["_selftest"] = _selftest


def _child(name, kwargs, q):
    try:
        q.put(("ok", FUNCS[name](**kwargs)))
    except BaseException as exc:      # noqa: BLE001
        import traceback

        q.put(("error", f"{type(exc).__name__}: {exc}\n{traceback.format_exc()[-1500:]}"))


def run_isolated(name, kwargs, timeout):
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=_child, args=(name, kwargs, q))
    p.start()
    t0 = time.time()
    res = None
    while time.time() - t0 < timeout:
        try:
            res = q.get(timeout=1.0)
            break
        except Exception:      # noqa: BLE001
            if not p.is_alive():
                break
    if res is None and p.is_alive():
        p.kill()
        p.join()
        return dict(name=name, failed=f"timeout after {timeout:.0f} s (a hang)")
    p.join(timeout=30)
    if p.is_alive():      # a result was sent but the process does not end
        p.kill()
        p.join()
    if res is None:
        return dict(name=name, failed=f"the process died (exit code {p.exitcode}: a crash)")
    if res[0] == "error":
        return dict(name=name, failed=res[1])
    return res[1]


def write_csv(path, results):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["case", "row"])
        for r in results:
            for row in r.get("rows", []):
                w.writerow([r["name"], "; ".join(f"{k}={fmt_g(v, 6) if isinstance(v, float) else v}"
                                                  for k, v in row.items())])
            if r.get("failed"):
                w.writerow([r["name"], "FAILED: " + r["failed"]])



def run(out="docs", quick=False, cases=None, log=print, isolate=True, timeout=900):
    """Measure the cases, write OUT/figures/stability_dem_rows.csv, the figures, and the ## DEM
    section of OUT/stability.md. Returns the list of case results."""
    cases = list(cases or CASES)
    unknown = set(cases) - set(CASES)
    if unknown:
        raise ValueError(f"unknown DEM stability cases {sorted(unknown)} (known: {', '.join(CASES)})")
    missing = plugin_available()
    if missing:
        log(f"stability --part dem: the plugin is not available ({missing}); the plugin rows "
            "are left out")
    figdir = os.path.join(out, "figures")
    os.makedirs(figdir, exist_ok=True)
    results = []
    for name in cases:
        kw = QUICK.get(name, {}) if quick else {}
        t = time.time()
        log(f"stability dem: {name} ...")
        r = run_isolated(name, kw, timeout) if isolate else FUNCS[name](**kw)
        r["seconds"] = time.time() - t
        log(f"stability dem: {name} done in {r['seconds']:.1f} s" +
            (f" FAILED: {r['failed']}" if r.get("failed") else ""))
        results.append(r)
    write_csv(os.path.join(figdir, "stability_dem_rows.csv"), results)
    figs = figures(results, figdir)
    section = markdown(results, figs, out, plugin_missing=missing)
    write_section(os.path.join(out, "stability.md"), section)
    log(f"wrote {os.path.join(out, 'stability.md')} (## DEM)")
    return results


