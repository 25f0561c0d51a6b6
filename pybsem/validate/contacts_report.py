"""Figures and Markdown tables of the contact-load study (from its CSVs, no measurement).

``figures(out)`` writes ``OUT/figures/validation_contacts_errors.png`` (BEM error per band
against the element length) and ``validation_contacts_fem.png`` (the FEM's convergence);
``section(out)`` returns the measured block of the "Contact loads" section of
``validation.md``; ``write_section(out)`` puts it between its markers.
"""

from __future__ import annotations

import csv
import math
import os

from .._files import atomic_write_text
from . import contact_cases as cc

__all__ = ["figures", "section", "write_section", "targets", "BEGIN", "END"]

BEGIN = "<!-- BEGIN CONTACTS (python -m pybsem.validate contacts) -->"
END = "<!-- END CONTACTS -->"
TARGET_DEEP, TARGET_MID, TARGET_RATIO, TARGET_HERTZ = 3e-3, 1e-2, 3.0, 2e-2
LUMPED = "paper element loads"


def read_rows(path):
    """The rows of a study CSV, numbers as floats."""
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        for k, v in r.items():
            try:
                r[k] = float(v)
            except (TypeError, ValueError):
                pass
    return rows


def _rows(out, name):
    p = os.path.join(out, "figures", name)
    return read_rows(p) if os.path.exists(p) else []


def figures(out="docs", log=print):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    bem = [r for r in _rows(out, "validation_contacts.csv") if r["reference"] != LUMPED]
    fem = _rows(out, "validation_contacts_fem.csv")
    own = _rows(out, "validation_contacts_self.csv")
    cases = list(dict.fromkeys(r["case"] for r in bem + fem))
    floor = fem_floor(fem)
    if bem:
        fig, axes = plt.subplots(len(cases), 2, figsize=(10, 3.2 * len(cases)), squeeze=False)
        for i, case in enumerate(cases):
            for j, band in enumerate(("deep", "2-5mm")):
                ax = axes[i, j]
                sel = [r for r in bem if r["case"] == case and r["band"] == band]
                for key in dict.fromkeys((r["model"], r["scheme"]) for r in sel):
                    rs = sorted((r for r in sel if (r["model"], r["scheme"]) == key),
                                key=lambda r: r["element_length"])
                    ax.loglog([r["element_length"] * 1e3 for r in rs],
                              [r["err_max"] for r in rs], "o-", label=f"{key[0]}/{key[1]}")
                rs = sorted((r for r in own if r["case"] == case and r["band"] == band),
                            key=lambda r: r["element_length"])
                if rs:
                    ax.loglog([r["element_length"] * 1e3 for r in rs],
                              [r["err_max"] for r in rs], "x:", color="tab:green",
                              label="point/quadratic vs BEM at "
                                    f"{rs[0]['reference_length'] * 1e3:g} mm")
                hs = sorted({r["element_length"] * 1e3 for r in sel})
                ax.set_xticks(hs, [f"{h:g}" for h in hs])
                ax.minorticks_off()
                ax.axhline(TARGET_DEEP if band == "deep" else TARGET_MID, color="k", ls="--",
                           lw=0.8, label="target")
                fl = floor.get((case, "point", band), math.nan)
                if fl > 0:
                    ax.axhline(fl, color="grey", ls=":", lw=1.0, label="FEM accuracy")
                ax.set_title(f"{case}: {band}", fontsize=9)
                ax.set_xlabel("element length (mm)")
                ax.set_ylabel("max error / S")
                ax.grid(True, which="both", alpha=0.3)
        axes[0, 0].legend(fontsize=7)
        fig.tight_layout()
        p = os.path.join(out, "figures", "validation_contacts_errors.png")
        fig.savefig(p, dpi=110)
        plt.close(fig)
        log(f"wrote {p}")
    conv = [r for r in fem if r["loads"] in ("point", "hertz")]
    if conv:
        fig, axes = plt.subplots(1, len(cases), figsize=(3.6 * len(cases), 3.4), squeeze=False)
        for ax, case in zip(axes[0], cases):
            for loads in ("point", "hertz"):
                for band, mk in zip(cc.BANDS, "osd^"):
                    rs = [r for r in conv if r["case"] == case and r["loads"] == loads
                          and r["band"] == band and r["diff_max"] > 0]
                    if rs:
                        ax.loglog([r["ndof"] for r in rs], [r["diff_max"] for r in rs],
                                  mk + ("-" if loads == "point" else ":"),
                                  label=f"{loads} {band}")
            ax.axhline(1e-4, color="k", ls="--", lw=0.8)
            ax.set_title(case, fontsize=9)
            ax.set_xlabel("DOF")
            ax.grid(True, which="both", alpha=0.3)
        axes[0, 0].set_ylabel("max |level - finest| / S")
        axes[0, 0].legend(fontsize=6)
        fig.tight_layout()
        p = os.path.join(out, "figures", "validation_contacts_fem.png")
        fig.savefig(p, dpi=110)
        plt.close(fig)
        log(f"wrote {p}")


