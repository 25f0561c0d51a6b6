"""Contact loads: the BEM's load models against a P4 finite element reference.

``python -m pybsem.validate contacts`` runs, for every case of
:mod:`pybsem.validate.contact_cases`:

1. the FEM reference (:mod:`pybsem.validate.fem_contacts`) on a ladder of meshes
   (:data:`LEVELS`: far size ``h`` and grading around the loads shrinking together), for
   point-like loads (Hertz-shaped patches of half-width :data:`POINT_HALF_WIDTH`, tangential
   traction proportional to the pressure) and for Hertz patches (half-width from the
   contact's ``R*``, Cattaneo-Mindlin tangential traction with ``mu``); the finest mesh is
   the reference, the others give its convergence;
2. the BEM (``pybsem.StressSolver``) for every load model (``paper``, ``point``,
   ``hertz``), scheme and element length, at the same sample points; ``paper`` and
   ``point`` are compared with the point-like reference, ``hertz`` with the Hertz one.

Errors: at each sample point the largest component of the stress difference, over the
normaliser ``S`` = the largest principal stress magnitude of the reference over the deep
band (>= 5 mm); per band the maximum and the root mean square over the band's points. Times,
in CPU seconds of this process (``time.process_time``; run with one BLAS thread,
``OMP_NUM_THREADS=1``, or a waiting second thread is counted too): the solver set-up (per
shape); one particle on the batched path (``stress_many`` for :data:`BATCH_K` particles with
the case's contacts, over k: the fastest of 25 calls, 3 for hertz, with the load average),
and one ``stress`` call with the cached point operator (the median of 7).

3. the BEM (``point``, quadratic) against itself at :data:`SELF_LENGTH`: the convergence
   rate where the error at the study's lengths is below the FEM's own accuracy.

Outputs: ``OUT/figures/validation_contacts.csv`` (BEM errors),
``validation_contacts_fem.csv`` (FEM convergence), ``validation_contacts_self.csv`` (the
BEM against its finer self), ``validation_contacts_hertz.csv`` (Hertz axis check), and
``validation_contacts_*.png``.
"""

from __future__ import annotations

import csv
import math
import os
import time
import warnings

import numpy as np

from .._files import atomic_output
from . import contact_cases as cc
from .fem_contacts import ContactFEM, Patch, hertz_half_width, patch_effect

__all__ = ["LEVELS", "POINT_HALF_WIDTH", "MODELS", "reference", "bem_rows", "self_rows",
           "run", "band_errors", "hertz_axis", "paper_load_patches"]

#: FEM mesh ladder (far element size h in m, grading around the loads), coarse to fine
LEVELS = ((4e-3, 0.4), (2.8e-3, 0.28), (2e-3, 0.2), (1.4e-3, 0.14))
QUICK_LEVELS = ((4e-3, 0.4), (2.8e-3, 0.28))
#: half-width of the FEM's point-like patches, m
POINT_HALF_WIDTH = 5e-6
MODELS = ("paper", "point", "hertz")
SCHEMES = ("quadratic", "constant")
#: element lengths of the study: the default 1 mm, two halvings, and two coarser ones (at
#: 1 mm the polygon cases' deep error is at the FEM's own accuracy: the cut per halving is
#: measured against the FEM from 4 and 2 mm, and against :data:`SELF_LENGTH`)
LENGTHS = (4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4)
#: element length of the BEM self-reference (``point``, quadratic) of the convergence rate
SELF_LENGTH = 1.25e-4
#: particles per batched call of the timing (:func:`batched_time`), per load model (a hertz
#: particle costs ~50x a point one)
BATCH_K = {"paper": 64, "point": 64, "hertz": 16}
G, NU = 2e9, 0.2

BEM_FIELDS = ["case", "model", "reference", "scheme", "element_length", "n_elements", "band", "n_points",
              "n_nan", "err_max", "err_rms", "t_setup", "t_particle", "t_batch_particle", "batch_k",
              "load", "normaliser", "imbalance_moment"]
