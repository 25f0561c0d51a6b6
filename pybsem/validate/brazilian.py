"""Error against run time: BEM (both schemes) and P2 FEM on the Brazilian disk (paper 3.2, fig. 9).

Problem: disk R = 0.1 m, radial pressure p on the arcs of half-angle alpha = 7.5 deg around
(0, +-R), G = 2e3 MPa, nu = 0.2, plane strain (the stress does not depend on G, nu or the
plane assumption for this traction problem).

Errors (relative, dimensionless), measured against Hondros' closed form (oracles.py):

- ``err_centre`` = |sigma_xx(0) - sigma_xx^H(0)| / |sigma_xx^H(0)|: the tensile stress at the
  centre, as the paper's figure 9;
- ``err_diameter`` = max over 41 evenly spaced points with |y| <= 0.8 R on the loaded
  diameter x = 0 of max(|d sigma_xx|, |d sigma_yy|, |sigma_xy|) / |sigma_yy^H(0)|.

Timing (wall clock, ``time.perf_counter``), once per shape: ``t_setup`` (BEM: the
``StressSolver`` constructor, i.e. assembly, LU factorisation of the regularised matrix
and the traction-to-displacement operator; FEM: basis, stiffness assembly, condensation,
factorisation or AMG set-up; meshing apart as ``t_mesh``, counted by neither), and for the
BEM ``t_points``: the traction-to-stress operator at the evaluation points (cached per point
set, built by the first ``stress()`` call). Per load case, ``t_load`` (BEM: a ``stress()``
call with a new traction at the same points; FEM: load vector, solve, locating the points
and the stress there). ``t_total = t_setup + t_points + t_load`` is one shape, one load,
41 points: what figure 9(a) plots. ``t_single`` / ``cpu_single``: the paper's timing, "assembling and solving the matrix
with LU decomposition" for one load: for the BEM assembly + LU + one solve (building
blocks of ``pybsem.bem``, without the solver's precomputed traction-to-displacement
operator; plus ``t_points`` in ``t_single``, not in ``cpu_single``), for the FEM the same
as ``t_total`` / ``cpu_total``.
``load1``: the machine's 1-minute load average when the case started.
``cpu_total``: the process CPU time of the same work
(all threads), less sensitive than wall time to other jobs on a shared machine. Each
time is the minimum over 3 repeats for the smaller cases.
"""

from __future__ import annotations

import csv
import math
import os
import platform
import time

import numpy as np

from . import oracles

R = 0.1
ALPHA = math.radians(7.5)
G = 2e9
NU = 0.2
P = 1e6  # 1 MPa

DEFAULT_ELEMENTS = [16, 32, 64, 112, 224, 448, 900, 1800]
QUICK_ELEMENTS = [16, 32, 64, 112]
#: FEM target edge lengths h, m
DEFAULT_FEM_SIZES = [0.04, 0.02, 0.01, 0.007, 0.005, 0.0035, 0.0025, 0.00175]
QUICK_FEM_SIZES = [0.04, 0.02]

FIELDS = ["method", "scheme", "load", "n_elements", "dof", "t_mesh", "t_setup", "t_points",
          "t_load", "t_total", "cpu_total", "t_single", "cpu_single", "load1", "err_centre", "err_diameter", "sigma_xx_centre", "note"]


def diameter_points(n: int = 41) -> tuple[np.ndarray, int]:
    """Evaluation points on the loaded diameter (|y| <= 0.8 R) and the index of the centre."""
    y = np.linspace(-0.8 * R, 0.8 * R, n)
    return np.column_stack([np.zeros_like(y), y]), n // 2


def errors(sigma: np.ndarray, points: np.ndarray, ic: int) -> tuple[float, float]:
    exact = oracles.hondros_diameter(points[:, 1], P, R, ALPHA)
    sxx0, syy0 = oracles.hondros_centre(P, ALPHA)
    e0 = abs(sigma[ic, 0] - sxx0) / abs(sxx0)
    d = np.abs(sigma - exact)
    ed = float(d.max()) / abs(syy0)
    return float(e0), ed


