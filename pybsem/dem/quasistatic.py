"""Run a scene until the quasi-static criteria of paper eqs. 30-31 hold (contact-model.md
section 7)."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

__all__ = ["QuasiStaticResult", "run_to_quasistatic"]


@dataclass
class QuasiStaticResult:
    """``reached``: the criteria held at the last check; ``steps``: steps run by this call
    (the first check at which the criteria held, a multiple of ``check_every``);
    ``max_F max_tau max_v max_omega`` at the last check; ``tolerances`` (e_f, e_tau, e_v,
    e_w); ``trace``: one (step, time, energy, max_F, max_tau, max_v, max_omega) per check;
    ``wall_seconds``."""

    reached: bool
    steps: int
    time: float
    max_F: float
    max_tau: float
    max_v: float
    max_omega: float
    tolerances: tuple
    trace: list = field(default_factory=list)
    wall_seconds: float = 0.0


def run_to_quasistatic(scene, max_steps=200_000, check_every=1000, e_f=None, e_tau=None,
                       e_v=1e-4, e_w=1e-4, progress=False, stream=None,
                       include_bar=True):
    """Step ``scene`` in chunks of ``check_every`` until ``scene.quasistatic(...)`` holds or
    ``max_steps`` steps have run (checked after every chunk, never before the first one).
    ``include_bar``: see :meth:`Scene.quasistatic`. ``progress``: True prints one line per check (or per
    ``progress`` checks if an int) on ``stream`` (stderr); a callable gets each trace row."""
    d = scene.default_tolerances()
    tol = (d[0] if e_f is None else float(e_f), d[1] if e_tau is None else float(e_tau),
           float(e_v), float(e_w))
    stream = sys.stderr if stream is None else stream
    every = int(progress) if (progress is not True and isinstance(progress, int)) else 1
    t0 = time.perf_counter()
    trace = []
    done = 0
    q = (False,) + scene.quasistatic(*tol)[1:]
    k = 0
    while not q[0] and done < max_steps:
        n = min(int(check_every), max_steps - done)
        scene.step(n)
        done += n
        q = scene.quasistatic(*tol, include_bar=include_bar)
        row = (scene.step_count, scene.time, scene.energy(), q[1], q[2], q[3], q[4])
        trace.append(row)
        k += 1
        if callable(progress):
            progress(row)
        elif progress and k % every == 0:
            stream.write(f"step {row[0]:>8d} t={row[1]:.5g}s E={row[2]:.6g}J  "
                         f"F/e_f={row[3] / tol[0]:.3g} tau/e_tau={row[4] / tol[1]:.3g} "
                         f"v/e_v={row[5] / tol[2]:.3g} w/e_w={row[6] / tol[3]:.3g}"
                         f"{'  QUASI-STATIC' if q[0] else ''}\n")
            stream.flush()
    return QuasiStaticResult(bool(q[0]), done, scene.time, q[1], q[2], q[3], q[4], tol, trace,
                             time.perf_counter() - t0)