FEM_FIELDS = ["case", "loads", "h", "grading", "ndof", "n_elements", "t_total", "band",
              "diff_max", "imbalance_force", "imbalance_moment", "reaction"]
SELF_FIELDS = ["case", "model", "scheme", "element_length", "reference_length", "band",
               "n_points", "err_max", "err_rms", "normaliser", "t_reference"]
HERTZ_FIELDS = ["method", "element_length", "b", "p0_exact", "p0", "p0_err", "tau_max",
                "z_tau_max_over_b", "tau_err", "z_err", "profile_err"]
#: maximum of tau_1 / p0 on the Hertz axis and its depth / b: the maximum of
#: zeta - zeta^2 / sqrt(1 + zeta^2) (Johnson 4.49), to 1e-12
HERTZ_TAU_MAX, HERTZ_Z_TAU_MAX = 0.3002831060, 0.7861513779


def fem_patches(case, loads):
    """The FEM's boundary loads for ``loads`` = "point" (point-like) or "hertz"."""
    o = case.outline
    s0 = o.project(case.points)
    if loads == "point":
        return [Patch(s, c.force, POINT_HALF_WIDTH) for s, c in zip(s0, case.contacts)]
    out = []
    for s, c in zip(s0, case.contacts):
        _, n0, _ = o.frame(s)
        Fn = float(c.force @ n0[0])
        out.append(Patch(s, c.force, hertz_half_width(Fn, c.R_star, G, NU), mu=cc.MU))
    return out


def paper_load_patches(case, solver):
    """The paper's rule's element loads as uniform FEM patches on the BEM's own polygon
    (the dilated polygon, or a disk's inscribed polygon).

    Returns (outline, patches): the FEM problem whose exact solution the BEM with
    ``load_model="paper"`` approximates, so that the two differ by the BEM's discretisation
    alone.
    """
    from .fem_contacts import Outline

    outline = Outline.polygon(solver.boundary.nodes)
    loads = solver.contact_loads(case.forces, case.points, case.roles)
    mid = solver.element_midpoints[loads.elements]
    half = 0.5 * solver.element_lengths[loads.elements]
    patches = [Patch(s, f, w, profile="uniform")
               for s, f, w in zip(outline.project(mid), loads.forces, half)]
    return outline, patches


def band_errors(sigma, ref, band, S):
    """{band: (n, n_nan, max, rms)} of the largest stress-component error over S."""
    e = np.abs(np.asarray(sigma) - ref).max(axis=1) / S
    out = {}
    for b in cc.BANDS:
        m = band == b
        v = e[m]
        ok = v[np.isfinite(v)]
        out[b] = (int(m.sum()), int(m.sum() - ok.size),
                  float(ok.max()) if ok.size else math.nan,
                  float(np.sqrt(np.mean(ok ** 2))) if ok.size else math.nan)
    return out


def normaliser(ref, band):
    """Largest principal stress magnitude of ``ref`` over the deep band, Pa."""
    s = ref[band == "deep"]
    c = 0.5 * (s[:, 0] + s[:, 1])
    r = np.hypot(0.5 * (s[:, 0] - s[:, 1]), s[:, 2])
    return float(np.max(np.abs(c) + r))


def reference(case, loads, points, band, levels=LEVELS, log=print):
    """FEM stress at ``points`` on each level; rows of the convergence table.

    Returns ``(sigma of the finest level, rows, patch effect or None)``.
    """
    patches = fem_patches(case, loads)
    sig, fems = [], []
    for h, g in levels:
        t0 = time.process_time()
        f = ContactFEM(case.outline, patches, h=h, grading=g, shear_modulus=G, poisson=NU)
        sig.append(f.run(points))
        fems.append((f, time.process_time() - t0))
        log(f"  fem {case.name} {loads}: h={h * 1e3:.2g} mm grading={g:g} ndof={f.ndof} "
            f"({fems[-1][1]:.1f} s)")
    ref = sig[-1]
    S = normaliser(ref, band)
    rows = []
    for (h, g), s, (f, t) in zip(levels, sig, fems):
        for b, (n, _, mx, _) in band_errors(s, ref, band, S).items():
            rows.append({"case": case.name, "loads": loads, "h": h, "grading": g,
                         "ndof": f.ndof, "n_elements": f.n_elements, "t_total": t, "band": b,
                         "diff_max": mx, "imbalance_force": f.imbalance["relative_force"],
                         "imbalance_moment": f.imbalance["relative_moment"],
                         "reaction": f.reaction / cc.LOAD})
    eff = patch_effect(points, case.outline, patches) if loads == "point" else None
    return ref, rows, eff


