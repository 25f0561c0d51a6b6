#!/usr/bin/env python3
"""Tables and figures of docs/performance.md from bench/results/*.json.

Replaces every block between `<!-- BEGIN GENERATED: NAME -->` and `<!-- END GENERATED:
NAME -->` in docs/performance.md with the table NAME, and writes docs/figures/perf_*.png.
The hand-written text around the blocks is kept.

    python bench/report.py [--results bench/results] [--doc docs/performance.md]
"""
import argparse
import json
import math
import os
import re
import statistics

import numpy as np

from environment import without_machine_paths

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)


def load(path):
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return json.load(f)


def fit_exponent(x, y):
    """Least-squares slope of log y against log x."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = (x > 0) & (y > 0) & np.isfinite(y)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)[0])


def fmt(v, spec=".3g"):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, spec)


def loads(runs):
    ls = [r["load"] for r in runs if r.get("load") is not None]
    return f"{min(ls):.1f}-{max(ls):.1f}" if ls else "-"


def dem_table(d):
    out = ["| N | ranks | steps | ours M particle-steps/s (wall) | theirs (wall) | **ours/theirs (wall)** | ours per CPU-s (all ranks) | theirs per CPU-s | **ours/theirs (CPU)** | CPU share (ours, theirs) | ours Pair/Neigh/Comm/Modify % | theirs Pair/Neigh/Comm/Modify % | contacts per particle (ours) | neighbour pairs per particle (ours, theirs) | runs ok | load (1 min) |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in d["rows"]:
        o, t = r["ours"], r["theirs"]

        def br(x):
            b = x.get("breakdown_pct") or {}
            return "/".join(f"{b.get(k, 0):.0f}" for k in ("Pair", "Neigh", "Comm", "Modify")) \
                if b else "-"

        def npp(x):
            return fmt(x["neighbors"] / r["N"], ".2f") if x.get("neighbors") else "-"
        c = r.get("contacts") or {}
        cpu = lambda x: fmt((x.get("pss_cpu_median") or float("nan")) / 1e6 / r["ranks"])  # noqa
        share = lambda x: fmt(100 * (x.get("cpu_frac_median") or float("nan")), ".0f")  # noqa
        out.append(f"| {r['N']} | {r['ranks']} | {r['steps']} | {fmt(o.get('pss_median', 0) / 1e6)} | "
                   f"{fmt(t.get('pss_median', 0) / 1e6)} | **{fmt(r.get('ratio_median'), '.2f')}** | "
                   f"{cpu(o)} | {cpu(t)} | **{fmt(r.get('ratio_cpu_median'), '.2f')}** | "
                   f"{share(o)}%, {share(t)}% | "
                   f"{br(o)} | {br(t)} | {fmt(c.get('pp_per_particle'), '.2f')} | {npp(o)}, {npp(t)} | "
                   f"{o['n_ok']}/{len(o['runs'])}, {t['n_ok']}/{len(t['runs'])} | "
                   f"{loads(o['runs'] + t['runs'])} |")
    return "\n".join(out)


def dem_scale_table(rows_all):
    out = ["| style | ranks | N range | time per step ~ N^k: k (wall; CPU time) | peak RSS (1 rank) = a + b N (least squares) | RSS(N) - RSS(N_min) ~ N^k: k | time per step at largest N | peak RSS at largest N |",
           "|---|---|---|---|---|---|---|---|"]
    fits = {}
    for style in ("ours", "theirs"):
        for nr in (1, 2):
            rows = sorted([r for r in rows_all if r["ranks"] == nr and r[style].get("n_ok")],
                          key=lambda r: r["N"])
            if len(rows) < 2:
                continue
            N = [r["N"] for r in rows]
            t = [r[style].get("s_per_step_median") or (r["N"] / r[style]["pss_median"])
                 for r in rows]
            tc = [r["N"] / r[style]["pss_cpu_median"] if r[style].get("pss_cpu_median")
                  else float("nan") for r in rows]
            mem = [r[style].get("maxrss_mb") for r in rows]
            kt = fit_exponent(N, t)
            kc = fit_exponent(N, tc)
            km = fit_exponent(N, [m if m else float("nan") for m in mem]) if nr == 1 else None
            memtxt, kl = "-", None
            if nr == 1 and all(mem):
                bm, am = np.polyfit(N, mem, 1)
                memtxt = f"{am:.0f} MB + {bm * 1e3:.2f} kB x N"
                kl = fit_exponent(N[1:], [m - mem[0] for m in mem[1:]])
            fits[(style, nr)] = (N, t, mem, kt, km)
            out.append(f"| {style} | {nr} | {N[0]}-{N[-1]} | {fmt(kt, '.2f')}; {fmt(kc, '.2f')} | "
                       f"{memtxt} | {fmt(kl, '.2f') if kl is not None else '-'} | "
                       f"{fmt(t[-1] * 1e3, '.3g')} ms | "
                       f"{fmt(mem[-1], '.0f') + ' MB' if mem[-1] else '-'} |")
    return "\n".join(out), fits


def profile_table(p):
    if not p:
        return "(not measured)"
    out = []
    if "ours" in p and "theirs" in p:
        out.append(f"Instructions per particle-step inside the run loop (callgrind, N = "
                   f"{p['ours']['N']}, {p['ours']['steps']} steps): ours "
                   f"{p['ours']['ir_per_particle_step']:.0f}, theirs "
                   f"{p['theirs']['ir_per_particle_step']:.0f}, theirs/ours "
                   f"**{p['ratio_ir_theirs_over_ours']:.2f}** (independent of the machine's "
                   "load).\n")
    for st in ("ours", "theirs"):
        if st not in p:
            continue
        out.append(f"{st}, functions by own instruction count:\n")
        out.append("| % | function |\n|---|---|")
        for t in p[st]["top_self"][:10]:
            fn = re.sub(r"^\?\?\?:", "", t["fn"])
            fn = re.sub(r"\s*\[[^\]]*\]$", "", fn)
            fn = re.sub(r"\(.*", "", fn)
            out.append(f"| {t['pct']:.1f} | `{fn}` |")
        out.append("")
    return "\n".join(out)


def variants_table(v):
    if not v:
        return "(not measured)"
    out = ["| N | default (24 slots) | 16 history slots | frictionless (no history) | frictionless / default | peak RSS default |",
           "|---|---|---|---|---|---|"]
    for r in v["rows"]:
        g = lambda k: r.get(k, {}).get("pss_cpu_median")    # noqa: E731
        d, s16, fr = g("default"), g("slots16"), g("frictionless")
        out.append(f"| {r['N']} | {fmt(d / 1e6 if d else None)} | {fmt(s16 / 1e6 if s16 else None)} | "
                   f"{fmt(fr / 1e6 if fr else None)} | {fmt(fr / d if d and fr else None, '.2f')} | "
                   f"{fmt(r.get('default', {}).get('maxrss_mb'), '.0f')} MB |")
    return "\n".join(out)


def cachesim_table(c):
    if not c:
        return "(not measured)"
    out = ["| run | instructions | data reads | data writes | L1 data read misses | L1 data write misses | last-level data misses |",
           "|---|---|---|---|---|---|---|"]
    for k, r in c.items():
        p = r["per_particle_step"]
        out.append(f"| {r['style']}, N = {r['N']} ({r['steps']} steps) | {p.get('Ir', 0):.0f} | "
                   f"{p.get('Dr', 0):.0f} | {p.get('Dw', 0):.0f} | {p.get('D1mr', 0):.1f} | "
                   f"{p.get('D1mw', 0):.1f} | {p.get('DLmr', 0) + p.get('DLmw', 0):.2f} |")
    return "\n".join(out)


def ab_table(ab, ir=None):
    if not ab:
        return "(not measured)"
    names = list(ab["builds"])
    out = ["| N | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for r in ab["rows"]:
        cells = []
        for nme in names:
            x = r.get(nme)
            cells.append("-" if not x else
                         f"{x['pss_cpu_median'] / 1e6:.3f} (x{x['speedup_vs_first']:.2f}"
                         f"{'' if x['bitwise_same_as_first'] else ', DIFFERENT results'})")
        out.append(f"| {r['N']} | " + " | ".join(cells) + " |")
    if ir:
        out.append("| instructions, N = 400, 100 steps | " + " | ".join(
            f"{ir[n] / 1e6:.1f} M ({100 * (ir[n] / ir[names[0]] - 1):+.1f}%)" if n in ir else "-"
            for n in names) + " |")
    return "\n".join(out)


def bem_tables(b):
    if not b:
        return "(not measured)", "(not measured)", "(not measured)"
    t1 = ["| elements N | unknowns 4N | set-up total | assembly | LU | X = A^-1 B | operator at 200 points | per particle, cached (4 contacts) | of which the linear map | per particle, batched (`stress_many`, 256 particles) | from scratch per particle (paper's way) | from scratch / cached | from scratch / batched | solver + operator memory |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for d in b["setups"]:
        t1.append(f"| {d['elements']} | {d['unknowns']} | {d['setup_s']*1e3:.0f} ms | "
                  f"{d['assemble_s']*1e3:.0f} ms | {d['lu_s']*1e3:.1f} ms | {d['x_solve_s']*1e3:.1f} ms | "
                  f"{d['operator_s']*1e3:.0f} ms | {d['per_particle_s']*1e6:.0f} us | "
                  f"{d['linear_map_s']*1e6:.1f} us | "
                  f"{fmt(d.get('batched_per_particle_s', float('nan')) * 1e6, '.1f')} us | "
                  f"{d['from_scratch_s']*1e3:.0f} ms | "
                  f"{d['from_scratch_s'] / d['per_particle_s']:.0f}x | "
                  f"{fmt(d['from_scratch_s'] / d['batched_per_particle_s'] if d.get('batched_per_particle_s') else None, '.0f')}x | "
                  f"{d['solver_mb']:.1f} MB |")
    t2 = ["| points m | operator build | of which integrals | of which Sm @ XP | operator size | per particle, cached | of which the linear map |",
          "|---|---|---|---|---|---|---|"]
    for d in b["points"]:
        t2.append(f"| {d['points']} | {d['operator_s']*1e3:.0f} ms | {d['integrals_s']*1e3:.0f} ms | "
                  f"{d['product_s']*1e3:.1f} ms | {d['operator_mb']:.1f} MB | "
                  f"{d['per_particle_s']*1e6:.0f} us | {d['linear_map_s']*1e6:.1f} us |")
    peak = max(b["matmul_flops"].values())
    mm = ", ".join(f"{n}: {v/1e9:.1f}" for n, v in b["matmul_flops"].items())
    t3 = [f"numpy matmul (n x n, best of 10, {b['threads']} thread(s)), GFLOP/s: {mm}; the "
          f"practical limit taken as the best, {peak/1e9:.1f} GFLOP/s.\n",
          "| elements N | LU (2/3 n^3) | X = LU solve of 2N right-hand sides | Sm @ XP (operator, 200 points) |",
          "|---|---|---|---|"]
    for r in b["rates"]:
        t3.append(f"| {r['elements']} | {r['lu_gflops']:.2f} GFLOP/s ({100*r['lu_gflops_frac']:.0f}%) | "
                  f"{r['x_solve_gflops']:.2f} ({100*r['x_solve_gflops_frac']:.0f}%) | "
                  f"{r['product_gflops']:.2f} ({100*r['product_gflops_frac']:.0f}%) |")
    return "\n".join(t1), "\n".join(t2), "\n".join(t3)


def bem_scale(b):
    if not b:
        return "(not measured)"
    s = b["setups"]
    N = [d["elements"] for d in s]
    rows = ["| quantity | grows as N^k (elements), k |", "|---|---|"]
    for key, name in (("setup_s", "set-up per shape"), ("assemble_s", "assembly"),
                      ("lu_s", "LU"), ("x_solve_s", "X = A^-1 B"),
                      ("operator_s", "operator at 200 points"),
                      ("from_scratch_s", "from-scratch solve per particle"),
                      ("linear_map_s", "cached per particle: the linear map"),
                      ("solver_mb", "memory of solver + operator")):
        rows.append(f"| {name} | {fit_exponent(N, [d[key] for d in s]):.2f} |")
    m = [d["points"] for d in b["points"]]
    rows.append(f"| operator build against points m (N = {b['points'][0].get('elements', 128)}) | "
                f"{fit_exponent(m, [d['operator_s'] for d in b['points']]):.2f} (in m) |")
    return "\n".join(rows)


def stress_table(s):
    if not s:
        return "(not measured)", None
    out = ["| dump set | particles | 1 rank: total | operators | particles phase | particles/s (total) | 2 ranks: total | particles/s (total) | 2 ranks / 1 rank speed | peak RSS, 1 rank | load |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in s["rows"]:
        a, b = r["r1"], r["r2"]
        out.append(f"| {r['set']} | {a['particles']} | {a['total_s']:.2f} s | {a['operators_s']:.2f} s | "
                   f"{a['particles_s']:.3f} s | {a['particles_per_s_total']:.0f} | {b['total_s']:.2f} s | "
                   f"{b['particles_per_s_total']:.0f} | {a['total_s'] / b['total_s']:.2f} | "
                   f"{fmt(a.get('maxrss_mb'), '.0f')} MB | {loads(a['runs'] + b['runs'])} |")
    octs = [r for r in s["rows"] if r["set"].startswith("octagon")]
    octs.sort(key=lambda r: r["r1"]["particles"])
    P = [r["r1"]["particles"] for r in octs]
    # marginal cost per particle: total = a + b P (least squares), per rank count
    for nr in (1, 2):
        tt = [r[f"r{nr}"]["total_s"] for r in octs]
        wr = [statistics.median(x["writing_s"] for x in r[f"r{nr}"]["runs"]) for r in octs]
        b, a0 = np.polyfit(P, tt, 1)
        bw, _ = np.polyfit(P, wr, 1)
        bp, _ = np.polyfit(P, [r[f"r{nr}"]["particles_s"] for r in octs], 1)
        out.append(f"{nr} rank(s), octagon sets: total = {a0:.2f} s + {b*1e3:.2f} ms x P "
                   f"(marginal throughput {1/b:.0f} particles/s); of the marginal cost, HDF5 "
                   f"writing {bw*1e3:.2f} ms and the BEM particles phase {bp*1e3:.2f} ms per "
                   "particle.\n")
    tt = [r["r1"]["total_s"] for r in octs]
    rss = [r["r1"]["maxrss_mb"] or float("nan") for r in octs]
    kt = fit_exponent(P[-2:], tt[-2:])
    bm, am = np.polyfit(P, rss, 1)
    km = fit_exponent(P[-2:], [x - am for x in rss[-2:]])
    out.append(f"Growth, 1 rank: total time ~ P^{kt:.2f} between the two largest sets "
               f"({P[-2]} and {P[-1]} particles; below ~500 particles the constant per-shape "
               f"set-up dominates); peak memory = {am:.0f} MB + {bm * 1e3:.0f} kB x P "
               f"(the part above the constant ~ P^{km:.2f}).")
    return "\n".join(out), (P, [r["r1"]["total_s"] for r in octs],
                            [r["r2"]["total_s"] for r in octs])


def machine_block(m):
    if not m:
        return "(not recorded)"
    return "```\n" + without_machine_paths(m.strip()) + "\n```"


def plots(dem, fits, bem, stress_pts, figdir, extra_rows=None, prof=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    os.makedirs(figdir, exist_ok=True)
    made = []
    if dem:
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        allrows = dem["rows"] + (extra_rows or [])
        for nr, ls in ((1, "-"), (2, "--")):
            rows = sorted([r for r in allrows if r["ranks"] == nr], key=lambda r: r["N"])
            N = [r["N"] for r in rows]
            for st, c in (("ours", "C0"), ("theirs", "C1")):
                ax[0].plot(N, [(r[st].get("pss_cpu_median") or float("nan")) / 1e6 / nr
                               for r in rows],
                           ls, color=c, marker="o", label=f"{st}, {nr} rank(s)")
            ax[1].plot(N, [r.get("ratio_median") or float("nan") for r in rows], ls, marker="o",
                       color="k", label=f"wall clock, {nr} rank(s)")
            ax[1].plot(N, [r.get("ratio_cpu_median") or float("nan") for r in rows], ls,
                       marker="s", color="C2", label=f"per CPU-second, {nr} rank(s)")
        if prof and prof.get("ratio_ir_theirs_over_ours"):
            ax[1].axhline(prof["ratio_ir_theirs_over_ours"], color="C3", lw=1.2, ls=":",
                          label=f"instructions (callgrind, N = {prof['ours']['N']})")
        for a in ax:
            a.set_xscale("log")
            a.set_xlabel("N particles")
            a.grid(alpha=0.3)
        ax[0].set_ylabel("M particle-steps per CPU-second, all ranks (median)")
        ax[0].set_ylim(bottom=0)
        ax[0].legend(fontsize=8)
        ax[1].axhline(1, color="grey", lw=0.8)
        ax[1].set_ylim(bottom=0)
        ax[1].set_ylabel("ours / theirs (median of interleaved pairs)")
        ax[1].legend(fontsize=7)
        fig.suptitle("pair bsem vs body/rounded/polygon, compression scene (shared 2-core machine)",
                     fontsize=10)
        fig.tight_layout()
        p = os.path.join(figdir, "perf_dem.png")
        fig.savefig(p, dpi=110)
        plt.close(fig)
        made.append(p)
    if fits or stress_pts:
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        for (st, nr), (N, t, mem, kt, km) in sorted(fits.items()):
            ax[0].loglog(N, np.array(t) * 1e3, "o-" if nr == 1 else "s--",
                         label=f"{st}, {nr} rank(s): k = {kt:.2f}")
        ax[0].set_xlabel("N particles")
        ax[0].set_ylabel("ms per time step")
        ax[0].legend(fontsize=8)
        ax[0].grid(alpha=0.3, which="both")
        ax[0].set_title("DEM", fontsize=10)
        if stress_pts:
            P, t1, t2 = stress_pts
            b1, a1 = np.polyfit(P, t1, 1)
            b2, a2 = np.polyfit(P, t2, 1)
            ax[1].loglog(P, t1, "o-", label=f"1 rank: {a1:.2f} s + {b1 * 1e3:.2f} ms x P")
            ax[1].loglog(P, t2, "s--", label=f"2 ranks: {a2:.2f} s + {b2 * 1e3:.2f} ms x P")
            ax[1].set_xlabel("particles (octagons)")
            ax[1].set_ylabel("python -m pybsem.stress, s")
            ax[1].legend(fontsize=8)
            ax[1].grid(alpha=0.3, which="both")
            ax[1].set_title("BEM stress command", fontsize=10)
        fig.tight_layout()
        p = os.path.join(figdir, "perf_scale.png")
        fig.savefig(p, dpi=110)
        plt.close(fig)
        made.append(p)
    if bem:
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        s = bem["setups"]
        N = [d["elements"] for d in s]
        for key, lab in (("setup_s", "set-up per shape"), ("assemble_s", "assembly"),
                         ("lu_s", "LU"), ("x_solve_s", "X = A^-1 B"),
                         ("operator_s", "operator, 200 points"),
                         ("from_scratch_s", "from scratch per particle"),
                         ("per_particle_s", "cached, per particle"),
                         ("linear_map_s", "cached: linear map only")):
            ax[0].loglog(N, [d[key] for d in s], "o-", label=lab)
        ax[0].set_xlabel("boundary elements N (octagon)")
        ax[0].set_ylabel("s")
        ax[0].legend(fontsize=7)
        ax[0].grid(alpha=0.3, which="both")
        m = [d["points"] for d in bem["points"]]
        for key, lab in (("operator_s", "operator build"), ("integrals_s", "integrals"),
                         ("product_s", "Sm @ XP"), ("per_particle_s", "cached, per particle"),
                         ("linear_map_s", "linear map only")):
            ax[1].loglog(m, [d[key] for d in bem["points"]], "o-", label=lab)
        ax[1].set_xlabel("evaluation points m")
        ax[1].set_ylabel("s")
        ax[1].legend(fontsize=7)
        ax[1].grid(alpha=0.3, which="both")
        fig.tight_layout()
        p = os.path.join(figdir, "perf_bem.png")
        fig.savefig(p, dpi=110)
        plt.close(fig)
        made.append(p)
    return made


def replace_blocks(doc, blocks):
    with open(doc) as f:
        txt = f.read()
    for name, body in blocks.items():
        pat = re.compile(rf"(<!-- BEGIN GENERATED: {name} -->\n).*?(<!-- END GENERATED: {name} -->)",
                         re.S)
        if pat.search(txt):
            txt = pat.sub(lambda m: m.group(1) + body.rstrip() + "\n" + m.group(2), txt)
        else:
            print(f"report: no block {name} in {doc}")
    with open(doc, "w") as f:
        f.write(txt)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--results", default=os.path.join(HERE, "results"))
    ap.add_argument("--doc", default=os.path.join(REPO, "docs", "performance.md"))
    ap.add_argument("--figures", default=os.path.join(REPO, "docs", "figures"))
    a = ap.parse_args(argv)
    R = lambda n: load(os.path.join(a.results, n))    # noqa: E731
    dem, scale, prof, bem, stress = (R("dem.json"), R("dem_scale.json"), R("profile.json"),
                                     R("bem.json"), R("stress.json"))
    env = R("environment.json") or {}
    blocks = {}
    if dem:
        blocks["dem"] = dem_table(dem)
    rows_all = (dem["rows"] if dem else []) + (scale["rows"] if scale else [])
    t, fits = dem_scale_table(rows_all)
    blocks["dem_scale"] = t
    if scale:
        blocks["dem_large"] = dem_table(scale)
    blocks["profile"] = profile_table(prof)
    blocks["variants"] = variants_table(R("dem_variants.json"))
    cs = {}
    for n in ("cachesim.json", "cachesim_25600.json"):
        cs.update(R(n) or {})
    blocks["cachesim"] = cachesim_table(cs)
    ab = R("ab_plugin.json")
    blocks["ab"] = ab_table(ab, (ab or {}).get("instructions"))
    b1, b2, b3 = bem_tables(bem)
    blocks["bem_setup"], blocks["bem_points"], blocks["bem_flops"] = b1, b2, b3
    blocks["bem_scale"] = bem_scale(bem)
    st, spts = stress_table(stress)
    blocks["stress"] = st
    blocks["machine"] = machine_block(env.get("text"))
    replace_blocks(a.doc, blocks)
    for p in plots(dem, fits, bem, spts, a.figures, scale["rows"] if scale else None, prof):
        print(f"wrote {p}")
    print(f"updated {a.doc}")


if __name__ == "__main__":
    main()
