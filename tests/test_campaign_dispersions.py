"""Dispersion files: strict checks with one-line errors, draws that depend on (seed, k) alone."""

from __future__ import annotations

import numpy as np
import pytest
from flightsim.campaign import dispersions as dp

NAME = "x15-lateral-decoupling"  # the scenario of the case and prep fixtures (conftest.py)


HEAD = 'format = "flightsim-dispersions-1"\nscenario = "x15-lateral-decoupling"\n'


def _file(tmp_path, body, head=HEAD):
    p = tmp_path / "d.toml"
    p.write_text(head + body)
    return p


def test_default_files_load(case):
    from pathlib import Path

    for p in Path(case.default_dispersions).parent.glob("x15_lateral_decoupling*.dispersions.toml"):
        d = dp.load(p, case)
        assert d.items and all(i.source for i in d.items)
    d = dp.load(case.default_dispersions, case)
    assert "computation.delay" in d.columns


@pytest.mark.parametrize("body, key, why", [
    ('[[dispersion]]\ntarget = "aero.Cl.gamma"\ndistribution = "normal"\nstd = 0.1\nassumed = "x"\n',
     "dispersion[0] (aero.Cl.gamma).target", "no aero term"),
    ('[[dispersion]]\ntarget = "aero.Cl.beta"\ndistribution = "normal"\nmode = "relative"\nstd = 0.1\n',
     "dispersion[0] (aero.Cl.beta)", "source"),
    ('[[dispersion]]\ntarget = "computation.delay"\ndistribution = "uniform"\nlow = 0\nhigh = 1\n'
     'unit = "deg"\nassumed = "x"\n', "dispersion[0] (computation.delay).unit", "does not measure"),
    ('[[dispersion]]\ntarget = "mass.mass"\ndistribution = "gamma"\nassumed = "x"\n',
     "dispersion[0] (mass.mass).distribution", "expected one of"),
    ('[[dispersion]]\ntarget = "mass.mass"\ndistribution = "uniform"\nlow = 1\nhigh = 0\nmode = "relative"\n'
     'assumed = "x"\n', "dispersion[0] (mass.mass)", "'low' must be below"),
    ('[[dispersion]]\ntarget = "mass.mass"\ndistribution = "normal"\nstd = 0.1\nmode = "relative"\n'
     'sdt = 1\nassumed = "x"\n', "dispersion[0] (mass.mass).sdt", "unknown key"),
    ('[[dispersion]]\ntarget = "sensor.alpha.bias"\ndistribution = "normal"\nstd = 0.1\nunit = "deg"\n'
     'assumed = "x"\n', "dispersion[0] (sensor.alpha.bias).target", "measures no"),
    ('[[dispersion]]\ntarget = "turbulence.sigma"\ndistribution = "uniform"\nlow = 0\nhigh = 3\n'
     'unit = "ft/s"\nassumed = "x"\n', "dispersion[0] (turbulence.sigma).target", "[turbulence]"),
])
def test_bad_files_name_the_file_and_key(tmp_path, case, body, key, why):
    p = _file(tmp_path, body)
    with pytest.raises(dp.DispersionError) as exc:
        dp.load(p, case)
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith(f"{p}: {key}") and why in msg, msg


def test_wrong_scenario_and_format(tmp_path, case):
    with pytest.raises(dp.DispersionError, match="scenario: the file is for 'harv'"):
        dp.load(_file(tmp_path, "", 'format = "flightsim-dispersions-1"\nscenario = "harv"\n'), case)
    with pytest.raises(dp.DispersionError, match="format: expected"):
        dp.load(_file(tmp_path, "", 'scenario = "x15-lateral-decoupling"\n'), case)


def test_draws_depend_on_seed_and_sample_alone(case):
    d = dp.load(case.default_dispersions, case)
    a = [d.sample(11, k) for k in range(20)]
    b = [d.sample(11, k) for k in reversed(range(20))][::-1]
    assert a == b
    assert d.sample(11, 3) != d.sample(12, 3)


def test_distributions(tmp_path, case):
    body = ('[[dispersion]]\ntarget = "mass.mass"\ndistribution = "truncnormal"\nmode = "relative"\n'
            'mean = 0.0\nstd = 0.1\nlow = -0.05\nhigh = 0.2\nassumed = "x"\n'
            '[[dispersion]]\ntarget = "initial.beta"\ndistribution = "uniform"\nlow = -1\nhigh = 1\n'
            'unit = "deg"\nassumed = "x"\n'
            '[[dispersion]]\ntarget = "mass.Ixx"\ndistribution = "normal"\nmode = "relative"\nstd = 0.1\n'
            'assumed = "x"\n')
    d = dp.load(_file(tmp_path, body), case)
    x = np.array([list(d.sample(1, k).values()) for k in range(3000)])
    assert x[:, 0].min() >= -0.05 and x[:, 0].max() <= 0.2
    import scipy.stats

    assert scipy.stats.kstest(x[:, 0], scipy.stats.truncnorm(-0.5, 2.0, scale=0.1).cdf).pvalue > 1e-3
    assert np.abs(x[:, 1]).max() <= np.radians(1.0)
    assert scipy.stats.kstest(x[:, 2], scipy.stats.norm(scale=0.1).cdf).pvalue > 1e-3


def test_sensor_draw_gives_the_lag_gains_the_delay_and_the_errors(tmp_path, case):
    """The sensor values both flyers (the kernel and a stock JSBSim plant) take from one draw:
    a lag tau sampled every T is the gain 1 - exp(-T / tau) (none: 1), a delay in ms is frames
    of the control period and is held to the longest one given, a bias and a noise level (its
    magnitude) go to their measurement."""
    meas = list(case.autopilot.measurements)
    body = ('[[dispersion]]\ntarget = "sensor.beta.lag"\ndistribution = "constant"\nvalue = 0.02\n'
            'unit = "s"\nassumed = "x"\n'
            '[[dispersion]]\ntarget = "sensor.delay"\ndistribution = "constant"\nvalue = 7.5\n'
            'unit = "ms"\nassumed = "x"\n'
            '[[dispersion]]\ntarget = "sensor.p.bias"\ndistribution = "constant"\nvalue = 0.5\n'
            'unit = "deg/s"\nassumed = "x"\n'
            '[[dispersion]]\ntarget = "sensor.r.noise_std"\ndistribution = "constant"\nvalue = -0.2\n'
            'unit = "deg/s"\nassumed = "x"\n')
    d = dp.load(_file(tmp_path, body), case)
    s = dp.sensor_draw(d, d.sample(0, 0), meas, 0.005, 0.005, 30.0)
    lagged = meas.index("beta")
    assert s.lag_a[lagged] == pytest.approx(1.0 - np.exp(-0.005 / 0.02), rel=1e-15)
    assert all(s.lag_a[j] == 1.0 for j in range(len(meas)) if j != lagged)
    assert s.delay_frames == pytest.approx(1.5, rel=1e-15)
    assert s.bias[meas.index("p")] == pytest.approx(np.radians(0.5), rel=1e-15)
    assert np.count_nonzero(s.bias) == 1
    assert s.noise_std[meas.index("r")] == pytest.approx(np.radians(0.2), rel=1e-15)
    assert dp.sensor_draw(d, d.sample(0, 0), meas, 0.005, 0.005, 0.004).delay_frames == pytest.approx(0.8)
