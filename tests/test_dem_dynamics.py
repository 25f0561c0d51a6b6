"""pybsem.dem: integration (contact-model.md 5), tangential history and Coulomb limit (3), the bar
(4), quasi-static criteria (7), energy conservation."""

import math

import numpy as np
import pytest

from pybsem.dem import Scene, run_to_quasistatic
from pybsem.shapes import disk, make_shape

KN, KT, MU = 6e8, 1.2e7, 0.5


def square(half, a, name="sq"):
    h = half
    return make_shape(name, [[-h, -h], [h, -h], [h, h], [-h, h]], a)


def D(f, v, alpha):
    return f - alpha * abs(f) * (0.0 if v == 0 else math.copysign(1.0, v))


@pytest.mark.parametrize("gamma", [0.0, 40.0])
@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_one_step_by_hand(backend, gamma):
    """A disk between the floor and the bar, every term on: local damping, normal dashpot,
    friction, bar damping (and the optional viscous damping gamma). One step computed here
    from contact-model.md sections 3-5."""
    R, dt = 0.02, 1e-5
    alpha, zeta, cb, M, Fy = 0.3, 0.2, 1e3, 5.0, -2e5
    s0 = np.array([0.1, R - 1e-4])
    v0 = np.array([0.05, -0.02])
    w0 = 3.0
    yb0, vb0 = s0[1] + R - 2e-4, -0.01
    sc = Scene([disk(R)], [0], [s0], [0.4], velocity=[v0], omega=[w0], walls={"ylo": 0.0},
               bar=dict(y=yb0, mass=M, force=Fy, damping=cb, velocity=vb0), damp_local=alpha,
               damp_normal=zeta, dt=dt, backend=backend, damp_viscous=gamma)
    m, I = sc.mass[0], sc.inertia[0]
    assert I == pytest.approx(0.5 * m * R * R, rel=1e-12)
    cn = 2 * zeta * math.sqrt(KN * m)

    def forces(s, v, w, yb, vb, xi_floor, xi_bar, update):
        # floor: N = (0, 1), T = (-1, 0), p = (sx, -delta/2), r = p - s = (0, -(R - d/2))
        d1 = R - s[1]
        r1 = np.array([0.0, -(R - d1 / 2)])
        vp = v + w * np.array([-r1[1], r1[0]])
        vn, vt = vp[1], -vp[0]
        fn1 = max(0.0, KN * d1 - cn * vn)
        x1 = xi_floor + (vt * dt if update else 0.0)
        ft1 = -KT * x1
        assert abs(ft1) < MU * KN * d1
        F1 = np.array([-ft1, fn1])
        # bar: N = (0, -1), T = (1, 0), p = (sx, sy + R - d/2)
        d2 = R - (yb - s[1])
        r2 = np.array([0.0, R - d2 / 2])
        vp = v + w * np.array([-r2[1], r2[0]]) - np.array([0.0, vb])
        vn, vt = -vp[1], vp[0]
        fn2 = max(0.0, KN * d2 - cn * vn)
        x2 = xi_bar + (vt * dt if update else 0.0)
        ft2 = -KT * x2
        F2 = np.array([ft2, -fn2])
        F = F1 + F2
        tq = (r1[0] * F1[1] - r1[1] * F1[0]) + (r2[0] * F2[1] - r2[1] * F2[0])
        fbar = Fy + fn2 - cb * vb
        return F, tq, fbar, x1, x2

    h = dt / 2
    F0, t0, fb0, x1, x2 = forces(s0, v0, w0, yb0, vb0, 0.0, 0.0, update=False)
    assert x1 == 0.0 and x2 == 0.0  # setup does not advance xi
    vh = v0 + h * (np.array([D(F0[0], v0[0], alpha), D(F0[1], v0[1], alpha)]) - gamma * m * v0) / m
    wh = w0 + h * (D(t0, w0, alpha) - gamma * I * w0) / I
    s1 = s0 + dt * vh
    th1 = 0.4 + dt * wh
    vbh = vb0 + h * fb0 / M
    yb1 = yb0 + dt * vbh
    F1, t1, fb1, x1, x2 = forces(s1, vh, wh, yb1, vbh, 0.0, 0.0, update=True)
    v1 = vh + h * (np.array([D(F1[0], vh[0], alpha), D(F1[1], vh[1], alpha)]) - gamma * m * vh) / m
    w1 = wh + h * (D(t1, wh, alpha) - gamma * I * wh) / I
    vb1 = vbh + h * fb1 / M

    sc.step(1)
    assert np.allclose(sc.positions[0], s1, rtol=1e-14, atol=0)
    assert sc.theta[0] == pytest.approx(th1, rel=1e-14)
    assert np.allclose(sc.velocity[0], v1, rtol=1e-11, atol=1e-14)
    assert sc.omega[0] == pytest.approx(w1, rel=1e-11)
    assert sc.bar_y == pytest.approx(yb1, rel=1e-14)
    assert sc.bar_velocity == pytest.approx(vb1, rel=1e-11)
    res = sc.result()
    assert np.allclose(res.force[0], F1, rtol=1e-11)
    assert res.torque[0] == pytest.approx(t1, rel=1e-10)
    assert sorted(sc.history.values()) == pytest.approx(sorted([x1, x2]), rel=1e-11)
    assert set(sc.history) == {(1, -3, 0), (1, -5, 0)}
    assert sc.step_count == 1 and sc.time == pytest.approx(dt)