def _pct(v):
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{100 * v:.3g}"


def _num(v):
    return isinstance(v, float) and not math.isnan(v)


def _ms(v):
    return f"{1e3 * v:.3g}" if _num(v) else "n/a"


def _ratio(v):
    return f"{v:.2f}" if _num(v) else "n/a"


def _load(v):
    return f"{v:.1f}" if _num(v) else "n/a"


def fem_floor(fem):
    """{(case, loads, band): the FEM's own uncertainty}: the second-finest level's distance
    to the finest (an upper bound of the finest level's error when the ladder converges)."""
    out = {}
    for key in dict.fromkeys((r["case"], r["loads"], r["band"]) for r in fem
                             if r["loads"] in ("point", "hertz")):
        d = sorted((r for r in fem if (r["case"], r["loads"], r["band"]) == key),
                   key=lambda r: r["ndof"])
        out[key] = d[-2]["diff_max"] if len(d) > 1 else math.nan
    return out


def _err(rows, case, model, band, h, key="err_max"):
    """``key`` of the quadratic row (case, model, band, element length h), NaN if none."""
    for r in rows:
        if (r["case"], r["model"], r["scheme"], r["band"]) == (case, model, "quadratic",
                                                               band) \
                and abs(r["element_length"] - h) < 1e-9:
            return r[key]
    return math.nan


def _cut(a, b):
    return a / b if _num(a) and _num(b) and b > 0 else math.nan


def targets(bem, fem, model, own=()):
    """Rows (case, deep at 1 mm, 2-5 mm at 1 mm, deep cuts 2 -> 1 and 1 -> 0.5 mm against
    the FEM, FEM floor, deep cuts 2 -> 1, 1 -> 0.5, 0.5 -> 0.25 mm against the finer BEM
    ``own``, verdict) of ``model`` (quadratic). A cut against the FEM is not measurable
    when the finer of its two errors is within 3x of the FEM's own uncertainty; the rate
    target is then judged on the cut 1 -> 0.5 mm against the finer BEM."""
    floor = fem_floor(fem)
    ref = "hertz" if model == "hertz" else "point"
    out = []
    for case in dict.fromkeys(r["case"] for r in bem):
        d = {h: _err(bem, case, model, "deep", h) for h in (2e-3, 1e-3, 5e-4)}
        m1 = _err(bem, case, model, "2-5mm", 1e-3)
        fl = floor.get((case, ref, "deep"), math.nan)
        fem21 = _cut(d[2e-3], d[1e-3]) if d[1e-3] >= 3 * fl else math.nan
        fem105 = _cut(d[1e-3], d[5e-4]) if d[5e-4] >= 3 * fl else math.nan
        s = {h: _err(own, case, model, "deep", h) for h in (2e-3, 1e-3, 5e-4, 2.5e-4)}
        own21, own105, own0525 = (_cut(s[2e-3], s[1e-3]), _cut(s[1e-3], s[5e-4]),
                                  _cut(s[5e-4], s[2.5e-4]))
        rate = fem105 if _num(fem105) else own105
        bands = d[1e-3] <= TARGET_DEEP and m1 <= TARGET_MID
        if not _num(rate):
            verdict = ("deep and 2-5 mm met" if bands else "not met") + \
                "; the cut is not measurable (within 3x the FEM's accuracy)"
        else:
            verdict = "met" if bands and rate >= TARGET_RATIO else "not met"
            if not _num(fem105):
                verdict += " (cut 1 -> 0.5 mm against the finer BEM: within 3x the FEM's " \
                    "accuracy at 0.5 mm)"
        out.append((case, d[1e-3], m1, fem21, fem105, fl, own21, own105, own0525, verdict))
    return out


