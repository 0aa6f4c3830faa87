"""The Monte Carlo draws against SciPy's distributions (Kolmogorov-Smirnov) and the soil field's
moments and correlation against the exponential model it claims; the tolerances are a few
standard errors of the estimates, from the sample sizes."""

from __future__ import annotations

import numpy as np
import pytest
from excavator import _core, config
from scipy import stats

N = 1500
#: Reject only below this p-value: a correct sampler fails one test in 10^4.
P_MIN = 1e-4


@pytest.fixture(scope="module")
def draws():
    cfg = config.load("realistic")
    return cfg, [_core.uncertainty_draw(cfg._rust, 11, i) for i in range(N)]


def column(draws, key):
    return np.array([d["values"][key] for d in draws])


def test_k_c_is_log_normal_about_its_nominal(draws):
    cfg, ds = draws
    k0, cov = cfg["soil"]["paper"]["k_c"], cfg["uncertainty"]["soil"]["k_c_cov"]
    s = np.sqrt(np.log1p(cov**2))
    dist = stats.lognorm(s, scale=k0 * np.exp(-0.5 * s**2))
    assert stats.kstest(column(ds, "soil.paper.k_c"), dist.cdf).pvalue > P_MIN
    assert dist.mean() == pytest.approx(k0, rel=1e-12)


@pytest.mark.parametrize(
    ("key", "spread"),
    [
        ("soil.paper.psi", ("soil", "psi")),
        ("payload", ("machine", "payload")),
        ("hydraulics.bulk_modulus", ("machine", "bulk_modulus")),
    ],
)
def test_ranges_are_uniform(draws, key, spread):
    cfg, ds = draws
    lo, hi = cfg["uncertainty"][spread[0]][spread[1]]
    assert stats.kstest(column(ds, key), stats.uniform(lo, hi - lo).cdf).pvalue > P_MIN


def test_relative_spreads_are_uniform_about_the_nominal(draws):
    cfg, ds = draws
    m0 = cfg["links"]["stick"]["mass"]
    h = cfg["uncertainty"]["machine"]["link_mass"]
    x = column(ds, "links.stick.mass")
    assert stats.kstest(x, stats.uniform(m0 * (1 - h), 2 * h * m0).cdf).pvalue > P_MIN
    f0 = cfg["hydraulics"]["valve"]["valve_flow_nominal"][1]
    g = cfg["uncertainty"]["machine"]["flow_gain"]
    y = column(ds, "hydraulics.valve.valve_flow_nominal[1]")
    assert stats.kstest(y, stats.uniform(f0 * (1 - g), 2 * g * f0).cdf).pvalue > P_MIN


def test_fee_soils_are_equally_likely(draws):
    cfg, ds = draws
    names = cfg["uncertainty"]["soil"]["fee_presets"]
    counts = [sum(d["values"]["soil.fee.preset"] == n for d in ds) for n in names]
    assert stats.chisquare(counts).pvalue > P_MIN


def test_field_has_its_moments_and_exponential_correlation():
    length, cov = 0.05, 0.3
    cfg = config.load("paper").replace(
        {"uncertainty": {"soil": {"field_cov": cov, "correlation_length": length}}}
    )
    res = cfg["soil"]["terrain"]["resolution"]
    lag = round(length / res)
    s2 = np.log1p(cov**2)
    logs = np.array(
        [np.log(_core.uncertainty_draw(cfg._rust, 5, i)["strength"]) for i in range(40)]
    )
    g = logs + 0.5 * s2  # standard-normal field times sqrt(s2)
    # About 40 x 1601 / (2 lag) independent pieces: the standard error of the mean and variance.
    pieces = logs.size / (2 * lag)
    assert abs(g.mean()) < 4 * np.sqrt(s2 / pieces)
    assert g.var() == pytest.approx(s2, abs=4 * s2 * np.sqrt(2 / pieces))
    rho = np.mean(g[:, lag:] * g[:, :-lag]) / g.var()
    assert rho == pytest.approx(np.exp(-lag * res / length), abs=4 / np.sqrt(pieces))


def test_stones_on_the_path_are_poisson():
    rate, length = 1.5, 0.1
    cfg = config.load("paper").replace(
        {
            "uncertainty": {
                "soil": {
                    "stones_per_metre": rate,
                    "stone_length": [length, length + 1e-9],
                    "stone_factor": [3.0, 3.0 + 1e-9],
                }
            }
        }
    )
    lv = cfg["levelling"]
    # A stone reaches the path if its centre is within half its length of it.
    mean = rate * (abs(lv["x_start"] - lv["x_end"]) + length)
    counts = np.array(
        [_core.uncertainty_draw(cfg._rust, 2, i)["values"]["soil.stones"] for i in range(600)]
    )
    assert counts.mean() == pytest.approx(mean, abs=4 * np.sqrt(mean / counts.size))
    assert counts.var() == pytest.approx(mean, rel=0.25)