def collision_energy_error(kind, dt, shift, T=4e-4):
    if kind == "disks":
        R = 0.02
        sc = Scene([disk(R)], [0, 0], [[0, 0], [2 * R + 5e-5 + shift, 0.003]], 0.0,
                   velocity=[[1, 0], [-1, 0]], mu=0.0, dt=dt)
    else:
        A, B = square(0.01, 1e-3, "a"), square(0.015, 1e-3, "b")
        sc = Scene([A, B], [0, 1], [[0, 0.004], [0.0315 + shift, 0.0]], [0.6, 0.1],
                   velocity=[[1, 0], [-1, 0]], omega=[0, 30.0], mu=0.0, dt=dt)
    E0 = sc.energy()
    dev, touched = 0.0, False
    for _ in range(int(round(T / dt))):
        sc.step(1)
        touched |= sc.result().raw_int.shape[0] > 0
        dev = max(dev, abs(sc.energy() - E0))
    assert touched and sc.velocity[0, 0] < 0  # they collided and bounced
    return dev / E0


@pytest.mark.parametrize("kind", ["disks", "squares"])
def test_collision_conserves_energy_to_second_order(kind):
    # the largest energy deviation over the run, and over 8 phases of the step relative to
    # the moment of impact (the force has a kink at delta = 0, so one run's error depends
    # on where the kink falls within a step); halving dt divides it by ~4
    errs = []
    for dt in (1e-6, 5e-7):
        errs.append(max(collision_energy_error(kind, dt, s * 2 * dt)
                        for s in np.linspace(0, 1, 8, endpoint=False)))
    ratio = errs[0] / errs[1]
    assert errs[0] < 2e-4
    assert 3.5 < ratio < 4.5, ratio


def square_on_floor(delta, a=1e-3, h=0.01, **kw):
    sq = square(h, a)
    return Scene([sq], [0], [[0.1, h + a - delta]], 0.0, walls={"ylo": 0.0}, **kw)