def costs(bem):
    """[(case, L, {model: batched time per particle})] of the quadratic rows."""
    out = {}
    for r in bem:
        if r["scheme"] == "quadratic" and r["band"] == "deep" and _num(r.get("t_batch_particle")):
            out.setdefault((r["case"], r["element_length"]), {})[r["model"]] = \
                r["t_batch_particle"]
    return [(c, h, t) for (c, h), t in out.items()]


def _fem_lines(fem):
    """The FEM reference's convergence table and the patch-effect table."""
    lines = ["", "### FEM reference: convergence (max |level - finest| / S per band)",
              "", "| case | loads | h (mm) | grading | DOF | deep | 2-5 mm | 0.5-2 mm "
              "| boundary | imbalance (force, moment) |", "|" + "---|" * 10]
    keys = dict.fromkeys((r["case"], r["loads"], r.get("h"), r.get("grading"))
                         for r in fem if r["loads"] in ("point", "hertz"))
    for case, loads, h, g in keys:
        d = {r["band"]: r for r in fem if (r["case"], r["loads"], r.get("h"),
                                           r.get("grading")) == (case, loads, h, g)}
        r0 = d["deep"]
        lines.append(f"| {case} | {loads} | {h * 1e3:g} | {g:g} | {int(r0['ndof'])} | "
                     + " | ".join(f"{d[b]['diff_max']:.1e}" if d[b]["diff_max"] > 0
                                  else "reference" for b in cc.BANDS)
                     + f" | {r0['imbalance_force']:.0e}, {r0['imbalance_moment']:.0e} |")
    eff = [r for r in fem if r["loads"] == "patch effect"]
    if eff:
        lines += ["", "Point-like loads against true point forces (the patch effect, "
                  "half-plane estimate, max / S):", "", "| case | "
                  + " | ".join(cc.BANDS) + " |", "|" + "---|" * (1 + len(cc.BANDS))]
        for case in dict.fromkeys(r["case"] for r in eff):
            d = {r["band"]: r["diff_max"] for r in eff if r["case"] == case}
            lines.append(f"| {case} | " + " | ".join(f"{d[b]:.1e}" for b in cc.BANDS)
                         + " |")
    return lines


def _self_lines(own):
    """The BEM against its finer self (`point`, quadratic), with the cut per halving."""
    L0 = own[0]["reference_length"]
    lines = ["", f"### BEM against its finer self (`point`, quadratic; max |sigma_L - "
              f"sigma_{L0 * 1e3:g}mm| / S in %, S the FEM's)", "",
              "Where the error against the FEM is at the FEM's own accuracy, the "
              "convergence of the BEM is measured against the BEM at "
              f"L = {L0 * 1e3:g} mm (the same sample points; its own error is "
              "included in the finest rows).", "",
              "| case | L (mm) | deep | 2-5 mm | 0.5-2 mm | boundary | cut per halving "
              "(deep) |", "|---|---|---|---|---|---|---|"]
    for case in dict.fromkeys(r["case"] for r in own):
        hs = sorted({r["element_length"] for r in own if r["case"] == case},
                    reverse=True)
        prev = math.nan
        for h in hs:
            e = {b: _err(own, case, "point", b, h) for b in cc.BANDS}
            cut = f"{_cut(prev, e['deep']):.2f}" if _num(prev) else ""
            lines.append(f"| {case} | {h * 1e3:g} | "
                         + " | ".join(_pct(e[b]) for b in cc.BANDS) + f" | {cut} |")
            prev = e["deep"]
    return lines


