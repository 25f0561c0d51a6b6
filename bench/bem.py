#!/usr/bin/env python3
"""BEM benchmark: pybsem.StressSolver costs.

- set-up per shape (assembly of A, B; LU of the bordered matrix; X = A^-1 B; balancing)
  against the element count (octagon of inputs/shapes.txt with element_length = a * f),
- the stress operator at m points against m (numba integrals + the dense product),
- per particle: a cached operator and 4 contacts (the `stress()` call), against a
  from-scratch solve per particle (the paper's way: assemble, factorise, solve one load,
  interior integrals at the points),
- the floating point rate of the dense parts (LU, triangular solves, Sm @ XP) as a fraction
  of numpy's matmul on the same machine and thread count,
- ``--load-models``: CPU time per particle of the three load models (paper, point, hertz)
  side by side in one run, on the batched path: a 1265-point octagon particle with 4
  contacts, and (``--dumps``) the particles of contact dumps through the stress command's
  per-shape operator (its 41 x 41 grid).

    OMP_NUM_THREADS=1 python bench/bem.py [--quick] [-o bench/results/bem.json]
    OMP_NUM_THREADS=1 python bench/bem.py --load-models [--dumps D.dump ...]
                                          [-o bench/results/bem_load_models.json]

Run from the repository root (or with pybsem on PYTHONPATH). CPU times are
time.perf_counter wall times, median of repeats.
"""
import argparse
import json
import os
import statistics
import sys
import time
import tracemalloc

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))


import pybsem  # noqa: E402
from pybsem.bem import assembly, regularise  # noqa: E402

R_CORE = 0.019997198544229922
A = 1e-3


def octagon():
    ang = np.arange(8) * np.pi / 4
    return pybsem.Spheropolygon(R_CORE * np.c_[np.cos(ang), np.sin(ang)], A)


def grid_points(solver, m):
    """About m points on a grid inside the core polygon."""
    k = int(np.ceil(np.sqrt(m / 0.85)))
    while True:
        g = np.linspace(-R_CORE, R_CORE, k)
        P = np.array(np.meshgrid(g, g)).reshape(2, -1).T
        P = P[solver.trusted(P)]
        if len(P) >= m:
            return np.ascontiguousarray(P[:m])
        k += 1


BEST = {}     # id(function result key) -> best time, for the flop rates


def med(f, repeats, key=None):
    """Median wall time of `repeats` calls (and the best one in BEST[key])."""
    ts = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = f()
        ts.append(time.perf_counter() - t0)
    if key is not None:
        BEST[key] = min(ts)
    return statistics.median(ts), out


def contacts():
    """4 balanced contacts on the octagon (local frame): passive on edges 0, 2, 4, 6."""
    h = R_CORE * np.cos(np.pi / 8) + 0.5 * A
    ang = np.pi / 8 + np.arange(0, 8, 2) * np.pi / 4     # edge-normal directions
    at = h * np.c_[np.cos(ang), np.sin(ang)]
    f = -1e4 * np.c_[np.cos(ang), np.sin(ang)]            # compressive, balanced
    return f, at, ["passive"] * 4


def contacts_with_friction(ratio=0.2):
    """:func:`contacts` with tangential parts ``ratio`` of the normal ones (partial slip
    at mu = 0.5: two Mindlin strips each), signs alternating so that force and moment
    stay balanced."""
    f, at, roles = contacts()
    t = np.c_[-f[:, 1], f[:, 0]] * (ratio * np.array([1.0, -1.0, 1.0, -1.0]))[:, None]
    return f + t, at, roles


def cpu_min(f, repeats):
    """The smallest CPU time (time.process_time) of ``repeats`` calls: on shared cores the
    load only adds."""
    ts = []
    for _ in range(repeats):
        t0 = time.process_time()
        f()
        ts.append(time.process_time() - t0)
    return min(ts)


MODELS = ("paper", "point", "hertz")