def _solver(shape, model, scheme, h):
    """The StressSolver of one row of the study."""
    import pybsem

    return pybsem.StressSolver(shape, element_length=h, scheme=scheme, load_model=model,
                               shear_modulus=G, poisson=NU, warn_imbalance=None)


def _hertz_kwargs(case, model):
    """Per-contact Hertz data for the hertz model: R* and mu."""
    if model != "hertz":
        return {}
    return {"R_star": np.array([c.R_star for c in case.contacts]), "mu": cc.MU}


def batched_time(solver, case, model, points, repeats, k=None):
    """Time per particle on the batched path: ``stress_many`` for ``k`` particles carrying
    the case's contacts (concatenated, as a dump's rows), the fastest of ``repeats`` calls
    over k (on a shared machine the load only adds); and the 1-minute load average after
    them.
    """
    k = BATCH_K[model] if k is None else k
    n = len(case.contacts)
    kw = dict(forces=np.tile(case.forces, (k, 1)), at=np.tile(case.points, (k, 1)),
              roles=case.roles * k, particle=np.repeat(np.arange(k), n), n_particles=k)
    hz = _hertz_kwargs(case, model)
    if hz:
        kw.update(R_star=np.tile(hz["R_star"], k), mu=hz["mu"])
    solver.stress_many(points, **kw)                  # warm: the operator is cached already
    ts = []
    for _ in range(repeats):
        t1 = time.process_time()
        solver.stress_many(points, **kw)
        ts.append(time.process_time() - t1)
    return float(np.min(ts)) / k, float(os.getloadavg()[0])


def bem_rows(case, points, band, refs, models=MODELS, schemes=SCHEMES, lengths=LENGTHS,
             repeats=7, log=print, keep=None):
    """BEM errors per model, scheme, element length and band; ``keep`` (a dict) gets the
    stresses, keyed by (model, scheme, element length)."""
    rows = []
    for model in models:
        ref, S = refs["hertz" if model == "hertz" else "point"]
        for scheme in schemes:
            for h in lengths:
                t0 = time.process_time()
                solver = _solver(case.shape, model, scheme, h)
                kw = dict(forces=case.forces, at=case.points, roles=case.roles,
                          **_hertz_kwargs(case, model))
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    sigma = solver.stress(points, **kw)
                    t_setup = time.process_time() - t0
                    if keep is not None:
                        keep[(model, scheme, h)] = sigma
                    ts = []
                    for _ in range(repeats):
                        t1 = time.process_time()
                        solver.stress(points, **kw)
                        ts.append(time.process_time() - t1)
                    t_batch, load = batched_time(solver, case, model, points,
                                                 3 if model == "hertz" else 25)
                for b, (n, nn, mx, rms) in band_errors(sigma, ref, band, S).items():
                    rows.append({"case": case.name, "model": model, "scheme": scheme,
                                 "reference": "hertz" if model == "hertz" else "point",
                                 "element_length": h, "n_elements": solver.n_elements,
                                 "band": b, "n_points": n, "n_nan": nn, "err_max": mx,
                                 "err_rms": rms, "t_setup": t_setup,
                                 "t_particle": float(np.median(ts)),
                                 "t_batch_particle": t_batch, "batch_k": BATCH_K[model],
                                 "load": load, "normaliser": S})
                d = {r["band"]: r["err_max"] for r in rows[-4:]}
                log(f"  bem {case.name} {model}/{scheme} L={h * 1e3:g} mm: deep {d['deep']:.2e}"
                    f" 2-5mm {d['2-5mm']:.2e} 0.5-2mm {d['0.5-2mm']:.2e} "
                    f"boundary {d['boundary']:.2e}")
    return rows