def brazilian_traction(solver, p: float = P, alpha: float = ALPHA) -> np.ndarray:
    """Element tractions t = -p n on the elements whose midpoints lie on the loaded arcs."""
    mid = np.asarray(solver.element_midpoints)
    nrm = np.asarray(solver.element_normals)
    ang = np.arctan2(mid[:, 1], mid[:, 0])
    loaded = np.abs(np.abs(ang) - math.pi / 2) < alpha
    t = np.zeros_like(mid)
    t[loaded] = -p * nrm[loaded]
    return t


def arc_end_angles(alpha: float = ALPHA) -> list[float]:
    return [math.pi / 2 - alpha, math.pi / 2 + alpha, -math.pi / 2 - alpha, -math.pi / 2 + alpha]


def make_disk(n: int, arc_nodes: bool = True):
    import pybsem

    if arc_nodes:
        return pybsem.Disk(R, n_elements=n, nodes_at=arc_end_angles())
    return pybsem.Disk(R, n_elements=n)


def _bem_once(n, kw, arc_nodes, pts, n_repeat=3):
    import pybsem

    c0 = time.process_time()
    t0 = time.perf_counter()
    disk = make_disk(n, arc_nodes)
    solver = pybsem.StressSolver(disk, shear_modulus=G, poisson=NU, **kw)
    t1 = time.perf_counter()
    t = brazilian_traction(solver)
    sig = np.asarray(solver.stress(pts, traction=t))
    t2 = time.perf_counter()
    cpu = time.process_time() - c0
    # per load case: new tractions (scaled) at the same points
    loads = []
    for k in range(n_repeat):
        tk = t * (1.0 + 0.1 * (k + 1))
        s0 = time.perf_counter()
        solver.stress(pts, traction=tk)
        loads.append(time.perf_counter() - s0)
    t_load = float(np.median(loads))
    t_setup = t1 - t0                       # assembly, factorisation, traction->displacement
    t_points = max((t2 - t1) - t_load, 0.0)  # the stress operator at these points (cached)
    return solver, sig, t_setup, t_points, t_load, cpu


def _bem_single_solve(solver):
    """The paper's timing: assembly + LU + one solve for one load, without the solver's
    precomputed traction-to-displacement operator (pybsem.bem building blocks). Returns
    (wall, cpu)."""
    from pybsem.bem import assembly, regularise

    b = solver.boundary
    c0 = time.process_time()
    t0 = time.perf_counter()
    sysm = assembly.assemble(b, solver.nu_kernel, solver.shear_modulus, solver.scheme)
    reg = regularise.RegularisedSolver(sysm.A, sysm.B, sysm.points, b.midpoints,
                                       solver.regularisation)
    t = brazilian_traction(solver).reshape(-1)
    reg.solve(sysm.B @ t)
    return time.perf_counter() - t0, time.process_time() - c0


_WARM = set()


def bem_case(n: int, scheme: str | None, arc_nodes: bool = True, repeats: int | None = None) -> dict:
    """One BEM row: set-up and per-load timing (minimum over repeats), errors.

    The first call per scheme is preceded by a small warm-up run (numba compilation is not
    counted).
    """
    pts, ic = diameter_points()
    load1 = os.getloadavg()[0]
    kw = {} if scheme in (None, "default") else {"scheme": scheme}
    if scheme not in _WARM:
        _bem_once(16, kw, arc_nodes, pts)
        _WARM.add(scheme)
    if repeats is None:
        repeats = 7 if n <= 224 else (3 if n <= 448 else 1)
    best = None
    for _ in range(repeats):
        solver, sig, ts, tp, tl, cpu = _bem_once(n, kw, arc_nodes, pts)
        if best is None:
            best = [ts, tp, tl, cpu]
        else:
            best = [min(a, b) for a, b in zip(best, (ts, tp, tl, cpu))]
    t_setup, t_points, t_load, cpu = best
    singles = [_bem_single_solve(solver) for _ in range(repeats)]
    t_single = min(x[0] for x in singles) + t_points
    cpu_single = min(x[1] for x in singles)
    e0, ed = errors(sig, pts, ic)
    nodes_ok = arc_nodes and _has_arc_nodes(solver)
    ndof = 2 * len(solver.displacement_nodes)
    return {
        "method": "BEM",
        "scheme": (f"{solver.scheme} (default)" if scheme in (None, "default")
                   else str(scheme)),
        "load": "arc-nodes" if nodes_ok else "midpoint-selected",
        "n_elements": len(solver.element_lengths), "dof": ndof,
        "t_mesh": 0.0, "t_setup": t_setup, "t_points": t_points, "t_load": t_load,
        "t_total": t_setup + t_points + t_load, "cpu_total": cpu, "t_single": t_single,
        "cpu_single": cpu_single, "load1": load1,
        "err_centre": e0, "err_diameter": ed, "sigma_xx_centre": float(sig[ic, 0]),
        "note": f"scheme={solver.scheme}",
    }