def load_model_particle(m, k, repeats, element_length=None):
    """Per particle CPU time of each load model on the batched path (one ``stress_many``
    for k particles of 4 contacts, forces scaled 0.5-2x so that the patches differ) and
    of one ``stress`` call, at the same m points of the octagon (the paper rule's trusted
    points)."""
    shape = octagon()
    f, at, roles = contacts_with_friction()
    scale = np.linspace(0.5, 2.0, k)
    F = np.concatenate([f * c for c in scale])
    AT = np.tile(at, (k, 1))
    part = np.repeat(np.arange(k), len(f))
    P = None
    out = {}
    for model in MODELS:
        s = pybsem.StressSolver(shape, element_length=element_length, load_model=model,
                                warn_imbalance=None)
        P = grid_points(s, m) if P is None else P
        s.operator(P)
        kw = dict(forces=F, at=AT, roles=roles * k, particle=part, n_particles=k)
        s.stress_many(P, **kw)                      # warm: operator and tables cached
        s.stress(P, forces=f, at=at, roles=roles)
        tb = cpu_min(lambda: s.stress_many(P, **kw), repeats)
        ts = cpu_min(lambda: s.stress(P, forces=f, at=at, roles=roles), repeats)
        out[model] = dict(elements=s.n_elements, batched_per_particle_s=tb / k,
                          single_call_s=ts)
    return dict(points=len(P), contacts=len(f), batch_k=k, models=out)


def load_model_dump(path, repeats):
    """Per particle CPU time of each load model on the stress command's batched path
    (``ShapeOperator.stress_batch`` of every particle of the dump's first shape)."""
    from pybsem.dump import read_dump
    from pybsem.stress_operator import ShapeOperator
    d = read_dump(path)
    th = float(d.material.get("thickness", 1.0))
    ids = [int(i) for i in d.particles["id"]]
    shape = d.shape_of(ids[0])
    pids = [i for i in ids if d.shape_of(i).name == shape.name]
    ncont = int(sum(len(d.local_frame(i)) for i in pids))
    out = {}
    for model in MODELS:
        op = ShapeOperator(shape, shear_modulus=2e9, poisson=0.2, load_model=model)
        op.prepare()
        op.stress_batch(d, pids, th)                # warm
        tb = cpu_min(lambda: op.stress_batch(d, pids, th), repeats)
        out[model] = dict(elements=op.n_elements, batched_per_particle_s=tb / len(pids))
    return dict(dump=os.path.basename(path), shape=shape.name, particles=len(pids),
                contacts=ncont, points=int(op.points.shape[0]), models=out)


def load_models_main(a):
    """``--load-models``: the three load models side by side (module docstring)."""
    load0, t0 = os.getloadavg(), time.time()
    rep = 3 if a.quick else 7
    res = dict(kind="bem_load_models",
               started=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(t0)),
               threads=os.environ.get("OMP_NUM_THREADS", "default"), load_start=load0,
               timer="process_time, the smallest of %d calls" % rep)
    res["particle"] = load_model_particle(1265, 64 if a.quick else 256, rep)
    res["packings"] = [load_model_dump(p, rep) for p in (a.dumps or [])]
    res["load_end"] = os.getloadavg()
    res["elapsed_s"] = time.time() - t0
    for row in [res["particle"]] + res["packings"]:
        ms = row["models"]
        pap = ms["paper"]["batched_per_particle_s"]
        name = row.get("shape", "octagon, 4 contacts")
        print(f"{name} ({row['points']} points): per particle, batched: " + ", ".join(
            f"{m} {ms[m]['batched_per_particle_s'] * 1e6:.0f} us "
            f"({ms[m]['batched_per_particle_s'] / pap:.2g}x paper)" for m in MODELS),
            flush=True)
    out = a.output if a.output_given else os.path.join(HERE, "results",
                                                       "bem_load_models.json")
    with open(out, "w") as fh:
        json.dump(res, fh, indent=1)
    print(f"wrote {out} (load {load0[0]:.1f} -> {res['load_end'][0]:.1f})")


