"""The medium fit recovers known water from synthetic (pixel, distance) pairs, respects its
bounds, and its restoration inverts the formation model."""

from __future__ import annotations

import numpy as np
import pytest

from hybrid_vio.errors import InputError
from hybrid_vio.medium.fit import fit_pixels
from hybrid_vio.medium.model import ChannelFit, predict, restore


def _pairs(model, p, n=20000, seed=0, noise=0.002):
    rng = np.random.default_rng(seed)
    d = rng.uniform(0.5, 8.0, n)
    return predict(model, p, d) + rng.normal(0, noise, n), d


@pytest.mark.parametrize("model,p", [("m7", [0.6, 0.35, 0.25]), ("lamps", [0.3, 0.8, 0.05, 0.4])])
def test_fit_recovers_parameters(model, p):
    y, d = _pairs(model, p)
    f = fit_pixels(model, y, d)
    got = list(f.params.values())
    assert np.allclose(got, p, rtol=0.03), (got, p)
    assert all(s > 0 for s in f.sigma.values())
    assert f.rms == pytest.approx(0.002, rel=0.1)


def test_bounds_hold_on_data_that_pull_outside():
    d = np.linspace(0.5, 5, 4000)
    y = 1.6 - 0.1 * d  # a veil above 1 would fit best: B must stay at its bound
    f = fit_pixels("m7", y, d)
    assert 0.0 <= f.params["B"] <= 1.0 and f.params["beta_per_m"] > 0


def test_restore_inverts_formation():
    rng = np.random.default_rng(1)
    d = rng.uniform(0.5, 4, (20, 30))
    J = rng.uniform(0, 1, (20, 30, 3))
    fits = [ChannelFit("m7", {"J": 0.0, "beta_per_m": b, "B": B}, {}, 0.0, 1) for b, B in [(0.8, 0.05), (0.2, 0.4), (0.3, 0.2)]]
    img = np.stack([predict("m7", [J[..., c], f.beta_per_m, f.B], d) for c, f in enumerate(fits)], -1)
    assert np.allclose(restore(img, d, fits), J, atol=1e-9)


def test_too_narrow_distances_rejected():
    with pytest.raises(InputError, match="distances span"):
        fit_pixels("m7", np.full(1000, 0.3), np.full(1000, 2.0))