def _has_arc_nodes(solver) -> bool:
    """True when element ends fall on the four arc ends (within 1e-9 rad)."""
    mid = np.asarray(solver.element_midpoints)
    L = np.asarray(solver.element_lengths)
    nrm = np.asarray(solver.element_normals)
    tan = np.column_stack([-nrm[:, 1], nrm[:, 0]])
    ends = np.vstack([mid + 0.5 * L[:, None] * tan, mid - 0.5 * L[:, None] * tan])
    ang = np.arctan2(ends[:, 1], ends[:, 0])
    for a in arc_end_angles():
        d = np.abs(np.angle(np.exp(1j * (ang - a))))
        if d.min() > 1e-9:
            return False
    return True


_FEM_WARM = []


def fem_case(h: float, solver: str = "auto", repeats: int | None = None) -> dict:
    """One FEM row (minimum time over repeats; a first tiny run warms scikit-fem up)."""
    from .fem import BrazilianFEM

    pts, ic = diameter_points()
    load1 = os.getloadavg()[0]
    if not _FEM_WARM:
        BrazilianFEM(0.05, R=R, alpha=ALPHA, solver="splu").run(P, pts)
        _FEM_WARM.append(True)
    if repeats is None:
        repeats = 7 if h >= 0.01 else (3 if h >= 0.005 else 1)
    best = None
    for _ in range(repeats):
        f = BrazilianFEM(h, R=R, alpha=ALPHA, shear_modulus=G, poisson=NU, solver=solver)
        sig, t_points, t_load = f.run(P, pts)
        cur = (f.timings["mesh"], f.timings["setup"], t_points, t_load,
               f.timings["setup_cpu"] + f.timings["run_cpu"])
        best = cur if best is None else tuple(min(a, b) for a, b in zip(best, cur))
    t_mesh, t_setup, t_points, t_load, cpu = best
    e0, ed = errors(sig, pts, ic)
    return {
        "method": "FEM", "scheme": f"P2-{f.method}", "load": "arc-nodes",
        "n_elements": f.n_elements, "dof": f.ndof, "t_mesh": t_mesh,
        "t_setup": t_setup, "t_points": t_points, "t_load": t_load,
        "t_total": t_setup + t_points + t_load, "cpu_total": cpu,
        "t_single": t_setup + t_points + t_load, "cpu_single": cpu, "load1": load1,
        "err_centre": e0, "err_diameter": ed,
        "sigma_xx_centre": float(sig[ic, 0]), "note": f"h={h:g} m, reaction={f.reaction:.1e} N/m",
    }


# -- analysis ------------------------------------------------------------------------------

def loglog_fit(x, y):
    """Least-squares line log10 y = a + b log10 x (paper figure 9's first-order regression)."""
    lx, ly = np.log10(np.asarray(x, float)), np.log10(np.asarray(y, float))
    b, a = np.polyfit(lx, ly, 1)
    return a, b


def time_at_error(rows, err_key, time_key, levels):
    """Interpolated run time at each error level, on the lower envelope of the log-log curve.

    The rows are sorted by time; the error is made monotone (running minimum: a longer run
    is never credited with a worse error than a shorter one) and interpolated linearly in
    log-log. Levels outside the measured error range give NaN.
    """
    rs = sorted(rows, key=lambda r: r[time_key])
    t = np.array([r[time_key] for r in rs])
    e = np.minimum.accumulate(np.array([r[err_key] for r in rs]))
    out = []
    for lev in levels:
        if not (e.min() <= lev <= e.max()):
            out.append(float("nan"))
            continue
        # first crossing below lev
        i = int(np.argmax(e <= lev))
        if i == 0:
            out.append(float(t[0]))
            continue
        le0, le1 = math.log10(e[i - 1]), math.log10(e[i])
        lt0, lt1 = math.log10(t[i - 1]), math.log10(t[i])
        w = 0.0 if le1 == le0 else (math.log10(lev) - le0) / (le1 - le0)
        out.append(10 ** (lt0 + w * (lt1 - lt0)))
    return out


