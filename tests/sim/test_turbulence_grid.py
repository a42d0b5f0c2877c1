"""sim.turbulence.noise_dt: the Dryden filters advance on their own grid, so the turbulence
realisation (the weather a record flies through) does not change with the integrator step."""

import numpy as np
import pytest

from hexfdi.config import ConfigError, compose, config_hash
from hexfdi.sim.simulate import simulate

SHORT = ["sim.duration=4", "sim/turbulence=severe"]
AT_2MS = ["sim.integrator.dt=0.002", "sim.controller.rate=500"]


def _wind(extra):
    rec = simulate(compose(SHORT + extra), "noise-grid")
    return rec[["wind_u", "wind_v", "wind_w"]].to_numpy()


@pytest.fixture(scope="module")
def wind_2ms():
    return _wind(AT_2MS + ["sim.turbulence.noise_dt=0.002"])


def test_the_realisation_is_the_same_at_a_coarser_integrator_step(wind_2ms):
    coarse = _wind(["sim.integrator.dt=0.004", "sim.controller.rate=250",
                    "sim.turbulence.noise_dt=0.002"])
    # same draws on the same 2 ms grid: only the airspeed held over 4 ms instead of 2 and the
    # 10 Hz block means over 25 steps instead of 50 differ (measured: 2.8 % of the smallest σ)
    scale = wind_2ms.std(axis=0)
    assert np.abs(coarse - wind_2ms).max(axis=0).max() < 0.05 * scale.min()
    assert min(np.corrcoef(coarse[:, a], wind_2ms[:, a])[0, 1] for a in range(3)) > 0.999


def test_one_draw_per_integrator_step_is_another_realisation(wind_2ms):
    # noise_dt = None (the records before the field): the draws follow the integrator grid
    own = _wind(["sim.integrator.dt=0.004", "sim.controller.rate=250",
                 "sim.turbulence.noise_dt=null"])
    r = [np.corrcoef(own[:, a], wind_2ms[:, a])[0, 1] for a in range(3)]
    assert max(r) < 0.9


def test_noise_dt_at_the_integrator_step_is_the_record_before_the_field():
    same = simulate(compose(SHORT + AT_2MS + ["sim.turbulence.noise_dt=0.002"]), "x")
    before = simulate(compose(SHORT + AT_2MS + ["sim.turbulence.noise_dt=null"]), "x")
    assert same.equals(before)


def test_noise_dt_at_the_integrator_step_keeps_the_config_hash():
    h = {v: config_hash(compose(AT_2MS + [f"sim.turbulence.noise_dt={v}"]), "sim")
         for v in ("null", "0.002", "0.001")}
    assert h["null"] == h["0.002"] != h["0.001"]
    coarse = ["sim.integrator.dt=0.004", "sim.controller.rate=250"]
    h4 = {v: config_hash(compose(coarse + [f"sim.turbulence.noise_dt={v}"]), "sim")
          for v in ("null", "0.004", "0.002")}
    assert h4["null"] == h4["0.004"] != h4["0.002"]


def test_the_realisation_is_the_same_at_a_finer_integrator_step(wind_2ms):
    fine = _wind(["sim.integrator.dt=0.001", "sim.controller.rate=500",
                  "sim.turbulence.noise_dt=0.002"])  # the turbulence held over 2 steps
    assert np.abs(fine - wind_2ms).max() < 0.05 * wind_2ms.std(axis=0).min()


@pytest.mark.parametrize("value, why", [
    ("0.003", r"sim\.turbulence\.noise_dt = 0\.003 and sim\.integrator\.dt = 0\.002 s: one "
              "must be a whole multiple"),
    ("0.0015", r"sim\.turbulence\.noise_dt = 0\.0015 and"),
    ("0", r"sim\.turbulence\.noise_dt = 0"),
])
def test_a_noise_step_that_is_no_multiple_or_fraction_of_the_integrator_step_is_refused(
        value, why):
    with pytest.raises(ConfigError, match=why):
        compose(AT_2MS + [f"sim.turbulence.noise_dt={value}"])
