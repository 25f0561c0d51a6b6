"""The ``## DEM`` section of ``stability.md``: a summary table (what happened, verdict) and
one detailed table per case, from the case results; :func:`write_section` replaces that
section in the file and keeps the rest byte for byte."""

import os
import re
import tempfile
import time

import numpy as np

from ..._files import atomic_write_text
from .scenes import CASES, REPO, fmt_g

SECTION = "## DEM"


def _table(rows, cols, fmt=None, heads=None):
    fmt = fmt or {}
    heads = heads or {}
    out = ["| " + " | ".join(heads.get(c, c) for c in cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        cells = []
        for c in cols:
            v = r.get(c, "")
            if isinstance(v, bool):
                v = "yes" if v else "**no**"
            elif isinstance(v, (float, np.floating)):
                v = fmt.get(c, "{:.3g}").format(float(v)) if np.isfinite(v) else (
                    "NaN" if np.isnan(v) else str(v))
            v = str(v).replace("|", "/").replace("\n", " ")
            cells.append(v)
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def _short(msg, n=150):
    msg = re.sub(r"\s*\([^()]*\.cpp:\d+\)", "", str(msg))
    return msg if len(msg) <= n else msg[:n - 3] + "..."


def _merge(pairs):
    """[(code, text)] -> texts, 'plugin and reference: text' where the codes agree."""
    out, seen = [], {}
    for code, text in pairs:
        seen.setdefault(text, []).append(code)
    for text, cs in seen.items():
        out.append(f"{' and '.join(cs)}, {text}")
    return out


def _md_kn(r):
    rows = r["rows"]
    out, summ = [], []
    for code in sorted({x["code"] for x in rows}):
        for scene in ("disks", "polygons"):
            rs = [x for x in rows if x["code"] == code and x["scene"] == scene]
            if not rs:
                continue
            refused = [x["kn"] for x in rs if x["guard"].startswith("refused")]
            bad = [x["kn"] for x in rs if x["unguarded"] != "ok"]
            blow = [x["kn"] for x in rs if x["unguarded"].startswith(("blows", "error", "NaN"))]
            summ.append(dict(code=code, scene=scene, refused=min(refused) if refused else None,
                             bad=min(bad) if bad else None, blow=min(blow) if blow else None))
    tab = []
    for x in rows:
        g = x["guard"]
        tab.append(dict(x, guard=("refused" if g.startswith("refused") else g),
                        E=f"{fmt_g(x['E1_E0_min'], 4)} ... {fmt_g(x['E1_E0_max'], 4)}"))
    out.append(_table(tab, ["code", "scene", "kn", "omega_dt", "dt_limit", "guard", "E", "unguarded"],
                      {"kn": "{:.0e}", "omega_dt": "{:.3g}", "dt_limit": "{:.3g}"},
                      {"omega_dt": "omega dt", "dt_limit": "guard limit (s)",
                       "guard": "default guard (dt_safety 0.2)",
                       "E": "unguarded E1/E0 (min ... max over phases)",
                       "unguarded": "unguarded outcome"}))
    msgs = {}
    for x in rows:
        if x["guard"].startswith("refused") and x["code"] not in msgs:
            msgs[x["code"]] = x["guard"][len("refused: "):]
    out.append("")
    out.append("The guard's messages (first refusal):")
    out.append("")
    for c, m in msgs.items():
        out.append(f"- {c}: `{_short(m, 400)}`")
    lines = _merge([(s["code"], f"{s['scene']}: the guard refuses from kn = {fmt_g(s['refused'])}; "
                     f"unguarded, the energy error exceeds 5 % from kn = {fmt_g(s['bad'])} and "
                     f"the energy multiplies (x > 2) from kn = {fmt_g(s['blow'])}") for s in summ])
    ok = all(s["refused"] is not None and (s["bad"] is None or s["refused"] <= s["bad"])
             for s in summ)
    return "\n".join(out), "; ".join(lines), ("ok: the guard refuses first" if ok else
                                              "**fix**: an unguarded failure below the guard")


def _md_dt(r):
    rows = r["rows"]
    out = [_table(rows, ["code", "collision", "measure", "errors", "ratios", "order",
                         "energy_errors"],
                  {"order": "{:.2f}"},
                  {"errors": "error at dt = " + " / ".join(f"{d:g}" for d in r["dts"]) + " s",
                   "ratios": "ratios on halving", "order": "order (last 3 dt)",
                   "energy_errors": "energy error"})]
    out.append("")
    out.append("![error against dt](figures/stability_dem_dt.png)")
    summ = "; ".join(_merge([(x["code"], f"{x['collision']}: order {x['order']:.2f}")
                             for x in rows]))
    el = [x["order"] for x in rows if "elastic" in x["collision"]]
    dm = [x["order"] for x in rows if "damp" in x["collision"]]
    ok = all(1.8 < o < 2.2 for o in el) and all(0.8 < o < 1.4 for o in dm)
    verdict = ("ok: second order elastic, first order with the dashpot (its force jumps "
               "from 0 to c v_n at the first contact)" if ok else "**unexpected orders**")
    return "\n".join(out), summ, verdict


def _md_mass(r):
    rows = r["rows"]
    det = [dict(x, outcome=_short(x["outcome"], 110),
                v_growth=(x["v_growth"] if not str(x["outcome"]).startswith("error") or
                          x["v_growth"] > 0 else "")) for x in rows if x["factor"] != "summary"]
    out = [_table(det, ["scene", "code", "mass_ratio", "factor", "dt", "outcome", "v_growth",
                        "predicted"],
                  {"dt": "{:.3g}", "v_growth": "{:.3g}", "predicted": "{:.3f}",
                   "mass_ratio": "{:.0f}"},
                  {"factor": "f = dt / (2 sqrt(m_min/kn))", "v_growth": "max |v| / v_0",
                   "predicted": "predicted largest stable f"})]
    lines, silent = [], []
    for x in rows:
        if x["factor"] == "summary":
            lines.append((x["code"], f"{x['scene']}: {x['outcome']} (linearised "
                          f"prediction {x['predicted']:.3f}, guard 0.2)"))
    lines = _merge(lines)
    for x in det:
        if x["outcome"] == "unstable" and x["v_growth"] > 1e6:
            silent.append(f"{x['code']} {x['scene']} at f = {x['factor']}: |v| x {x['v_growth']:.2g}"
                          " with no error")
    preds = [x["predicted"] for x in rows if x["factor"] == "summary"]
    stable_guard = all(x["outcome"] == "stable" for x in det if x["factor"] == 0.2)
    verdict = (f"ok at the guard's dt (margin {min(preds) / 0.2:.2g} or more)" if stable_guard
               else "**unstable at the guard's dt**")
    if silent:
        verdict += "; above it (dt_safety raised) **silent growth in " + \
            ", ".join(sorted({s.split(' at ')[0] for s in silent})) + "** (fix 2)"
    return "\n".join(out), "; ".join(lines), verdict, silent


def _md_parallel(r):
    rows = r["rows"]
    out = [_table(rows, ["code", "layout", "angle", "Fx", "Fy", "torque", "dF", "dF_bound",
                         "dtorque", "dtorque_bound", "continuous"],
                  {"angle": "{:g}", "Fx": "{:.6g}", "Fy": "{:.7g}", "torque": "{:.6g}",
                   "dF": "{:.3g}", "dF_bound": "{:.3g}", "dtorque": "{:.3g}",
                   "dtorque_bound": "{:.3g}"},
                  {"angle": "angle (rad)", "Fx": "Fx on B (N)", "Fy": "Fy on B (N)",
                   "torque": "torque on B (N m)", "dF": "abs(F - F(0))",
                   "dF_bound": "bound 4 kn (H+a) abs(angle)", "dtorque": "abs(tau - tau(0))",
                   "dtorque_bound": "bound", "continuous": "within bound"})]
    bad = sorted({(x["code"], x["layout"]) for x in rows if not x["continuous"]})
    summ = ("within the Lipschitz bound at every angle for " +
            ", ".join(sorted({x["code"] for x in rows} - {b[0] for b in bad})))
    if bad:
        summ += "; jumps (outside the bound at 1e-6 rad): " + ", ".join(f"{c} {l}" for c, l in bad)
    plug_bad = [b for b in bad if b[0] == "plugin"]
    ref_bad = [b for b in bad if b[0] == "reference"]
    verdict = "ok (plugin and reference)" if not plug_bad and not ref_bad else "**fix**: jumps"
    if any(b[0] == "reference v1" for b in bad):
        verdict += "; v1 jumps at aligned corners (why v2)"
    return "\n".join(out), summ, verdict


def _md_corner(r):
    rows = r["rows"]
    out = [_table(rows, ["code", "max_force", "max_step_dF", "step", "max_dF_per_kn_step",
                         "jump_at_corner", "jump_over_kn_delta"],
                  {"max_force": "{:.4g}", "max_step_dF": "{:.4g}", "step": "{:.3g}",
                   "max_dF_per_kn_step": "{:.3g}", "jump_at_corner": "{:.3g}",
                   "jump_over_kn_delta": "{:.3g}"},
                  {"max_force": "max abs(F) (N)", "max_step_dF": "max abs(dF) between samples (N)",
                   "step": "sample step (m)", "max_dF_per_kn_step": "max abs(dF) / (kn step)",
                   "jump_at_corner": "abs(F(+1e-9 m) - F(-1e-9 m)) at the corner (N)",
                   "jump_over_kn_delta": "jump / (kn delta0)"})]
    out.append("")
    out.append("![force along the path over the corner](figures/stability_dem_corner.png)")
    summ = "; ".join(f"{x['code']}: jump at the corner {x['jump_at_corner']:.3g} N "
                     f"({x['jump_over_kn_delta']:.2g} kn delta0)" for x in rows)
    pl = [x for x in rows if x["code"] in ("plugin", "reference")]
    ok = all(x["jump_over_kn_delta"] < 1e-3 for x in pl)
    verdict = ("ok: continuous (v2) in the plugin and the reference; v1 jumps by kn delta0"
               if ok else "**fix**: the force jumps")
    return "\n".join(out), summ, verdict


def _md_overlap(r):
    rows = [dict(x, message=_short(x["message"], 220)) for x in r["rows"]]
    out = [_table(rows, ["code", "delta_a", "outcome", "Fy_over_2kn_delta", "message"],
                  {"delta_a": "{:g}", "Fy_over_2kn_delta": "{:.12g}"},
                  {"delta_a": "delta / a", "Fy_over_2kn_delta": "Fy / (2 kn delta)"})]
    nan = [x for x in r["rows"] if x["outcome"] == "NaN"]
    first_warn = {}
    first_err = {}
    for x in r["rows"]:
        if x["outcome"] == "warning":
            first_warn.setdefault(x["code"], x["delta_a"])
        if x["outcome"] == "error":
            first_err.setdefault(x["code"], x["delta_a"])
    summ = "; ".join(_merge([(c, f"exact kn delta up to the core, the warning from delta/a = "
                                 f"{first_warn.get(c)}, the core error from {first_err.get(c)}")
                             for c in sorted({x['code'] for x in r['rows']})]))
    verdict = "ok: warning, then the documented error; no NaN" if not nan else "**NaN**"
    return "\n".join(out), summ, verdict


def _md_fast(r):
    rows = [dict(x, message=_short(x["message"], 160)) for x in r["rows"]]
    out = [_table(rows, ["code", "scene", "vdt_over_a", "v", "predicted_delta_a", "outcome",
                         "warned_delta_a", "E1_E0", "message"],
                  {"vdt_over_a": "{:g}", "v": "{:g}", "predicted_delta_a": "{:.3g}",
                   "warned_delta_a": "{:.3g}", "E1_E0": "{:.4g}"},
                  {"vdt_over_a": "v dt / a", "v": "v_rel (m/s)",
                   "predicted_delta_a": "predicted max delta/a", "warned_delta_a":
                   "largest delta/a (warning)", "E1_E0": "E1/E0"})]
    silent = [x for x in r["rows"] if "silent" in x["outcome"]]
    warned_through = [x for x in r["rows"] if x["outcome"] == "tunnelled, warning"]
    parts = []
    for code in sorted({x["code"] for x in r["rows"]}):
        for scene in ("octagons", "disks"):
            s = [x for x in silent if x["code"] == code and x["scene"] == scene]
            w = [x for x in warned_through if x["code"] == code and x["scene"] == scene]
            if s or w:
                parts.append(f"{code} {scene}: through each other with only the warning from "
                             f"v dt/a = {min(x['vdt_over_a'] for x in w):g}" if w else
                             f"{code} {scene}: ")
                if s:
                    parts[-1] += (("; " if w else "") + "silently from v dt/a = "
                                  f"{min(x['vdt_over_a'] for x in s):g}")
    summ = "; ".join(parts) or "no tunnelling"
    clear = all(x["outcome"] in ("ok", "warning", "error") for x in r["rows"])
    verdict = ("**fix** (silent tunnelling; disks pass through each other with a warning "
               "only): a per-step displacement check (fix 1)" if silent or warned_through else
               "ok: every failure is a clear error (the per-step displacement check, the "
               "disk-in-disk and core errors of `contact-model.md` 6)" if clear else "ok")
    return "\n".join(out), summ, verdict


def _md_qs(r):
    rows = r["rows"]
    out = [_table(rows, ["code", "damp_local", "damp_normal", "drag", "steps", "wall_s"],
                  {"wall_s": "{:.1f}"}, {"wall_s": "wall time (s)"})]
    parts = []
    for code in dict.fromkeys(x["code"] for x in rows):
        rs = [x for x in rows if x["code"] == code]
        parts.append(f"{code.split(' ')[0]}: " + ", ".join(
            f"{x['damp_local']:g}/{x['damp_normal']:g}/{x['drag'].split()[1]} "
            f"{str(x['steps']).replace(' (', ' in ').rstrip(')')}" for x in rs))
    summ = "damp_local/damp_normal/damp_viscous -> steps; " + "; ".join(parts)
    nodrag = [x for x in rows if x["drag"].split()[1] == "0" and str(x["steps"]).startswith("no")]
    err = [x for x in rows if str(x["steps"]).startswith("error")]
    verdict = ("**error**" if err else
               "ok; without damp_viscous not always reached (particles without contacts keep "
               "moving, `reference-dem.md`)" if nodrag else "ok") if rows else "not run"
    return "\n".join(out), summ, verdict


TITLES = {
    "kn": "kn from 1e6 to 1e11 N/m at dt = 1e-5 s",
    "dt": "Time-step sweep: the order of a collision's error",
    "mass": "Mass ratio 1:1000 between neighbours",
    "parallel": "Near-parallel edges",
    "corner": "A vertex crossing a corner",
    "overlap": "Overlaps approaching the sphero-radius",
    "fast": "A fast particle (v dt comparable to a)",
    "quasistatic": "Steps to the quasi-static criteria against the damping",
}

INTRO = {
    "kn": "Two collisions at a closing speed of 1 m/s, frictionless, undamped: two disks "
          "(R = 2 cm, 3.14 kg) head-on, and a diamond's vertex onto a square's face (squares of "
          "2 cm core, a = 1 mm, 1.21 kg; the diamond spinning at 5 rad/s). `guard`: a run with "
          "the default `dt_safety 0.2`; `unguarded`: `dt_safety 1e6`, the largest and smallest "
          "E1/E0 (energy after / before the collision) over 4 impact phases. omega dt = "
          "sqrt(2 kn / m) dt; the Verlet limit of one spring is omega dt = 2, the guard's "
          "0.2 * 2 sqrt(m_min / kn) is omega dt = 0.57 for two equal bodies.",
    "dt": "The same collisions (and one 3 mm off the centres, where both bodies start "
          "rotating; and disks with `damp_normal 0.3`), dt halved from 8e-6 s (the guard's limit "
          "is 1.8e-5 s for the squares). Disks: the relative rebound speed against the exact one "
          "(the elastic speed, or the clamped spring-dashpot's, solved in closed form); polygons: "
          "the energy after the collision against the energy before (exact for frictionless, "
          "undamped contacts). Each error is the largest over a 2-D phase ensemble "
          "(8 entry phases x 4 exit phases, see `case_dt`): with a single run the entry and exit "
          "kinks' errors add or cancel with frac(T_c / dt), and the ratios scatter from 0.3 to 60.",
    "mass": "A light particle on the floor wall, a heavy one on it (1000 times its mass), the "
            "bar on top pushing with 2 kN; static equilibrium, frictionless, undamped; the "
            "light one is given 1 mm/s (and 1 rad/s for the square) and the run lasts 3000 "
            "steps. Disks: R = 2 cm on R = 0.63 mm; squares: 3.3 cm core (a = 1 mm) on "
            "0.92 mm (a = 0.1 mm). dt = f * 2 sqrt(m_min / kn): f = 0.2 is the guard's dt (it "
            "uses m_min); above it `dt_safety` is raised to f. 'unstable': the light one's "
            "|v| grew more than 100 times. The prediction is 1 / (omega_max sqrt(m_min / kn)), "
            "omega_max^2 the largest eigenvalue of M^-1 K of the light particle's three degrees "
            "of freedom, K by central differences of the reference forces.",
    "parallel": "Square B above square A (2 cm cores, a = 1 mm), faces overlapping by "
                "delta0 = 0.1 mm, B rotated by the angle about its centre; static force "
                "evaluations (`run 0`). 'offset': B shifted by half a side (a vertex of each on "
                "the other's face: two vertex-edge contacts); 'aligned': corners above corners "
                "(the mutual vertex-vertex state at angle 0). The bound is the Lipschitz "
                "constant of the overlaps (each contact's delta moves by at most (H + a) "
                "abs(angle)) for up to 4 contacts.",
    "parallel_after": "",
    "corner": "A diamond's bottom vertex slides at a fixed height over square A's top-right "
              "corner (overlap delta0 = 0.5 mm with the face; x - H from -3 to 3 mm, 241 static "
              "evaluations), in the plugin, the reference (contact model v2) and the reference with "
              "`rules=\"v1\"`.",
    "overlap": "Square B above A, offset by half a side (two vertex-edge contacts of overlap "
               "delta each, both a = 1 mm): a static evaluation at each delta/a. delta = 2a "
               "puts B's vertex on A's core (floating point puts it just inside).",
    "fast": "Two octagons (the paper's shape, a = 1 mm, 3.14 kg) closing head-on (a vertex onto "
            "a face through both centres), and two disks (a = R = 2 cm), kn = 6e8, dt = 1e-5 s "
            "(the guard allows up to 2.9e-5 s), from a gap of v dt / 2, at relative speeds v with "
            "v dt / a from 0.1 to 300. Predicted largest overlap v sqrt(m_eff / kn) (energy "
            "balance). 'tunnelled': B ends on A's far side.",
    "quasistatic": "Steps until every particle (and the bar) meets `contact-model.md` 7's criteria, 4 x 3 "
                   "octagons under the bar (-2e5 N): the plugin runs `inputs/uniaxial.in` "
                   "(`-var nx 4 -var alpha .. -var zeta .. -var gamma ..`, hex layout, checks every "
                   "100 steps), the reference `uniaxial_scene(octagon, 4, 3, seed=1)` (staggered, "
                   "checks every 1000 steps); the two layouts and orientations differ, so compare "
                   "columns, not codes. Cap: 1e5 steps.",
}


def machine_line(plugin_missing):
    import platform
    import subprocess

    try:
        rev = subprocess.run(["git", "-C", REPO, "log", "-1", "--format=%h", "--", "lammps_plugin"],
                             capture_output=True, text=True, timeout=10).stdout.strip()
    except Exception:      # noqa: BLE001
        rev = ""
    if plugin_missing:
        plug = f"plugin not available ({plugin_missing})"
    else:
        from ...lammps_plugin import plugin_path

        info = ""
        try:
            from ...lammps_plugin import open_lammps

            with tempfile.TemporaryDirectory() as d:
                scr = os.path.join(d, "screen.txt")
                lmp = open_lammps(["-log", "none", "-screen", scr, "-nocite"])
                lmp.command("bsem_info")
                lmp.close()
                info = [ln.strip() for ln in open(scr) if ln.startswith("pybsem LAMMPS plugin")][0]
        except Exception:      # noqa: BLE001
            pass
        where = ("`BSEM_PLUGIN`" if os.environ.get("BSEM_PLUGIN") else
                 f"`{os.path.basename(os.path.dirname(plugin_path()))}/bsemplugin.so`")
        plug = (f"{info or 'plugin'}, loaded from {where}"
                + (f" (the source tree's lammps_plugin/ last commit: {rev})" if rev else ""))
    return (f"{time.strftime('%Y-%m-%d', time.gmtime())}, {plug}, reference `pybsem.dem` (numba), "
            f"Python {platform.python_version()}, {os.cpu_count()} cores (shared)")


def markdown(results, figs, out="docs", plugin_missing=None):
    by = {r["name"]: r for r in results}
    md = {"kn": _md_kn, "dt": _md_dt, "mass": _md_mass, "parallel": _md_parallel,
          "corner": _md_corner, "overlap": _md_overlap, "fast": _md_fast, "quasistatic": _md_qs}
    parts = [SECTION + " (LAMMPS plugin and `pybsem.dem`)", "",
             "Measured by `PYTHONPATH=. python -m pybsem.validate stability --part dem --out docs` "
             "(`pybsem/validate/stability_dem.py` and `pybsem/validate/dem_matrix/`; set `BSEM_PLUGIN` to measure another build); "
             "every row is in `docs/figures/stability_dem_rows.csv`, and `tests/test_stability_dem.py` "
             "asserts each case at a smaller size. Each case runs in its own process with a "
             "timeout, so a crash or a hang would be recorded as such. The plugin is driven "
             "through the `lammps` Python module (`pybsem.lammps_plugin.open_lammps`), the "
             "quasi-static case through the wheel's `lmp` binary. Both codes follow contact model v2 "
             "(`contact-model.md`); `reference v1` is `pybsem.dem.Scene(rules=\"v1\")`.",
             "", "Run: " + machine_line(plugin_missing) + ".", "",
             "Unless a case says otherwise: kn = 6e8 N/m, frictionless (so that the energy is "
             "conserved), density 2500 kg/m^3, thickness 1 m.", "",
             "### Summary", "", "| case | what happened | verdict |", "|---|---|---|"]
    details = []
    silent_mass = []
    for name in CASES:
        r = by.get(name)
        if r is None:
            continue
        if r.get("failed"):
            parts.append(f"| {TITLES[name]} | the case failed: {_short(r['failed'], 300)} | "
                         "**failed** |")
            details += ["", f"### {TITLES[name]}", "", "Failed: `" + _short(r["failed"], 600) + "`"]
            continue
        res = md[name](r)
        if name == "mass":
            table, summ, verdict, silent_mass = res
        else:
            table, summ, verdict = res
        parts.append(f"| {TITLES[name]} | {summ.replace('|', '/')} | {verdict} |")
        details += ["", f"### {TITLES[name]}", "", INTRO[name], "", table]
        if name == "mass" and silent_mass:
            details += ["", "Silent growth (no error, no NaN yet): " + "; ".join(silent_mass) + "."]
    parts += details
    parts += ["", "### Fixes that followed from the matrix", "", FIXES.strip(), ""]
    return "\n".join(parts)


FIXES = """
Status: fixes 1-5 are implemented in both codes (`contact-model.md` section 6,
`fix_bsem_nve2d.md`, `pair_bsem.md`); the tables above are measured with them. The text
below is the finding as it was measured before.

1. **A per-step displacement check** (`lammps_plugin/fix_bsem_nve2d.cpp`, and
   `pybsem/dem/scene.py` `Scene.step` for the reference; `contact-model.md` section 6). Neither code
   notices a particle that moves too far in one step. Octagons closing at v dt = 300 a
   (30 cm per step) jump over each other without a message, and so do disks from
   v dt = 10 a. Disks have no core, so no core error: from v dt = 0.5 a they pass through
   each other with only the overlap warning (table "A fast particle"). The time-step guard
   cannot see this, because it does not know the speeds. At the guard's dt
   (dt <= 0.4 sqrt(m_min / kn)) a head-on impact overlaps by
   v sqrt(m_eff / kn) >= v dt sqrt(m_eff / m_min) / 0.4 >= 1.77 v dt (m_eff >= m_min / 2),
   so v dt > 0.57 a always ends beyond the sphero-radius and v dt > 1.13 a in the core,
   whatever kn is. Proposal: after the drift of each step (`initial_integrate`; in the
   reference, inside the step kernel), compute `s_max = max_i (|v_i| + |omega_i| r_i) dt`,
   with r_i the bounding radius (two particles close by up to 2 s_max per step).
   - If `2 s_max > a_min / 2`, warn once per run: "fix bsem/nve2d: particle I moved S m in
     one step (|v| = V m/s): two particles can close by more than a_min/2 = X m per step,
     and an impact then overlaps beyond the sphero-radius; reduce the time step".
   - If `2 s_max > w_min / 2`, stop with the error "... moved S m in one step: particles can
     close by more than half the smallest particle width W m per step, so contacts can be
     missed (particles may pass through each other); reduce the time step". Here w_min is
     the smallest particle width: twice the core's inradius plus 2a, or 2R for a disk. Two
     particles can then never cross each
     other within one step unseen.
2. **A disk's or vertex's centre on the wrong side of a wall or of the bar**
   (`pybsem/dem/kernels.py` and `reference_numpy.py`, wall and bar detection; `contact-model.md`
   section 6). The plugin stops with "fix bsem/wall: the centre of particle I (x, y) is on
   the wrong side of the ylo wall at y = 0 at step N: it went through (time step too large
   or kn too small) or started there". The reference carries on: see "Silent growth" under
   the mass-ratio table (the light disk pushed through the floor, its speed multiplied
   without an error or a NaN, so far). Proposal: in both detections, treat a signed
   distance `d <= 0` from a wall or the bar as an error (in the reference, a `ContactError`
   in the plugin's words), and state it in `contact-model.md` 6 next to the core error. Only the
   plugin does this today.
3. **Disk-disk overlap beyond the smaller radius** (`contact-model.md` 6, both codes). Between two
   disks the 'vertex inside the core' error cannot fire (a disk's core is a point). When the
   centres cross, the normal flips and the disks pass through each other, warned only
   (E1/E0 in the fast-particle table). Proposal: make `delta > min(R1, R2)` between two
   disks an error, "the centre of disk I is inside disk J: time step too large or kn too
   small", since the smaller disk's centre is then inside the larger one. A disk's centre
   inside a polygon's core is already the core error.
4. **Documentation only** (`contact-model.md` 3 or `pair_bsem.md`). With `damp_normal > 0`
   a collision is first-order accurate in dt (table "Time-step sweep"): the dashpot force
   jumps from 0 to c |v_n| at the first contact. This is the model, not a bug, but users
   who halve dt to check convergence should know it.
5. **Documentation only** (`pair_bsem.md`, the `dt_safety` paragraph). The default 0.2
   leaves a margin of 2.5 (squares) to 3.5 (disks) below the measured Verlet limit of a
   light particle held between a heavy one and a wall (table "Mass ratio"). The limit
   depends on the lightest particle's contacts and shape, not only on m_min: the square's
   rotation lowers it from 0.71 to 0.49. A light polygon with more contacts has a stiffer
   fastest mode, which was not measured here. So `dt_safety` above about 0.4 is not safe
   with polygons.
"""


def write_section(path, section):
    """Replace the ``## DEM`` section of PATH (up to the next ``## `` heading or the end) by
    SECTION, or append it; the rest of the file is kept byte for byte."""
    text = open(path).read() if os.path.exists(path) else "# Stability matrix\n"
    lines = text.splitlines(keepends=True)
    start = None
    for i, ln in enumerate(lines):
        if ln.startswith(SECTION) and (len(ln) == len(SECTION) or ln[len(SECTION)] in " \n("):
            start = i
            break
    body = section.rstrip("\n") + "\n"
    if start is None:
        new = text.rstrip("\n") + "\n\n" + body
    else:
        end = len(lines)
        for j in range(start + 1, len(lines)):
            if lines[j].startswith("## "):
                end = j
                break
        tail = "".join(lines[end:])
        new = "".join(lines[:start]) + body + ("\n" + tail if tail else "")
    atomic_write_text(path, new)
