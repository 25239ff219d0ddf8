"""Shared test helpers: a perfect kinematic plant for the law tests.

(α, ϕ) integrate (α̇, ϕ̇) exactly; test modules use it through the ``plant`` fixture
(under importlib mode they cannot import each other).
"""
import sys

# pytest's importlib mode names this file robur_control.test.conftest and imports the
# ament package folder robur_control/ as a namespace package of that name on the way,
# which would shadow the real package.
if getattr(sys.modules.get('robur_control'), '__file__', None) is None:
    sys.modules.pop('robur_control', None)

import math  # noqa: E402
from types import SimpleNamespace  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from robur_control.law import LawConfig, MechanismLaw  # noqa: E402
from robur_control.window import sample, stroke_phase  # noqa: E402

TICK = 1e-3


def run(geometry, waveform, seconds, config=LawConfig(), start=None):
    """Track the dihedral θ* of ``waveform`` for ``seconds``; returns a dict of arrays.

    The plant starts at ``start`` = (α, ϕ) or at α = π (θ ≈ 0, rising), ϕ = ϕd, and
    its measured θ is θ(α, ϕ) of the commanded configuration after each tick.
    """
    n = int(round(seconds / TICK))
    t = np.arange(n + 1) * TICK
    theta_star = waveform.evaluate(t)[0][0]
    phases = sample(waveform, 0, round(TICK * 1e9), n + 1).phase_table(0)
    phi_d = float(geometry.phase_for_amplitude(np.abs(theta_star).max()))
    frequency = waveform.frequency_at(0.0)
    alpha, phi = start if start is not None else (math.pi, phi_d)
    law = MechanismLaw(geometry, config, alpha, phi)
    theta_m, phi_m = float(geometry.theta(alpha, phi)), phi
    out = {k: np.empty(n) for k in ('error', 'alpha_dot', 'phi_dot', 'u1_dot', 'u2_dot', 'alpha',
                                     'phi', 'j_alpha')}
    out['saturated'] = np.zeros(n, dtype=bool)
    for k in range(n):
        cmd = law.step(theta_star[k], theta_star[k + 1], phi_d, frequency, theta_m, phi_m,
                       stroke_phase(phases, t[k]))
        theta_m, phi_m = float(geometry.theta(cmd.alpha, cmd.phi)), cmd.phi
        for key in out.keys() - {'saturated'}:
            out[key][k] = theta_star[k + 1] - theta_m if key == 'error' else getattr(cmd, key)
        out['saturated'][k] = cmd.speed_saturated or cmd.accel_saturated
    out['t'] = t[1:]
    return out


def rms_deg(x):
    return math.degrees(float(np.sqrt(np.mean(np.square(x)))))


@pytest.fixture(scope='session')
def plant():
    """``plant.run(geometry, waveform, seconds, config, start)`` and ``plant.rms_deg(x)``."""
    return SimpleNamespace(run=run, rms_deg=rms_deg, tick=TICK)
