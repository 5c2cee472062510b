"""``scripts/ars_smoothing_bias.py``: the smoothed cost's minimiser, against closed forms and quadrature."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, optimize

from conftest import load_script


@pytest.fixture(scope="module")
def asb():  # type: ignore[no-untyped-def]
    return load_script("ars_smoothing_bias")


def test_antithetic_smoothing_keeps_a_quadratics_minimiser(asb) -> None:  # type: ignore[no-untyped-def]
    """E over ±δ of a quadratic is the quadratic plus a constant, so the minimiser does not move (exactly)."""
    A = np.array([[50.0, 10.0, 0.0], [10.0, 8.0, 1.0], [0.0, 1.0, 2.0]])
    x_opt = np.array([0.1, -0.2, 0.05])

    def f(x: np.ndarray) -> float:
        return float(0.5 * (x - x_opt) @ A @ (x - x_opt))

    deltas = asb.antithetic_directions(3, 50, seed=1)
    assert deltas.shape == (100, 3) and np.allclose(deltas[:50], -deltas[50:])
    theta = asb.smoothed_minimiser(f, x_opt + 0.01, deltas, 0.3, cap=np.inf)
    np.testing.assert_allclose(theta, x_opt, atol=1e-4)


def test_a_cliff_pushes_the_smoothed_minimiser_away_as_quadrature_says(asb) -> None:  # type: ignore[no-untyped-def]
    """f(x) = x² below a cliff at 0.1, a plateau of 1 beyond: the noise moves the minimiser to the left."""
    cliff, cap, noise = 0.1, 1.0, 0.05

    def f(x: np.ndarray) -> float:
        return float(x[0] ** 2) if x[0] < cliff else 10.0  # above the cap: min(., cap) gives the plateau

    def by_quadrature(x: float) -> float:
        def integrand(d: float) -> float:
            return min(f(np.array([x + noise * d])), cap) * np.exp(-0.5 * d * d) / np.sqrt(2 * np.pi)

        return integrate.quad(integrand, -10, (cliff - x) / noise, limit=200)[0] + cap * (
            0.5 * (1 - math.erf((cliff - x) / noise / np.sqrt(2))))

    reference = optimize.minimize_scalar(by_quadrature, bounds=(-0.2, 0.1), method="bounded",
                                         options={"xatol": 1e-6}).x
    assert reference < -0.005  # the cliff matters at this noise
    deltas = asb.antithetic_directions(1, 20000, seed=2)
    theta = asb.smoothed_minimiser(f, np.array([0.0]), deltas, noise, cap)
    # f_nu is flat near its minimum (20,000 pairs leave ~2e-3 of Monte Carlo error in the argmin): compare values
    assert theta[0] == pytest.approx(reference, abs=5e-3)
    assert by_quadrature(theta[0]) - by_quadrature(reference) < 2e-5
    # with a tenth of the noise the cliff is 20 standard deviations away: no shift
    assert abs(asb.smoothed_minimiser(f, np.array([0.0]), deltas, noise / 10, cap)[0]) < 1e-4


def test_linear_pendulum_with_tiny_noise_stays_at_its_optimum(asb, tmp_path) -> None:  # type: ignore[no-untyped-def]
    import json

    out = tmp_path / "asb"
    assert asb.main(["--tasks", "LinearPendulum-v0", "--noise", "0.005", "--pairs", "20", "--out", str(out)]) == 0
    assert out.with_suffix(".md").read_text().count("LinearPendulum-v0") == 1 and out.with_suffix(".png").stat().st_size
    (row,) = json.loads(out.with_suffix(".json").read_text())["tasks"]
    assert row["plateau_gap"] > 1.0  # the zero policy leaves the region: a plateau far above J*
    (r,) = row["rows"]
    assert r["perturbations_at_plateau_from_optimum"] == 0.0
    assert 0.0 <= r["gap_at_smoothed_minimiser"] < 0.005
    for bad in (["--noise", "0"], ["--pairs", "3"], ["--tasks", "LinearTracking-v0"]):
        with pytest.raises(SystemExit):
            asb.main([*bad, "--out", str(out)])