def test_coulomb_limit_stick_then_slip_then_reverse():
    """A square on the floor (two vertex-wall contacts of overlap delta) moved sideways at
    a prescribed velocity: each contact's tangential force grows as kt v dt per step
    (stick) until it reaches mu kn delta, then stays there (slip); on reversal it
    unloads elastically through zero to -mu kn delta."""
    delta, v, dt = 2e-5, 0.05, 1e-5
    sc = square_on_floor(delta, dt=dt)
    lim = MU * KN * delta  # 6000 N per contact
    per_step = KT * v * dt  # 6 N per step
    n_stick = int(lim // per_step)  # 1000 steps of sticking
    x = 0.1
    fx = []
    for k in range(1, n_stick + 200):
        sc.velocity = [[v, 0.0]]
        x += v * dt
        sc.positions = [[x, 0.01 + 1e-3 - delta]]
        fx.append(sc.compute_forces().force[0, 0])
    fx = np.array(fx)
    n = np.arange(1, fx.size + 1)
    expect = -2 * np.minimum(n * per_step, lim)
    assert np.allclose(fx, expect, rtol=1e-9, atol=1e-9)
    # the first step at the limit: the force stopped growing exactly there
    assert fx[n_stick - 1] > -2 * lim * (1 + 1e-12) and fx[n_stick + 5] == pytest.approx(-2 * lim, rel=1e-12)
    # reverse: unloads by 2 kt v dt per step, reaches +2 lim after 2 lim / per_step steps
    back = []
    for k in range(2 * n_stick + 100):
        sc.velocity = [[-v, 0.0]]
        x -= v * dt
        sc.positions = [[x, 0.01 + 1e-3 - delta]]
        back.append(sc.compute_forces().force[0, 0])
    back = np.array(back)
    m = np.arange(1, back.size + 1)
    expect = 2 * np.clip(-lim + m * per_step, -lim, lim)
    assert np.allclose(back, expect, rtol=1e-8, atol=1e-6)


def test_history_forgotten_when_contact_opens():
    delta, v, dt = 2e-5, 0.05, 1e-5
    sc = square_on_floor(delta, dt=dt)
    sc.velocity = [[v, 0.0]]
    for _ in range(10):
        sc.compute_forces()
    assert set(sc.history) == {(1, -3, 0), (1, -3, 1)}
    assert list(sc.history.values()) == pytest.approx([-10 * v * dt] * 2, rel=1e-12)
    sc.positions = [[0.1, 0.011 + 1e-6]]  # lifted: no contact
    assert sc.compute_forces().contacts.size == 0 and sc.history == {}
    sc.positions = [[0.1, 0.011 - delta]]
    sc.compute_forces()
    assert list(sc.history.values()) == pytest.approx([-v * dt] * 2, rel=1e-12)


def test_history_settable_and_frictionless_keeps_none():
    sc = square_on_floor(2e-5)
    sc.compute_forces()
    sc.history = {(1, -3, 0): 1e-4, (1, -3, 1): -1.0}
    res = sc.compute_forces(update_history=False)
    lim = MU * KN * 2e-5
    assert sc.history[(1, -3, 0)] == pytest.approx(1e-4)
    assert sc.history[(1, -3, 1)] == pytest.approx(-lim / KT)  # clamped to the limit
    assert res.force[0, 0] == pytest.approx(KT * 1e-4 - lim, rel=1e-12)
    sc0 = square_on_floor(2e-5, mu=0.0)
    sc0.velocity = [[1.0, 0.0]]
    r0 = sc0.compute_forces()
    assert sc0.history == {} and r0.force[0, 0] == 0.0


def test_setup_does_not_advance_history():
    sc = square_on_floor(2e-5)
    sc.velocity = [[0.05, 0.0]]
    sc.compute_forces()
    h1 = sc.history
    sc.setup()
    assert sc.history == h1
    sc.run(0)
    assert sc.history == h1


def test_particle_between_floor_and_bar_reaches_equilibrium():
    """Damped run of a disk squeezed by the bar: at the quasi-static state the floor's
    reaction equals the bar force (to e_f), and so does the particles' reaction on the bar."""
    R, Fb = 0.02, -2e5
    sc = Scene([disk(R)], [0], [[0.1, R]], 0.0, walls={"ylo": 0.0},
               bar=dict(y=2 * R, mass=5.0, force=Fb, damping=2 * math.sqrt(KN / 2 * 5.0)),
               damp_local=0.7, damp_normal=0.3)
    res = run_to_quasistatic(sc, max_steps=20000, check_every=500)
    assert res.reached
    e_f = res.tolerances[0]
    assert e_f == pytest.approx(1e-6 * R * KN)
    c = sc.contact_table()
    floor = c[c["partner"] == -3]["fy"].sum()
    assert abs(floor + Fb) <= e_f
    assert abs(sc.result().bar_reaction + Fb) <= e_f
    # and the overlaps are the static ones
    d = -Fb / KN
    assert sc.positions[0, 1] == pytest.approx(R - d, abs=1e-9)
    assert sc.bar_y == pytest.approx(2 * R - 2 * d, abs=1e-9)


def test_quasistatic_defaults_and_energy_parts():
    sc = Scene([disk(0.02), square(0.01, 1e-3)], [0, 1], [[0, 0], [1, 1]], 0.0,
               velocity=[[1e-3, 0], [0, 0]])
    e_f, e_tau, e_v, e_w = sc.default_tolerances()
    assert e_f == pytest.approx(1e-6 * 1e-3 * KN) and e_tau == pytest.approx((1e-6) ** 2 * KT)
    flag, mf, mt, mv, mw = sc.quasistatic()
    assert not flag and mv == pytest.approx(1e-3) and mf == 0.0
    assert sc.quasistatic(e_v=2e-3)[0]
    e = sc.energy(parts=True)
    assert e["kinetic_translation"] == pytest.approx(0.5 * sc.mass[0] * 1e-6)
    assert e["total"] == pytest.approx(e["kinetic_translation"])


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_displacement_check_warns_once_then_stops(backend):
    """contact-model.md 6: after the drift, s = (|v| + |omega| r) dt; 2 s > a_min/2 warns once per
    run, 2 s > w_min/2 is an error naming the particle, its speed, dt and the dt to use."""
    import warnings

    from pybsem.dem import ContactError
    from pybsem.dem.scene import shape_width

    R, dt = 0.02, 1e-5        # a disk: a = R, w = 2R
    assert shape_width(disk(R)) == 2 * R
    assert shape_width(square(0.01, 1e-3)) == pytest.approx(0.022, rel=1e-14)
    # 2 v dt = 0.012 > a/2 = 0.01: one warning for the whole run
    sc = Scene([disk(R)], [0], [[0.0, 0.0]], 0.0, velocity=[[600.0, 0.0]], dt=dt,
               backend=backend, ids=[4])
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        sc.run(5)
    msgs = [str(x.message) for x in w]
    assert len(msgs) == 1, msgs
    assert msgs[0].startswith("particle 4 moves 0.006 m in one step at step 1 (|v| = 600 m/s")
    assert "reduce the timestep below 8.33333e-06 s (warned once per run)" in msgs[0]
    assert sc.step_count == 5 and sc.w_min == 2 * R
    # below the warning threshold: silent
    sc = Scene([disk(R)], [0], [[0.0, 0.0]], 0.0, velocity=[[0.0, 499.0]], dt=dt, backend=backend)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sc.run(3)
    # 2 v dt = 0.022 > w/2 = 0.02: stopped at the first step, after the drift
    sc = Scene([disk(R)], [0], [[0.0, 0.0]], 0.0, velocity=[[0.0, -1100.0]], dt=dt,
               backend=backend, ids=[4])
    with pytest.raises(ContactError, match=r"particle 4 moves 0.011 m in one step at step 1 "
                       r"\(\|v\| = 1100 m/s, \|omega\| = 0 rad/s, bounding radius 0.02 m, "
                       r"dt = 1e-05 s\): two such particles close by 2 s = 0.022 m > w_min/2 = "
                       r"0.02 m per step and can pass through each other") as e:
        sc.run(5)
    assert e.value.code == 5 and "reduce the timestep below 9.09091e-06 s" in str(e.value)
    assert sc.step_count == 0
    # rotation counts with the bounding radius: a square (w = 0.022, r = 0.01 sqrt 2 + a)
    sq = square(0.01, 1e-3)
    w_om = 0.3 * 0.022 / (sq.bounding_radius * dt)   # 2 s = 0.6 w > w/2
    sc = Scene([sq], [0], [[0.0, 0.0]], 0.0, omega=[w_om], dt=dt, backend=backend)
    with pytest.raises(ContactError, match="can pass through each other"):
        sc.run(2)
    # a NaN velocity is an error, not a silent NaN run
    sc = Scene([disk(R)], [0], [[0.0, 0.0]], 0.0, velocity=[[float("nan"), 0.0]], dt=dt,
               backend=backend)
    with pytest.raises(ContactError, match="moves inf m in one step"):
        sc.run(1)