def self_rows(case, points, band, S, sigmas, length=SELF_LENGTH, model="point",
              scheme="quadratic", log=print):
    """The BEM against itself at ``length`` (the convergence rate below the FEM's
    accuracy): per element length of ``sigmas`` ({(model, scheme, L): stress}) and band,
    max and rms of the largest stress-component difference over ``S`` (the FEM's)."""
    t0 = time.process_time()
    solver = _solver(case.shape, model, scheme, length)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = solver.stress(points, forces=case.forces, at=case.points, roles=case.roles,
                            **_hertz_kwargs(case, model))
    t_ref = time.process_time() - t0
    rows = []
    for (m, sc, h), sigma in sorted(sigmas.items(), key=lambda kv: -kv[0][2]):
        if (m, sc) != (model, scheme):
            continue
        for b, (n, _, mx, rms) in band_errors(sigma, ref, band, S).items():
            rows.append({"case": case.name, "model": model, "scheme": scheme,
                         "element_length": h, "reference_length": length, "band": b,
                         "n_points": n, "err_max": mx, "err_rms": rms, "normaliser": S,
                         "t_reference": t_ref})
        d = {r["band"]: r["err_max"] for r in rows[-4:]}
        log(f"  bem {case.name} {model}/{scheme} L={h * 1e3:g} mm against L="
            f"{length * 1e3:g} mm: deep {d['deep']:.2e} 2-5mm {d['2-5mm']:.2e}")
    return rows


def _fem_stress(outline, patches, level, points, cache, tag):
    """``ContactFEM(outline, patches, level).run(points)`` and its relative moment
    imbalance, kept in ``cache`` (None: none) keyed on the outline, the patches, the mesh
    and the points."""
    def run():
        fem = ContactFEM(outline, patches, h=level[0], grading=level[1], shear_modulus=G,
                         poisson=NU)
        return fem.run(points), fem.imbalance["relative_moment"]
    if cache is None:
        return run()
    import hashlib

    h = hashlib.sha1(repr((tag, level, [(p.s0, tuple(p.force), p.half_width, p.mu,
                                         p.profile) for p in patches])).encode())
    for seg in outline.segments:
        h.update(seg[0].encode())
        for part in seg[1:]:
            h.update(np.ascontiguousarray(part, float).tobytes())
    h.update(np.ascontiguousarray(points, float).tobytes())
    path = os.path.join(cache, f"contacts_{tag}_{h.hexdigest()[:16]}.npz")
    if os.path.exists(path):
        z = np.load(path, allow_pickle=False)
        return z["sigma"], float(z["moment"])
    sigma, moment = run()
    os.makedirs(cache, exist_ok=True)
    with atomic_output(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, sigma=sigma, moment=moment)
    return sigma, moment


def paper_loads_rows(case, points, band, level, h=1e-3, log=print, cache=None):
    """The paper's rule at its default element length against the FEM given the very same
    element loads (:func:`paper_load_patches`): the BEM's own discretisation error, and the
    moment the rule's misplacement creates (which the BEM removes and the FEM's supports
    take up: ``imbalance_moment``)."""
    solver = _solver(case.shape, "paper", "quadratic", h)
    outline, patches = paper_load_patches(case, solver)
    inside = outline.depth(points) > 0
    ref = np.full((len(points), 3), np.nan)
    ref[inside], moment = _fem_stress(outline, patches, level, points[inside], cache,
                                      f"{case.name}_paper_loads")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sigma = solver.stress(points, forces=case.forces, at=case.points, roles=case.roles)
    S = normaliser(ref[inside], band[inside])
    rows = []
    for b, (n, nn, mx, rms) in band_errors(sigma, ref, band, S).items():
        rows.append({"case": case.name, "model": "paper", "reference": "paper element loads",
                     "scheme": "quadratic", "element_length": h,
                     "n_elements": solver.n_elements, "band": b, "n_points": n,
                     "n_nan": nn, "err_max": mx, "err_rms": rms, "normaliser": S,
                     "imbalance_moment": moment})
    log(f"  bem {case.name} paper vs FEM with its element loads: deep {rows[0]['err_max']:.2e}"
        f" (element loads' moment imbalance {moment:.1e})")
    return rows