def matmul_rate(n, repeats):
    a = np.random.default_rng(0).random((n, n))
    b = np.random.default_rng(1).random((n, n))
    a @ b
    med(lambda: a @ b, max(repeats, 10), key="mm")
    return 2.0 * n ** 3 / BEST["mm"]


def setup_parts(shape, el, repeats):
    """Time the set-up steps separately; returns dict."""
    solver = pybsem.StressSolver(shape, element_length=el)   # warm (numba compiled)
    b = solver.boundary
    nu, G = solver.nu_kernel, solver.shear_modulus
    t_asm, system = med(lambda: assembly.assemble(b, nu, G, "quadratic", "numba"), repeats)
    n2 = system.A.shape[0]
    t_lu, reg = med(lambda: regularise.RegularisedSolver(system.A, system.B, system.points,
                                                         b.midpoints, "bordered"), repeats,
                    key="lu")
    t_x, X = med(lambda: reg.traction_to_displacement(), repeats, key="x")
    t_all, _ = med(lambda: pybsem.StressSolver(shape, element_length=el), repeats)
    nb = n2 + 3
    N2 = system.B.shape[1]
    return dict(elements=solver.n_elements, unknowns=n2, setup_s=t_all, assemble_s=t_asm,
                lu_s=t_lu, x_solve_s=t_x, lu_best_s=BEST["lu"], x_solve_best_s=BEST["x"], lu_flops=2.0 / 3.0 * nb ** 3,
                x_solve_flops=2.0 * nb * nb * N2), solver


def operator_cost(solver, m, repeats):
    P = grid_points(solver, m)

    def build():
        solver.clear_cache()
        return solver.operator(P)
    t_op, K = med(build, repeats)
    # its parts: the integrals, and the dense product Sm @ XP
    b = solver.boundary
    t_int, (Dm, Sm) = med(lambda: assembly.interior_operators(
        b, P, solver.nu_kernel, solver.shear_modulus, solver.scheme, solver.backend), repeats)
    XP = solver._XP
    t_mm, _ = med(lambda: Sm @ XP, max(repeats, 5), key="prod")
    flops_mm = 2.0 * Sm.shape[0] * Sm.shape[1] * XP.shape[1]
    return dict(points=len(P), operator_s=t_op, integrals_s=t_int, product_s=t_mm, product_best_s=BEST["prod"],
                product_flops=flops_mm, operator_mb=K.nbytes / 1e6), P


def per_particle(solver, P, repeats, inner=200):
    f, at, roles = contacts()
    solver.operator(P)

    def many():
        for _ in range(inner):
            solver.stress(P, forces=f, at=at, roles=roles)
    t, _ = med(many, repeats)
    # the linear map alone (traction given per element, columns of the loaded elements)
    loads = solver.contact_loads(f, at, roles)
    el = loads.elements
    cols = np.column_stack([2 * el, 2 * el + 1]).reshape(-1)
    vals = (loads.forces / solver.boundary.lengths[el, None]).reshape(-1)
    K = solver.operator(P)

    def gemv():
        for _ in range(inner):
            (K[:, cols] @ vals)
    t2, _ = med(gemv, repeats)
    out = dict(per_particle_s=t / inner, linear_map_s=t2 / inner, loaded_columns=len(cols))
    # the batched call (one vectorised coupling and one product for k particles)
    k = 256
    F = np.tile(f, (k, 1))
    AT = np.tile(at, (k, 1))
    part = np.repeat(np.arange(k), len(f))
    solver.stress_many(P, forces=F, at=AT, roles=roles * k, particle=part)
    tb, _ = med(lambda: solver.stress_many(P, forces=F, at=AT, roles=roles * k,
                                           particle=part), repeats)
    out["batched_per_particle_s"] = tb / k
    out["batch_k"] = k
    return out