def time_at_error_fit(rows, err_key, time_key, levels):
    """Run time at each error level from the log-log regression line of time against error
    (the paper's first-order fit), only inside the measured error range (else NaN)."""
    e = np.array([r[err_key] for r in rows])
    t = np.array([r[time_key] for r in rows])
    a, b = loglog_fit(e, t)
    return [10 ** (a + b * math.log10(lev)) if e.min() <= lev <= e.max() else float("nan")
            for lev in levels]


def speed_ratios(rows, err_key="err_centre", time_key="t_total", levels=None, mode="envelope"):
    """FEM time / BEM time at equal error, for each BEM scheme. Returns {scheme: [(lev, ratio)]}

    ``mode="envelope"``: interpolation on the running-minimum envelope
    (:func:`time_at_error`); ``mode="fit"``: the log-log regression lines.
    """
    tae = time_at_error if mode == "envelope" else time_at_error_fit
    fem = [r for r in rows if r["method"] == "FEM"]
    if levels is None:
        levels = [3e-2, 1e-2, 3e-3, 1e-3, 3e-4]
    out = {}
    if not fem:
        return out
    tf = tae(fem, err_key, time_key, levels)
    for key in sorted({(r["scheme"], r["load"]) for r in rows if r["method"] == "BEM"}):
        bem = [r for r in rows if r["method"] == "BEM" and (r["scheme"], r["load"]) == key]
        tb = tae(bem, err_key, time_key, levels)
        out[f"{key[0]} ({key[1]})"] = [(lev, f / b) for lev, f, b in zip(levels, tf, tb)
                                       if math.isfinite(f) and math.isfinite(b)]
    return out


def write_csv(rows, path):
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=FIELDS)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


def read_csv(path):
    rows = []
    with open(path) as fh:
        for r in csv.DictReader(fh):
            for k in FIELDS:
                if k in ("method", "scheme", "load", "note") or k not in r:
                    continue
                r[k] = float(r[k]) if k not in ("n_elements", "dof") else int(float(r[k]))
            rows.append(r)
    return rows


def plot(rows, path_prefix):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = {}
    for r in rows:
        key = "FEM P2" if r["method"] == "FEM" else f"BEM {r['scheme']} ({r['load']})"
        groups.setdefault(key, []).append(r)
    styles = {"FEM P2": ("k", "s")}
    colours = ["tab:blue", "tab:red", "tab:green", "tab:orange", "tab:purple"]
    paths = []
    for err_key, label in [("err_centre", "centre"), ("err_diameter", "diameter")]:
        fig, axes = plt.subplots(1, 2, figsize=(11, 5.0))
        for i, (key, rs) in enumerate(sorted(groups.items())):
            c, m = styles.get(key, (colours[i % len(colours)], "o"))
            rs = sorted(rs, key=lambda r: r["dof"])
            e = np.array([r[err_key] for r in rs])
            for ax, xk in zip(axes, ["t_total", "dof"]):
                x = np.array([r[xk] for r in rs])
                ax.loglog(x, e, marker=m, color=c, ls="none", label=key)
                ok = (e > 0) & (x > 0)
                if ok.sum() >= 2:
                    a, b = loglog_fit(x[ok], e[ok])
                    xx = np.logspace(np.log10(x[ok].min()), np.log10(x[ok].max()), 20)
                    ax.loglog(xx, 10 ** (a + b * np.log10(xx)), color=c, lw=1,
                              label=f"  fit slope {b:.2f}")
        axes[0].set_xlabel("wall time, set-up + one load case (s)")
        axes[1].set_xlabel("degrees of freedom")
        for ax, t in zip(axes, ["(a) error against time", "(b) error against DOF"]):
            ax.set_ylabel(f"relative error ({label})")
            ax.set_title(t)
            ax.grid(True, which="both", alpha=0.3)
        handles, labels = axes[1].get_legend_handles_labels()
        fig.legend(handles, labels, fontsize=7, loc="lower center", ncol=5)
        fig.suptitle(f"Brazilian disk, R = 0.1 m, alpha = 7.5 deg: {label} error vs Hondros")
        fig.tight_layout(rect=(0, 0.12, 1, 1))
        path = f"{path_prefix}_{label}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def machine_info() -> dict:
    import numpy
    import scipy

    info = {"python": platform.python_version(), "numpy": numpy.__version__,
            "scipy": scipy.__version__, "cpu": platform.processor() or platform.machine(),
            "cores": os.cpu_count()}
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    for mod in ("skfem", "triangle", "pyamg", "numba"):
        try:
            m = __import__(mod)
            info[mod] = getattr(m, "__version__", "?")
        except ImportError:
            info[mod] = "absent"
    return info


