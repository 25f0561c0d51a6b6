"""pybsem.dem: the total force is continuous when a vertex slides past a corner (the closest
feature changes edge -> vertex -> next edge), with and without friction.

The continuous rules ("continuous", docs/reference-dem.md) pass; contact model v1's corner
rule and feature-keyed history are shown to jump, by the amounts predicted."""

import math

import numpy as np
import pytest

from pybsem.dem import Scene
from pybsem.shapes import disk, make_shape

KN, KT, MU = 6e8, 1.2e7, 0.5
A_S = 1e-3


def square(half, a, name):
    h = half
    return make_shape(name, [[-h, -h], [h, -h], [h, h], [-h, h]], a)


BIG = square(0.02, A_S, "big")
DIAMOND = make_shape("diamond", [[0, -0.01], [0.01, 0], [0, 0.01], [-0.01, 0]], A_S)
GAP = 1.5e-3  # vertex to edge line: delta = 2a - GAP = 5e-4


def sweep(rules, ids, xs, tilt=0.0, mu=0.0, v=None, dt=1e-5, preload=False):
    """The diamond's bottom vertex at height GAP above the big square's top edge line,
    moved through x = xs (the corner is at x = 0.02); returns the total force on it."""
    sc = Scene([BIG, DIAMOND], [0, 1], [[0, 0], [xs[0], 0.02 + GAP + 0.01]], [0.0, tilt],
               ids=ids, mu=mu, rules=rules, dt=dt)
    if v is not None:
        sc.velocity = [[0, 0], [v, 0]]
    out = []
    for k, x in enumerate(xs):
        sc.positions = [[0, 0], [x, 0.02 + GAP + 0.01]]
        sc.compute_forces()
        if preload and k == 0:
            # start in the sliding state: every contact's xi beyond the Coulomb limit
            sc.history = {key: math.copysign(1.0, xi) for key, xi in sc.history.items()}
            sc.compute_forces(update_history=False)
        out.append(sc.force[1].copy())
    return np.array(out)


@pytest.mark.parametrize("ids", [(1, 2), (2, 1)])
def test_frictionless_corner_slide_is_continuous(ids):
    dx = 1e-6
    xs = 0.02 + np.arange(-300, 300) * dx
    F = sweep("continuous", ids, xs)
    jumps = np.abs(np.diff(F, axis=0)).max()
    # each contact force is kn * delta along a normal that turns by at most dx / d per
    # sample: Lipschitz, |dF| <= 2 contacts * kn * dx * (1 + delta / d)
    assert jumps < 3 * KN * dx
    assert np.abs(F).max() > 0.9 * KN * 5e-4


@pytest.mark.parametrize("ids", [(1, 2), (2, 1)])
def test_v1_corner_rule_jumps_by_one_contact(ids):
    # contact model v1: before the corner, (diamond vertex, big's top edge) plus (big's corner,
    # diamond's vertex) are both counted; at x = 0.02 the first becomes vertex-vertex and
    # the pair is deduplicated: the force drops by a whole contact, kn * delta
    xs = 0.02 + np.arange(-5, 5) * 1e-6
    F = sweep("v1", ids, xs)
    dF = np.abs(np.diff(F[:, 1]))
    k = int(np.argmax(dF))
    assert xs[k] < 0.02 <= xs[k + 1]
    assert dF[k] == pytest.approx(KN * (2 * A_S - GAP), rel=1e-3)


def test_sliding_friction_corner_slide_is_continuous():
    # sliding (xi preloaded beyond the limit) at 0.05 m/s: the history is keyed by the
    # vertex, not the feature, so xi survives edge -> vertex -> edge
    v, dt = 0.05, 1e-5
    dx = v * dt
    xs = 0.02 + np.arange(-400, 400) * dx
    F = sweep("continuous", (1, 2), xs, mu=MU, v=v, dt=dt, preload=True)
    fx = F[:, 0]
    assert fx.min() < -0.9 * MU * KN * 5e-4  # friction at the limit, opposing +x
    jumps = np.abs(np.diff(F, axis=0)).max()
    assert jumps < 3 * (1 + MU) * KN * dx


def test_v1_feature_keyed_history_resets_friction_at_the_corner():
    v, dt = 0.05, 1e-5
    xs = 0.02 + np.arange(-50, 50) * v * dt
    F = sweep("v1", (1, 2), xs, mu=MU, v=v, dt=dt, preload=True)
    jumps = np.abs(np.diff(F[:, 0]))
    assert jumps.max() > 0.5 * MU * KN * 5e-4


def test_disk_rolling_over_a_corner_matches_the_exact_overlap():
    # rules "continuous": a disk against a polygon is the disk's centre against the core:
    # the force is kn (R + a - dist(centre, core)) along the distance's gradient
    R, a = 0.01, A_S
    sc = Scene([disk(R), BIG], [0, 1], [[0.0, 0.1], [0.0, 0.0]], 0.0, ids=[2, 1], mu=0.0)
    corner = np.array([0.02, 0.02])
    for phi in np.linspace(0.0, math.pi / 2, 41):  # around the corner from the top face
        c = corner + (R + a - 3e-4) * np.array([math.sin(phi), math.cos(phi)])
        sc.positions = [c, [0, 0]]
        F = sc.compute_forces().force[0]
        assert np.allclose(F, KN * 3e-4 * np.array([math.sin(phi), math.cos(phi)]), rtol=1e-9,
                           atol=1e-6)
    # along the top face towards the corner and past it: one contact, continuous
    Fs = []
    for x in 0.02 + np.arange(-200, 200) * 1e-6:
        sc.positions = [[x, 0.02 + R + a - 3e-4], [0, 0]]
        r = sc.compute_forces()
        assert r.raw_int.shape[0] == 1
        Fs.append(r.force[0].copy())
    assert np.abs(np.diff(np.array(Fs), axis=0)).max() < 2 * KN * 1e-6


def corner_collision_energy_error(rules, dt):
    # the diamond's vertex hits the big square's top face just before its corner and
    # slides past the corner while in contact (frictionless, undamped)
    sc = Scene([BIG, DIAMOND], [0, 1], [[0, 0], [0.01997, 0.02 + 2 * A_S + 0.01 + 1e-5]], 0.0,
               velocity=[[0, 0], [0.5, -0.3]], mu=0.0, rules=rules, dt=dt)
    E0 = sc.energy()
    dev = 0.0
    for _ in range(int(round(6e-4 / dt))):
        sc.step(1)
        dev = max(dev, abs(sc.energy() - E0))
    return dev / E0


def test_corner_collision_energy_continuous_vs_v1():
    e1 = corner_collision_energy_error("continuous", 1e-6)
    e2 = corner_collision_energy_error("continuous", 5e-7)
    assert e1 < 2e-4 and e2 < e1 / 3
    # v1 drops a whole contact when the pair becomes mutual vertex-vertex: ~9 % of the
    # energy is lost, whatever dt
    assert corner_collision_energy_error("v1", 1e-6) > 0.05
