"""The measured motion carried on (robur_control.coast)."""
import math

import numpy as np
import pytest

from robur_kinematics import DEFAULT_GEOMETRY as G
from robur_control.coast import Coast


def test_starts_on_the_measured_theta_and_rate():
    states = [(2.0, 0.6, 25.0, 1.5), (1.0, -0.3, 20.0, -0.5)]
    coast = Coast(G, 1.0, states, 0.05, 1.29)
    theta, theta_dot, _ = coast.evaluate([1.0, 1.001])
    for i, (alpha, phi, alpha_dot, phi_dot) in enumerate(states):
        j_alpha, j_phi = (float(x) for x in G.jacobian(alpha, phi))
        assert theta[i, 0] == pytest.approx(float(G.theta(alpha, phi)), abs=1e-12)
        assert theta_dot[i, 0] == pytest.approx(j_alpha * alpha_dot + j_phi * phi_dot, rel=1e-9)
        # θ̇ is the derivative of θ (finite difference over the tick).
        assert (theta[i, 1] - theta[i, 0]) / 1e-3 == pytest.approx(theta_dot[i, 0], rel=0.05)
    assert coast.frequency == pytest.approx((25.0 / (2 * math.pi), 20.0 / (2 * math.pi)))
    assert coast.moving


def test_stays_within_reach_and_holds_at_rest():
    coast = Coast(G, 0.0, [(2.0, 1.2, 25.0, 8.0), (1.0, -0.3, 0.0, 0.0)], 0.05, 1.29)
    t = np.linspace(0.0, 2.0, 2001)
    theta, _, _ = coast.evaluate(t)
    assert np.abs(theta[0]).max() <= float(G.amplitude_for_phase(1.29)) + 1e-12
    still = Coast(G, 0.0, [(1.0, -0.3, 0.0, 0.0)] * 2, 0.05, 1.29)
    assert not still.moving
    assert np.ptp(still.evaluate(t)[0]) == 0.0