def headline(rows, level=1e-3) -> str:
    """One line: FEM/BEM time ratio at equal centre error, CPU time, regression lines."""
    parts = []
    for scheme, pairs in speed_ratios(rows, "err_centre", "cpu_total", levels=[3e-2, 1e-2, 3e-3, level],
                                      mode="fit").items():
        if "midpoint" in scheme or not pairs:
            continue
        lev, r = pairs[-1]
        parts.append(f"BEM {scheme.split(' (arc')[0]} {r:.2g}x at {lev:.0e}")
    if not parts:
        return "speed ratio at equal error: no overlapping error range"
    return ("FEM time / BEM time at equal centre error (CPU, log-log fits; >1: BEM faster): "
            + ", ".join(parts))


def summary_lines(rows) -> list[str]:
    lines = [headline(rows)]
    for err_key, time_key, mode in (("err_centre", "t_total", "envelope"),
                                    ("err_centre", "cpu_total", "envelope"),
                                    ("err_centre", "cpu_total", "fit"),
                                    ("err_centre", "t_single", "fit"),
                                    ("err_diameter", "t_total", "envelope"),
                                    ("err_diameter", "cpu_total", "fit")):
        for scheme, pairs in speed_ratios(rows, err_key, time_key, mode=mode).items():
            if not pairs:
                lines.append(f"{err_key} ({time_key}, {mode}): BEM {scheme}: no overlapping "
                             "error range with FEM")
                continue
            txt = ", ".join(f"{r:.2g}x at {lev:.0e}" for lev, r in pairs)
            lines.append(f"{err_key} ({time_key}, {mode}): FEM / BEM {scheme} at equal "
                         f"error: {txt}")
    return lines


def run(elements=None, fem_sizes=None, schemes=("constant", "linear", "default"), out="docs",
        quick=False, uniform=True, fem_solver="auto", log=print) -> list[dict]:
    """Run the sweep, write CSV + figures under ``out/figures``, return the rows."""
    elements = elements or (QUICK_ELEMENTS if quick else DEFAULT_ELEMENTS)
    fem_sizes = fem_sizes if fem_sizes is not None else (QUICK_FEM_SIZES if quick else DEFAULT_FEM_SIZES)
    rows = []
    for scheme in schemes:
        for n in elements:
            r = bem_case(n, scheme, arc_nodes=True)
            rows.append(r)
            log(_fmt(r))
    if uniform:
        for n in elements:
            r = bem_case(n, "constant", arc_nodes=False)
            rows.append(r)
            log(_fmt(r))
    if fem_sizes:
        from .fem import fem_available

        ok, why = fem_available()
        if not ok:
            log(f"FEM reference skipped: {why}")
        else:
            for h in fem_sizes:
                r = fem_case(h, fem_solver)
                rows.append(r)
                log(_fmt(r))
    figdir = os.path.join(out, "figures")
    csv_path = os.path.join(figdir, "validation_brazilian.csv")
    write_csv(rows, csv_path)
    log(f"wrote {csv_path}")
    if not quick:
        for p in plot(rows, os.path.join(figdir, "validation_brazilian")):
            log(f"wrote {p}")
    for line in summary_lines(rows):
        log(line)
    return rows


def _fmt(r):
    return (f"{r['method']} {r['scheme']:>9s} {r['load']:>17s} n={r['n_elements']:6d} "
            f"dof={r['dof']:7d} setup={r['t_setup']:.3g}s load={r['t_load']:.3g}s "
            f"centre={r['err_centre']:.2e} diam={r['err_diameter']:.2e}")