def hertz_axis(lengths=LENGTHS, levels=LEVELS[-2:], models=("hertz",), log=print,
               cache=None):
    """Hertz line contact on a flat edge (the Brazilian octagon's top contact, R* = a).

    The stress on the load axis below the contact at ``z in (0, 3 b]``: the FEM and the
    BEM's hertz model against Johnson 4.49 (``p0 = 2 P / (pi b)``; ``tau_1 = (sigma_x -
    sigma_z) / 2 = p0 (zeta - zeta^2 / sqrt(1 + zeta^2))``, ``zeta = z / b``, peaks at
    0.3003 p0 at z = 0.7862 b). ``p0`` is read as ``-sigma_z`` at the surface point
    (z = 1e-9 m); ``profile_err`` is the largest difference of sigma_x, sigma_z from the
    half-plane closed form over the axis, over p0 (the finite body adds its own smooth
    stress, ~0.4 MPa or 3e-3 p0 here).
    """
    case = cc.make_case("brazilian_octagon")
    c0 = case.contacts[0]
    n0 = -c0.point / np.hypot(*c0.point)  # inward normal of the top edge: -y
    P = float(c0.force @ n0)
    b = hertz_half_width(P, c0.R_star, G, NU)
    p0 = 2 * P / (math.pi * b)
    z = np.concatenate([[1e-9], np.linspace(0.02, 3.0, 150) * b])
    pts = c0.point[None, :] + z[:, None] * n0[None, :]

    def row(method, h, s):
        # local axes: x along the edge, z into the body (the top edge: sigma_z = sigma_yy)
        sz, sx = s[:, 1], s[:, 0]
        tau = 0.5 * np.abs(sx - sz)
        i = int(np.argmax(tau[1:])) + 1
        # parabola through the peak's neighbours
        y0, y1, y2 = tau[i - 1:i + 2]
        dz = z[i + 1] - z[i]
        k = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
        tmax = y1 - 0.25 * (y0 - y2) * k
        zmax = z[i] + k * dz
        zeta = z / b
        ez = -p0 / np.sqrt(1 + zeta ** 2)
        ex = -p0 * ((1 + 2 * zeta ** 2) / np.sqrt(1 + zeta ** 2) - 2 * zeta)
        prof = max(np.abs(sz - ez).max(), np.abs(sx - ex).max()) / p0
        return {"method": method, "element_length": h, "b": b, "p0_exact": p0,
                "p0": -sz[0], "p0_err": -sz[0] / p0 - 1.0, "tau_max": tmax / p0,
                "z_tau_max_over_b": zmax / b,
                "tau_err": tmax / (HERTZ_TAU_MAX * p0) - 1.0,
                "z_err": zmax / (HERTZ_Z_TAU_MAX * b) - 1.0, "profile_err": prof}

    rows = []
    patches = fem_patches(case, "hertz")
    for h, g in levels:
        s, _ = _fem_stress(case.outline, patches, (h, g), pts, cache, "hertz_axis")
        rows.append(row(f"fem h={h * 1e3:g}mm g={g:g}", h, s))
        log(f"  hertz fem h={h * 1e3:g} mm: p0 {rows[-1]['p0_err']:+.2e} "
            f"tau {rows[-1]['tau_err']:+.2e} z {rows[-1]['z_err']:+.2e}")
    for model in models:
        for h in lengths:
            solver = _solver(case.shape, model, "quadratic", h)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                s = solver.stress(pts, forces=case.forces, at=case.points, roles=case.roles,
                                  **_hertz_kwargs(case, model))
            rows.append(row(f"bem {model}", h, s))
            log(f"  hertz bem {model} L={h * 1e3:g} mm: p0 {rows[-1]['p0_err']:+.2e} "
                f"tau {rows[-1]['tau_err']:+.2e} z {rows[-1]['z_err']:+.2e}")
    return rows