def section(out="docs"):
    rows = _rows(out, "validation_contacts.csv")
    bem = [r for r in rows if r["reference"] != LUMPED]
    lumped = [r for r in rows if r["reference"] == LUMPED]
    fem = _rows(out, "validation_contacts_fem.csv")
    hz = _rows(out, "validation_contacts_hertz.csv")
    own = _rows(out, "validation_contacts_self.csv")
    lines = [BEGIN, ""]
    models = list(dict.fromkeys(r["model"] for r in bem))
    lines.append("Load models measured: " + ", ".join(f"`{m}`" for m in models) + ".")
    if fem:
        lines += _fem_lines(fem)
    if bem:
        ks = {r["model"]: int(r["batch_k"]) for r in bem if _num(r.get("batch_k"))}
        ks = ", ".join(f"{m} {k}" for m, k in ks.items()) or "n/a"
        lines += ["", "### BEM against the FEM (max error / S in %, per band; time per "
                  "particle in ms)", "",
                  f"Particle time: the batched path (one `stress_many` call for k particles "
                  f"with the case's contacts, k = {ks}; the fastest of 25 calls, 3 for "
                  "hertz), per "
                  "particle; single call: one `stress` call (median of 7); load: the "
                  "1-minute load average of the 2-core machine at the measurement.", "",
                  "| case | model | scheme | L (mm) | deep | 2-5 mm | "
                  "0.5-2 mm | boundary (NaN) | S (MPa) | set-up (s) | particle, batched (ms) "
                  "| single call (ms) | load |", "|" + "---|" * 13]
        keys = dict.fromkeys((r["case"], r["model"], r["scheme"], r["element_length"])
                             for r in bem)
        for k in keys:
            d = {r["band"]: r for r in bem
                 if (r["case"], r["model"], r["scheme"], r["element_length"]) == k}
            r0 = d["deep"]
            nb = d["boundary"]
            lines.append(f"| {k[0]} | {k[1]} | {k[2]} | {k[3] * 1e3:g} | "
                         + " | ".join(_pct(d[b]["err_max"]) for b in cc.BANDS[:3])
                         + f" | {_pct(nb['err_max'])} ({int(nb['n_nan'])}/{int(nb['n_points'])})"
                         + f" | {r0['normaliser'] / 1e6:.3g} | {r0['t_setup']:.2f} | "
                         f"{_ms(r0.get('t_batch_particle'))} | {_ms(r0['t_particle'])} | "
                         f"{_load(r0.get('load'))} |")
        if lumped:
            lines += ["", "The paper's rule (quadratic, L = 1 mm) against the FEM given the "
                      "very same element loads on the BEM's polygon (max error / S in %; the "
                      "moment of those element loads relative to the load, which the BEM "
                      "removes and the FEM's supports take up):", "",
                      "| case | deep | 2-5 mm | 0.5-2 mm | moment imbalance |",
                      "|---|---|---|---|---|"]
            for case in dict.fromkeys(r["case"] for r in lumped):
                d = {r["band"]: r for r in lumped if r["case"] == case}
                lines.append(f"| {case} | " + " | ".join(_pct(d[b]["err_max"])
                                                      for b in cc.BANDS[:3])
                             + f" | {d['deep']['imbalance_moment']:.1e} |")
        if own:
            lines += _self_lines(own)
        for model in [m for m in ("point", "hertz") if m in models] or ["paper"]:
            lines += ["", f"Targets for `{model}`, quadratic, L = 1 mm: deep "
                      f"<= {100 * TARGET_DEEP:g} %, 2-5 mm <= {100 * TARGET_MID:g} %, deep "
                      f"error cut >= {TARGET_RATIO:g}x from L = 1 to 0.5 mm. Cuts against the "
                      "FEM where the finer error is above 3x the FEM's deep accuracy (else "
                      "n/a), and against the finer BEM (`point` only):", "",
                      "| case | deep (%) | 2-5 mm (%) | FEM: cut 2 -> 1 mm | FEM: cut 1 -> 0.5 "
                      "mm | FEM deep accuracy (%) | BEM: cut 2 -> 1 | 1 -> 0.5 | 0.5 -> 0.25 | "
                      "verdict |", "|" + "---|" * 10]
            for (case, d1, m1, f21, f105, fl, o21, o105, o0525, verdict) in targets(
                    bem, fem, model, own if model == "point" else ()):
                lines.append(f"| {case} | {_pct(d1)} | {_pct(m1)} | {_ratio(f21)} | "
                             f"{_ratio(f105)} | {_pct(fl)} | {_ratio(o21)} | {_ratio(o105)} | "
                             f"{_ratio(o0525)} | {verdict} |")
        cost = costs(bem)
        if cost:
            lines += ["", "Cost of a particle on the batched path against the paper's rule "
                      "measured the same way (quadratic; the case's sample points):", "",
                      "| case | L (mm) | paper (ms) | point (ms) | point / paper | hertz (ms) "
                      "| hertz / paper |", "|---|---|---|---|---|---|---|"]
            for case, h, t in cost:
                def cell(m):
                    if not _num(t.get(m)) or not _num(t.get("paper")):
                        return "n/a | n/a"
                    return f"{_ms(t[m])} | {t[m] / t['paper']:.2g}"
                lines.append(f"| {case} | {h * 1e3:g} | {_ms(t.get('paper'))} | {cell('point')}"
                             f" | {cell('hertz')} |")
    if hz:
        lines += ["", "### Hertz line contact on a flat edge (axis below the top contact of "
                  "the Brazilian octagon)", "", "| method | L (mm) | b (mm) | p0 (MPa) | "
                  "p0 error | tau_max / p0 | z / b | tau error | z error | axis profile / p0 |",
                  "|" + "---|" * 10]
        for r in hz:
            lines.append(f"| {r['method']} | {r['element_length'] * 1e3:g} | {r['b'] * 1e3:.4g}"
                         f" | {r['p0'] / 1e6:.4g} | {r['p0_err']:+.2%} | {r['tau_max']:.4f} | "
                         f"{r['z_tau_max_over_b']:.4f} | {r['tau_err']:+.2%} | "
                         f"{r['z_err']:+.2%} | {r['profile_err']:.1e} |")
        ok = all(max(abs(r[k]) for k in ("p0_err", "tau_err", "z_err")) <= TARGET_HERTZ
                 for r in hz if str(r["method"]).startswith("bem"))
        lines += ["", f"Target (BEM hertz model: p0, tau_max and its depth within "
                  f"{100 * TARGET_HERTZ:g} %): " + ("met" if ok else "not met") + "."]
    lines += ["", END]
    return "\n".join(lines)


def write_section(out="docs", log=print):
    """Replace the block between :data:`BEGIN` and :data:`END` of OUT/validation.md (or
    append a "Contact loads" section with it)."""
    path = os.path.join(out, "validation.md")
    block = section(out)
    text = open(path).read() if os.path.exists(path) else "# Validation\n"
    if BEGIN in text and END in text:
        text = text[:text.index(BEGIN)] + block + text[text.index(END) + len(END):]
    else:
        text = text.rstrip() + "\n\n## Contact loads\n\n" + block + "\n"
    atomic_write_text(path, text)
    log(f"wrote {path}")
