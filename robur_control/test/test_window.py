"""The trajectory window: the control grid, interpolation, beat frequency and validation."""
import math

import numpy as np
import pytest

from robur_control.waveforms import Periodic, PhaseClock, SinusoidShape
from robur_control.window import JOINTS, NS, grid_start_ns, sample, validate

PERIOD_NS = 1_000_000


def wave():
    return Periodic(SinusoidShape((0.4, 0.1), lag=(0.0, 0.3)), PhaseClock(4.0))


def test_window_start_is_on_the_control_grid():
    assert grid_start_ns(12_345_678, PERIOD_NS) == 13_000_000
    assert grid_start_ns(13_000_000, PERIOD_NS) == 13_000_000


def test_window_samples_and_interpolates_the_waveform():
    window = sample(wave(), 13_000_000, 2 * PERIOD_NS, 200)
    ticks = 13_000_000 / NS + np.arange(0, 380) * 1e-3
    exact, exact_dot, _ = wave().evaluate(ticks)
    got, got_dot, _ = window.evaluate(ticks)
    assert np.abs(got - exact).max() < 1e-7
    assert np.abs(got_dot - exact_dot).max() < 1e-3
    grid = ticks[::2]
    assert np.abs(window.evaluate(grid)[0] - wave().evaluate(grid)[0]).max() < 1e-15
    assert window.covers(13_000_000) and window.covers(window.end_ns)
    assert not window.covers(window.end_ns + 1)


def test_beat_frequency_and_max_abs():
    window = sample(wave(), 0, PERIOD_NS, 300)
    assert window.beat_frequency(0) == pytest.approx(4.0, rel=1e-3)
    assert window.max_abs() == pytest.approx([0.4, 0.1], rel=1e-4)
    still = sample(Periodic(SinusoidShape((0.0, 0.0)), PhaseClock(4.0)), 0, PERIOD_NS, 300)
    assert still.beat_frequency(0) == 0.0


def good():
    n = 5
    return (list(JOINTS), [0.001 * i for i in range(n)], [[0.0, 0.0]] * n, [[0.0, 0.0]] * n,
            [[]] * n)


def test_a_good_window_passes_and_joint_order_is_resolved():
    code, reason, order = validate(*good())
    assert code is None and reason is None and order == [0, 1]
    names, *rest = good()
    assert validate(list(reversed(names)), *rest) == (None, None, [1, 0])


@pytest.mark.parametrize('case, expected_code, message', [
    ('nan position', 'non_finite', 'NaN or infinite value in positions'),
    ('inf velocity', 'non_finite', 'NaN or infinite value in velocities'),
    ('empty', 'empty', '0 point'),
    ('non-monotonic', 'non_monotonic', 'not increasing at point 3'),
    ('wrong names', 'joint_names', 'joint names'),
    ('short positions', 'lengths', 'point 2 has 1 positions'),
    ('no velocities', 'lengths', 'point 0 has 0 velocities'),
    ('negative time', 'non_monotonic', 'not negative'),
])
def test_bad_windows_are_rejected_with_a_reason(case, expected_code, message):
    names, times, positions, velocities, accelerations = good()
    if case == 'nan position':
        positions[1] = [math.nan, 0.0]
    elif case == 'inf velocity':
        velocities[4] = [0.0, math.inf]
    elif case == 'empty':
        times, positions, velocities, accelerations = [], [], [], []
    elif case == 'non-monotonic':
        times[3] = times[2]
    elif case == 'wrong names':
        names = ['dihedral', 'wrist']
    elif case == 'short positions':
        positions[2] = [0.0]
    elif case == 'no velocities':
        velocities = [[]] * len(times)
    elif case == 'negative time':
        times[0] = -0.1
    code, reason, order = validate(names, times, positions, velocities, accelerations)
    assert order is None and code == expected_code and message in reason


def test_scalar_path_matches_the_vector_one():
    window = sample(wave(), 13_000_000, 3 * PERIOD_NS, 100)
    for t in (0.013, 0.0131, 0.0187, 0.2, 0.31, 0.5):
        theta, theta_dot, _ = window.evaluate(t)
        got, got_dot = window.at(t)
        assert got == pytest.approx(theta.tolist(), abs=1e-13)
        assert got_dot == pytest.approx(theta_dot.tolist(), abs=1e-10)


def test_stroke_phase_is_the_sine_phase_between_reversals():
    from robur_control.window import stroke_phase
    window = sample(wave(), 0, 5 * PERIOD_NS, 101)
    table = window.phase_table(0)
    for t in (0.0, 0.01, 0.1, 0.2, 0.37, 0.5):
        psi = stroke_phase(table, t)
        assert math.remainder(psi - 2 * math.pi * 4.0 * t, 2 * math.pi) == pytest.approx(0.0,
                                                                                      abs=1e-4)
    still = sample(Periodic(SinusoidShape((0.0, 0.0)), PhaseClock(4.0)), 0, PERIOD_NS, 300)
    assert still.phase_table(0) is None and stroke_phase(None, 0.1) is None