# -- other oracles: diametral point loads (Flamant) and the patch test ---------------------

FLAMANT_FIELDS = ["scheme", "placement", "n_elements", "dof", "t_setup", "t_load",
                  "err_centre", "err_max_r08", "err_rms_r08", "err_max_r05"]


def polar_grid(rmax: float, nr: int = 12, nt: int = 36) -> np.ndarray:
    pts = [[0.0, 0.0]]
    for r in np.linspace(rmax / nr, rmax, nr):
        th = np.arange(nt) * 2 * math.pi / nt + 0.5 * math.pi / nt
        pts.extend(np.column_stack([r * np.cos(th), r * np.sin(th)]))
    return np.array(pts)


def flamant_case(n: int, scheme: str | None, on_node: bool, Pf: float = 2e5) -> dict:
    """Diametral point loads Pf (N/m) through the contact-force path, full-field error.

    ``on_node``: the load points (0, +-R) are element nodes (split equally between two
    elements, method.md 5); else they are element midpoints. The error is normalised by
    |sigma_yy(0)| = 3 Pf / (pi R); the fields are compared on a polar grid.
    """
    import pybsem

    kw = {} if scheme in (None, "default") else {"scheme": scheme}
    # a node at pi/2 (and -pi/2 when n is even) or a midpoint there
    rot = math.pi / 2 if on_node else math.pi / 2 + math.pi / n
    t0 = time.perf_counter()
    disk = pybsem.Disk(R, n_elements=n, rotation=rot)
    solver = pybsem.StressSolver(disk, shear_modulus=G, poisson=NU, **kw)
    t1 = time.perf_counter()
    pts = polar_grid(0.8 * R)
    at = np.array([[0.0, R], [0.0, -R]])
    f = np.array([[0.0, -Pf], [0.0, Pf]])
    sig = np.asarray(solver.stress(pts, forces=f, at=at, roles=["disk", "disk"]))
    t2 = time.perf_counter()
    s0 = time.perf_counter()
    solver.stress(pts, forces=1.1 * f, at=at, roles=["disk", "disk"])
    t_load = time.perf_counter() - s0
    ex = oracles.diametral_point_loads(pts, Pf, R)
    scale = 3 * Pf / (math.pi * R)
    d = np.abs(sig - ex).max(axis=1) / scale
    r = np.hypot(pts[:, 0], pts[:, 1])
    return {
        "scheme": scheme or "default", "placement": "node" if on_node else "mid-element",
        "n_elements": n, "dof": 2 * n, "t_setup": (t1 - t0) + max(t2 - t1 - t_load, 0.0),
        "t_load": t_load, "err_centre": float(d[0]), "err_max_r08": float(d.max()),
        "err_rms_r08": float(np.sqrt(np.mean(d ** 2))), "err_max_r05": float(d[r <= 0.5 * R + 1e-12].max()),
    }