def from_scratch(shape, el, P, repeats):
    """The paper's way: a full BEM solve per particle (assemble, LU, one solve, interior)."""
    f, at, roles = contacts()
    s0 = pybsem.StressSolver(shape, element_length=el)
    b = s0.boundary
    nu, G = s0.nu_kernel, s0.shear_modulus
    t = s0.contact_tractions(f, at, roles).reshape(-1)
    t = regularise.apply_balancing(np.eye(t.size), s0._bal) @ t    # P t: balanced

    def solve():
        system = assembly.assemble(b, nu, G, "quadratic", "numba")
        reg = regularise.RegularisedSolver(system.A, system.B, system.points, b.midpoints,
                                           "bordered")
        u = reg.solve(system.B @ t)
        Dm, Sm = assembly.interior_operators(b, P, nu, G, "quadratic", "numba")
        return (Dm @ t - Sm @ u).reshape(-1, 3)
    tt, sig = med(solve, repeats)
    ref = s0.stress(P, forces=f, at=at, roles=roles)
    err = float(np.max(np.abs(sig - ref)) / np.max(np.abs(ref)))
    return dict(from_scratch_s=tt, agreement=err)


def memory_per_shape(shape, el, P):
    tracemalloc.start()
    s = pybsem.StressSolver(shape, element_length=el)
    s.operator(P)
    cur, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return dict(solver_mb=cur / 1e6, peak_mb=peak / 1e6)


def rates_of(setups, mm):
    peak = max(mm.values())
    rates = []
    for d in setups:
        r = dict(elements=d["elements"],
                 lu_gflops=d["lu_flops"] / d["lu_best_s"] / 1e9,
                 x_solve_gflops=d["x_solve_flops"] / d["x_solve_best_s"] / 1e9,
                 product_gflops=d["product_flops"] / d["product_best_s"] / 1e9)
        r.update({k + "_frac": r[k] / (peak / 1e9) for k in list(r) if k.endswith("gflops")})
        rates.append(r)
    return rates


