"""pybsem.frames: rotation, local/global transforms, stress rotation, principal stresses."""

import math

import numpy as np
import pytest

from pybsem import frames


def test_rotation_and_round_trip():
    rng = np.random.default_rng(0)
    s = np.array([0.3, -0.1])
    th = 0.7
    R = frames.rotation(th)
    assert np.allclose(R @ R.T, np.eye(2), rtol=0, atol=1e-15)
    assert np.allclose(R @ [1.0, 0.0], [math.cos(th), math.sin(th)])
    xl = rng.normal(size=(5, 2))
    fl = rng.normal(size=(5, 2))
    X = s + xl @ R.T
    F = fl @ R.T
    a, b = frames.to_local(X, F, s, th)
    assert np.allclose(a, xl, rtol=0, atol=1e-15) and np.allclose(b, fl, rtol=0, atol=1e-15)
    assert np.allclose(frames.to_global(a, s, th), X, rtol=0, atol=1e-15)


def test_to_local_per_row_equals_one_particle_at_a_time_bitwise():
    rng = np.random.default_rng(1)
    X, F = rng.normal(size=(7, 2)), rng.normal(size=(7, 2))
    pos, th = rng.normal(size=(7, 2)), rng.uniform(-4, 4, size=7)
    a, b = frames.to_local(X, F, pos, th)
    for i in range(7):
        ai, bi = frames.to_local(X[i:i + 1], F[i:i + 1], pos[i], float(th[i]))
        assert np.array_equal(a[i:i + 1], ai) and np.array_equal(b[i:i + 1], bi)


def test_rotate_stress_is_R_sigma_Rt():
    rng = np.random.default_rng(2)
    s = rng.normal(size=(4, 3))
    th = -1.1
    R = frames.rotation(th)
    g = frames.rotate_stress(s, th)
    for i in range(4):
        S = np.array([[s[i, 0], s[i, 2]], [s[i, 2], s[i, 1]]])
        G = R @ S @ R.T
        assert np.allclose(g[i], [G[0, 0], G[1, 1], G[0, 1]], rtol=0, atol=1e-14)


def test_principal_stresses_against_eigh():
    rng = np.random.default_rng(3)
    s = rng.normal(size=(6, 3))
    p = frames.principal_stresses(s)
    assert p.shape == (6, 3)
    for i in range(6):
        S = np.array([[s[i, 0], s[i, 2]], [s[i, 2], s[i, 1]]])
        w, v = np.linalg.eigh(S)
        assert np.allclose(p[i, :2], w[::-1], rtol=0, atol=1e-14)
        d = np.array([math.cos(p[i, 2]), math.sin(p[i, 2])])
        assert abs(abs(d @ v[:, 1]) - 1.0) < 1e-12
        assert -0.5 * math.pi < p[i, 2] <= 0.5 * math.pi


def test_rotate_stress_and_to_global_per_row_equal_per_call_bitwise():
    """One theta (and centroid) per row, or per particle of a (k, m, .) batch, gives
    exactly the bits of one call per particle; into a float32 ``out`` the values are
    rounded once (the float64 result rounded)."""
    rng = np.random.default_rng(4)
    k, m = 5, 9
    sig = rng.normal(size=(k, m, 3)) * 1e6
    pts = rng.normal(size=(k, m, 2)) * 1e-3
    pos = rng.normal(size=(k, 2))
    th = rng.uniform(-7, 7, size=k)
    want_s = np.stack([frames.rotate_stress(sig[j], float(th[j])) for j in range(k)])
    want_p = np.stack([frames.to_global(pts[j], pos[j], float(th[j])) for j in range(k)])
    # a batch, one angle per particle
    got_s = frames.rotate_stress(sig, th[:, None])
    got_p = frames.to_global(pts, pos[:, None, :], th[:, None])
    assert np.array_equal(got_s, want_s) and np.array_equal(got_p, want_p)
    # flat rows, one angle (and centroid) per row
    rows_th = np.repeat(th, m)
    got_s = frames.rotate_stress(sig.reshape(-1, 3), rows_th)
    got_p = frames.to_global(pts.reshape(-1, 2), np.repeat(pos, m, axis=0), rows_th)
    assert np.array_equal(got_s, want_s.reshape(-1, 3))
    assert np.array_equal(got_p, want_p.reshape(-1, 2))
    # shared local points, one pose per particle; the inverse rotation with -theta
    got_p = frames.to_global(pts[0], pos[:, None, :], th[:, None])
    assert np.array_equal(got_p[2], frames.to_global(pts[0], pos[2], float(th[2])))
    back = frames.rotate_stress(want_s, -th[:, None])
    assert np.allclose(back, sig, rtol=0, atol=1e-8)
    # rounded once into float32
    o32 = np.empty((k, m, 3), np.float32)
    assert frames.rotate_stress(sig, th[:, None], out=o32) is o32
    assert np.array_equal(o32, want_s.astype(np.float32))
    o32 = np.empty((k, m, 2), np.float32)
    frames.to_global(pts, pos[:, None, :], th[:, None], out=o32)
    assert np.array_equal(o32, want_p.astype(np.float32))
    # a scalar theta keeps the one-particle result; a wrong out is refused
    assert np.array_equal(frames.rotate_stress(sig[1], th[1]), want_s[1])
    with pytest.raises(ValueError, match="shape"):
        frames.rotate_stress(sig, th[:, None], out=np.empty((k, m, 2)))
