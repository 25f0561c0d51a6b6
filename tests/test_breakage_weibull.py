"""Weibull strength with 2D area scaling (docs/breakage.md 1): sampling, the fit of m, the
size effect, bad input."""

import math

import numpy as np
import pytest

from pybsem.breakage.weibull import Deterministic, Weibull, fit_modulus


@pytest.mark.parametrize("method", ["mle", "regression"])
@pytest.mark.parametrize("m", [2.0, 3.0, 8.0])
def test_fit_recovers_m_from_2000_samples(m, method):
    w = Weibull(m, 30e6, 0.04)
    area = 2.0 * w.area0
    s = w.sample(np.full(2000, area), np.random.default_rng(11))
    m_fit, sig_e = fit_modulus(s, method)
    assert abs(m_fit / m - 1.0) < 0.10
    # characteristic strength at this area: sigma0 (A0/A)^(1/m)
    assert sig_e == pytest.approx(30e6 * 0.5 ** (1.0 / m), rel=0.05)


def test_sampled_survival_matches_the_formula():
    w = Weibull(3.0, 30e6, 0.04)
    s = w.sample(np.full(20000, w.area0), np.random.default_rng(5))
    for sig in (10e6, 25e6, 30e6, 45e6):
        assert np.mean(s > sig) == pytest.approx(float(w.survival(sig, w.area0)), abs=0.01)
    assert float(w.survival(30e6, w.area0)) == pytest.approx(math.exp(-1.0), rel=1e-14)


def test_size_effect_sigma37_scales_as_d_to_minus_2_over_m():
    m = 3.0
    w = Weibull(m, 30e6, 0.04)
    rng = np.random.default_rng(2)
    ds = np.array([0.02, 0.04, 0.08])
    s37 = []
    for d in ds:
        s = w.sample(np.full(4000, math.pi * d * d / 4), rng)
        s37.append(np.quantile(s, 1.0 - math.exp(-1.0)))     # P_s = 1/e
    slope = np.polyfit(np.log(ds), np.log(s37), 1)[0]
    assert slope == pytest.approx(-2.0 / m, rel=0.10)
    assert s37[1] == pytest.approx(30e6, rel=0.05)           # d = d0
    assert np.allclose(w.sigma_37(ds), 30e6 * (0.04 / ds) ** (2 / m), rtol=1e-14)


def test_deterministic_strength():
    d = Deterministic(5e6)
    assert np.all(d.sample(np.array([1e-4, 1e-3])) == 5e6)
    assert list(d.survival([4e6, 5e6], 1e-3)) == [1.0, 0.0]


@pytest.mark.parametrize("args, match", [
    ((0.0, 30e6, 0.04), "Weibull modulus m"),
    ((-1.0, 30e6, 0.04), "Weibull modulus m"),
    ((3.0, 0.0, 0.04), "sigma0"),
    ((3.0, 30e6, -0.04), "reference diameter d0"),
    ((float("nan"), 30e6, 0.04), "Weibull modulus m"),
])
def test_bad_weibull_parameters(args, match):
    with pytest.raises(ValueError, match=match):
        Weibull(*args)


def test_bad_strength_area_and_fit_input():
    for bad in (0.0, -5e6, float("inf")):
        with pytest.raises(ValueError, match="strength must be a finite number > 0"):
            Deterministic(bad)
    w = Weibull(3.0, 30e6, 0.04)
    with pytest.raises(ValueError, match="particle area"):
        w.sample(np.array([1e-3, 0.0]), np.random.default_rng(0))
    with pytest.raises(ValueError, match="unknown fit method 'lsq'"):
        fit_modulus([1.0, 2.0, 3.0], "lsq")
    with pytest.raises(ValueError, match="at least 3"):
        fit_modulus([1.0, 2.0])
    with pytest.raises(ValueError, match="all strengths are equal"):
        fit_modulus([2.0, 2.0, 2.0])