def merge(paths, out):
    """Pool passes: every time the smallest of the passes' medians (the load only adds),
    the matmul rate the largest."""
    ds = [json.load(open(p)) for p in paths]
    base = ds[0]
    for key in ("setups", "points"):
        for i, d in enumerate(base[key]):
            for other in ds[1:]:
                o = other[key][i]
                for k, v in o.items():
                    if k.endswith("_s") and isinstance(v, (int, float)):
                        d[k] = min(d[k], v)
    mm = {}
    for d in ds:
        for n, v in d["matmul_flops"].items():
            mm[n] = max(mm.get(n, 0.0), v)
    base["matmul_flops"] = mm
    base["rates"] = rates_of(base["setups"], mm)
    base["merged_from"] = [dict(started=d.get("started"), load_start=d.get("load_start"),
                                load_end=d.get("load_end")) for d in ds]
    with open(out, "w") as f:
        json.dump(base, f, indent=1)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("-o", "--output", default=os.path.join(HERE, "results", "bem.json"))
    ap.add_argument("--merge", nargs="+", metavar="JSON",
                    help="only pool these result files into --output (smallest times)")
    ap.add_argument("--load-models", action="store_true",
                    help="only the per-particle cost of the paper, point and hertz models")
    ap.add_argument("--dumps", nargs="+", metavar="DUMP",
                    help="with --load-models: contact dumps timed through the stress "
                         "command's operator")
    a = ap.parse_args(argv)
    a.output_given = "-o" in (argv or sys.argv) or "--output" in (argv or sys.argv)
    if a.load_models:
        load_models_main(a)
        return
    if a.merge:
        merge(a.merge, a.output)
        return
    os.makedirs(os.path.dirname(a.output), exist_ok=True)
    rep = 2 if a.quick else 3
    shape = octagon()
    load0 = os.getloadavg()
    t_start = time.time()
    # warm up numba (compiled on first use, cached on disk)
    pybsem.StressSolver(shape).operator(np.zeros((1, 2)))

    factors = [2.0, 1.0, 0.5] if a.quick else [4.0, 2.0, 1.0, 0.5, 0.25]
    m_fixed = 200
    setups = []
    for fct in factors:
        d, solver = setup_parts(shape, A * fct, rep)
        oc, P = operator_cost(solver, m_fixed, rep)
        pp = per_particle(solver, P, rep, inner=50 if a.quick else 200)
        fs = from_scratch(shape, A * fct, P, 1 if fct < 0.5 else rep)
        mem = memory_per_shape(shape, A * fct, P)
        d.update(oc)
        d.update(pp)
        d.update(fs)
        d.update(mem)
        d["element_length"] = A * fct
        setups.append(d)
        print(f"N={d['elements']:4d}: setup {d['setup_s']*1e3:.1f} ms (assemble "
              f"{d['assemble_s']*1e3:.1f}, LU {d['lu_s']*1e3:.1f}, X {d['x_solve_s']*1e3:.1f}); "
              f"operator({d['points']} pts) {d['operator_s']*1e3:.1f} ms; per particle "
              f"{d['per_particle_s']*1e6:.0f} us (map {d['linear_map_s']*1e6:.1f} us, batched "
              f"{d.get('batched_per_particle_s', float('nan'))*1e6:.1f} us); "
              f"from scratch {d['from_scratch_s']*1e3:.1f} ms (agree {d['agreement']:.1e})",
              flush=True)

    # the operator against the number of points at the default element length
    solver = pybsem.StressSolver(shape)
    ms = [50, 200, 800] if a.quick else [50, 200, 800, 3200]
    points = []
    for m in ms:
        oc, P = operator_cost(solver, m, rep)
        pp = per_particle(solver, P, rep, inner=50 if a.quick else 200)
        oc.update(pp)
        points.append(oc)
        print(f"m={oc['points']}: operator {oc['operator_s']*1e3:.1f} ms (integrals "
              f"{oc['integrals_s']*1e3:.1f}, product {oc['product_s']*1e3:.2f}); per particle "
              f"{oc['per_particle_s']*1e6:.0f} us (map {oc['linear_map_s']*1e6:.1f} us)",
              flush=True)

    # practical limit: numpy matmul at sizes near those of the set-up
    mm = {}
    for n in ([256, 1024] if a.quick else [128, 256, 512, 1024, 2048]):
        mm[n] = matmul_rate(n, rep)
        print(f"numpy matmul {n}: {mm[n]/1e9:.2f} GFLOP/s", flush=True)
    peak = max(mm.values())
    rates = []
    for d in setups:
        rates.append(dict(elements=d["elements"],
                          lu_gflops=d["lu_flops"] / d["lu_best_s"] / 1e9,
                          x_solve_gflops=d["x_solve_flops"] / d["x_solve_best_s"] / 1e9,
                          product_gflops=d["product_flops"] / d["product_best_s"] / 1e9))
    for r in rates:
        r.update({k + "_frac": r[k] / (peak / 1e9) for k in list(r) if k.endswith("gflops")})
        print(f"N={r['elements']}: LU {r['lu_gflops']:.2f} GFLOP/s ({100*r['lu_gflops_frac']:.0f}%), "
              f"X solve {r['x_solve_gflops']:.2f} ({100*r['x_solve_gflops_frac']:.0f}%), "
              f"Sm@XP {r['product_gflops']:.2f} ({100*r['product_gflops_frac']:.0f}%)")
    out = dict(kind="bem", started=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(t_start)),
               elapsed_s=time.time() - t_start, load_start=load0, load_end=os.getloadavg(),
               threads=os.environ.get("OMP_NUM_THREADS", "default"),
               setups=setups, points=points, matmul_flops=mm, rates=rates)
    with open(a.output, "w") as f:
        json.dump(out, f, indent=1)
    print(f"wrote {a.output}")


if __name__ == "__main__":
    main()