def write_rows(rows, path, fields):
    """CSV through an atomic rename (no partial file on failure)."""
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    with atomic_output(path) as tmp:
        with open(tmp, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
            w.writeheader()
            for r in rows:
                w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v)
                            for k, v in r.items()})


def _cached_reference(case, loads, points, band, levels, cache, log):
    """:func:`reference`, kept in ``cache`` (a folder; None: no cache) keyed on the case,
    the loads, the mesh ladder and the sample points."""
    if cache is None:
        return reference(case, loads, points, band, levels, log)
    import hashlib
    import json

    key = hashlib.sha1(json.dumps([case.name, loads, levels, POINT_HALF_WIDTH]).encode()
                       + points.tobytes()).hexdigest()[:16]
    path = os.path.join(cache, f"contacts_{case.name}_{loads}_{key}.npz")
    if os.path.exists(path):
        z = np.load(path, allow_pickle=False)
        eff = z["eff"] if z["eff"].size else None
        log(f"  fem {case.name} {loads}: from {path}")
        return z["ref"], json.loads(str(z["rows"])), eff
    ref, rows, eff = reference(case, loads, points, band, levels, log)
    os.makedirs(cache, exist_ok=True)
    with atomic_output(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, ref=ref, rows=json.dumps(rows, default=lambda v: v.item()),
                     eff=np.zeros(0) if eff is None else eff)
    return ref, rows, eff


def run(cases=cc.CASES, models=MODELS, schemes=SCHEMES, lengths=LENGTHS, out="docs",
        quick=False, figures=True, cache=None, log=print):
    """The whole study; returns (BEM rows, FEM rows, Hertz rows).

    ``cache``: a folder keeping the FEM references between runs (None: none).
    """
    levels = QUICK_LEVELS if quick else LEVELS
    bem, fem, own = [], [], []
    for name in cases:
        case = cc.make_case(name)
        points, band, _ = cc.sample_points(case)
        log(f"{name}: {len(points)} sample points "
            + ", ".join(f"{b} {int((band == b).sum())}" for b in cc.BANDS))
        refs = {}
        for loads in ("point", "hertz"):
            if loads == "hertz" and "hertz" not in models:
                continue
            ref, rows, eff = _cached_reference(case, loads, points, band, levels, cache, log)
            S = normaliser(ref, band)
            refs[loads] = (ref, S)
            fem += rows
            if eff is not None:
                for b, (n, _, mx, _) in band_errors(eff, 0 * eff, band, S).items():
                    fem.append({"case": name, "loads": "patch effect", "band": b,
                                "diff_max": mx})
        sigmas = {}
        bem += bem_rows(case, points, band, refs, models, schemes, lengths, log=log,
                        keep=sigmas)
        if "point" in models and "quadratic" in schemes and not quick:
            own += self_rows(case, points, band, refs["point"][1], sigmas, log=log)
        bem += paper_loads_rows(case, points, band, levels[-1], log=log, cache=cache)
    hertz = hertz_axis([h for h in lengths if h <= 1e-3], levels=levels[-2:], log=log,
                       cache=cache) \
        if "hertz" in models else []
    fig = os.path.join(out, "figures")
    write_rows(bem, os.path.join(fig, "validation_contacts.csv"), BEM_FIELDS)
    write_rows(fem, os.path.join(fig, "validation_contacts_fem.csv"), FEM_FIELDS)
    if own:
        write_rows(own, os.path.join(fig, "validation_contacts_self.csv"), SELF_FIELDS)
    if hertz:
        write_rows(hertz, os.path.join(fig, "validation_contacts_hertz.csv"), HERTZ_FIELDS)
    if figures:
        from . import contacts_report

        contacts_report.figures(out, log=log)
    return bem, fem, hertz