def random_convex_polygon(seed: int = 1, n: int = 7, size: float = 0.02) -> np.ndarray:
    """A random convex polygon (CCW) of circumradius ~``size``, centroid at the origin."""
    from scipy.spatial import ConvexHull

    rng = np.random.default_rng(seed)
    while True:
        th = np.sort(rng.uniform(0, 2 * math.pi, n))
        rr = size * rng.uniform(0.7, 1.0, n)
        v = np.column_stack([rr * np.cos(th), rr * np.sin(th)])
        hull = ConvexHull(v)
        v = v[hull.vertices]  # counter-clockwise
        if v.shape[0] >= 4:
            break
    x, y = v[:, 0], v[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    c = x * yn - xn * y
    A = 0.5 * c.sum()
    cen = np.array([((x + xn) * c).sum(), ((y + yn) * c).sum()]) / (6 * A)
    return v - cen


SIGMA0 = (1.0e6, -0.5e6, 0.3e6)
PATCH_FIELDS = ["scheme", "element_length_over_a", "n_elements", "where", "distance_over_L",
                "err"]


def _patch_solver(scheme, a, h, seed=1):
    import pybsem

    kw = {} if scheme in (None, "default") else {"scheme": scheme}
    shape = pybsem.Spheropolygon(random_convex_polygon(seed), a)
    solver = pybsem.StressSolver(shape, shear_modulus=G, poisson=NU, element_length=h, **kw)
    t = oracles.patch_tractions(solver.element_normals, SIGMA0)
    return shape, solver, t


def patch_case(scheme: str | None, a: float = 1e-3, h_over_a: float = 1.0) -> list[dict]:
    """Patch test: max error in the core, and the error approaching the boundary.

    Approach lines go from the centroid towards (i) an element midpoint and (ii) an element
    node (the start of that element), the distance d measured to the BEM boundary along the
    line, in element lengths L of that element.
    """
    shape, solver, t = _patch_solver(scheme, a, h_over_a * a)
    s_ref = np.abs(np.asarray(SIGMA0)).max()
    rows = []
    # core grid
    v = shape.vertices
    lo, hi = v.min(0), v.max(0)
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], 25), np.linspace(lo[1], hi[1], 25))
    g = np.column_stack([gx.ravel(), gy.ravel()])
    g = g[shape.in_core(g)]
    sig = np.asarray(solver.stress(g, traction=t))
    n = len(solver.element_lengths)
    rows.append({"scheme": scheme or "default", "element_length_over_a": h_over_a,
                 "n_elements": n, "where": "core grid (max)", "distance_over_L": float("nan"),
                 "err": float(np.abs(sig - np.asarray(SIGMA0)).max() / s_ref)})
    mids = np.asarray(solver.element_midpoints)
    L = np.asarray(solver.element_lengths)
    nrm = np.asarray(solver.element_normals)
    # a representative element whose start node is inside an edge (previous element on the
    # same edge): the longest such element
    same = np.abs((nrm * np.roll(nrm, 1, axis=0)).sum(1) - 1.0) < 1e-12
    k = int(np.argmax(np.where(same, L, -1.0))) if same.any() else int(np.argmax(L))
    tan = np.column_stack([-nrm[:, 1], nrm[:, 0]])
    node = mids[k] - 0.5 * L[k] * tan[k]
    for where, target in (("towards midpoint", mids[k]), ("towards node", node)):
        for dl in (4.0, 2.0, 1.0, 0.5, 0.25, 0.1, 0.03, 0.01):
            d = dl * L[k]
            # point at normal distance d inside the element line through the target
            pnt = target - d * nrm[k]
            s = np.asarray(solver.stress(pnt[None, :], traction=t))
            rows.append({"scheme": scheme or "default", "element_length_over_a": h_over_a,
                         "n_elements": n, "where": where, "distance_over_L": dl,
                         "err": float(np.abs(s - np.asarray(SIGMA0)).max() / s_ref)})
    return rows


def write_rows(rows, path, fields):
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


def run_flamant(elements=None, schemes=("constant", "default"), out="docs", quick=False,
                log=print):
    elements = elements or (QUICK_ELEMENTS if quick else [16, 32, 64, 112, 224, 448, 900])
    rows = []
    for scheme in schemes:
        for on_node in (True, False):
            for n in elements:
                n4 = max(4, 4 * (n // 4))  # a node at both load points needs n % 2 == 0
                r = flamant_case(n4, scheme, on_node)
                rows.append(r)
                log(f"flamant {r['scheme']:>9s} {r['placement']:>11s} n={n4:5d} "
                    f"centre={r['err_centre']:.2e} max(r<=0.8R)={r['err_max_r08']:.2e} "
                    f"max(r<=0.5R)={r['err_max_r05']:.2e}")
    path = os.path.join(out, "figures", "validation_flamant.csv")
    write_rows(rows, path, FLAMANT_FIELDS)
    log(f"wrote {path}")
    return rows


def run_patch(schemes=("constant", "default"), out="docs", quick=False, log=print):
    rows = []
    for scheme in schemes:
        for h_over_a in ((1.0,) if quick else (1.0, 0.5)):
            rs = patch_case(scheme, h_over_a=h_over_a)
            rows.extend(rs)
            for r in rs:
                log(f"patch {r['scheme']:>9s} L/a={h_over_a:g} n={r['n_elements']} "
                    f"{r['where']:>17s} d/L={r['distance_over_L']:<5g} err={r['err']:.2e}")
    path = os.path.join(out, "figures", "validation_patch.csv")
    write_rows(rows, path, PATCH_FIELDS)
    log(f"wrote {path}")
    return rows
