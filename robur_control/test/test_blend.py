"""Blending: every change keeps θ, θ̇ (and θ̈) continuous; phase survives frequency changes."""
import numpy as np
import pytest

from robur_control.blend import Transition, change, settle
from robur_control.waveforms import (Constant, FourierShape, Manoeuvre, Periodic, PhaseClock,
                                     SinusoidShape)

T0, DURATION = 0.31, 0.25


def jumps(waveform, t_change, step=1e-4):
    """Largest change of θ, θ̇, θ̈ across one small step, over the blend and its ends."""
    t = np.arange(t_change - 0.05, t_change + DURATION + 0.05, step)
    return [np.abs(np.diff(x, axis=1)).max() for x in waveform.evaluate(t)]


def base():
    return Periodic(SinusoidShape((0.4, 0.1), lag=(0.0, 0.3)), PhaseClock(4.0))


CHANGES = {
    'amplitude': (SinusoidShape((0.2, 0.05)), 4.0),
    'frequency': (SinusoidShape((0.4, 0.1), lag=(0.0, 0.3)), 5.0),
    'waveform kind': (FourierShape((0.0, 0.0), [[0.0, 0.05], [0, 0]], [[0.3, 0.06], [0.1, 0]]),
                      3.0),
    'to rest': Constant((0.1, 0.0)),
    'to manoeuvre': Manoeuvre([0.0, 0.5, 1.0], [[0.0, 0.3, 0.0], [0.0, 0.0, 0.0]], t_start=T0),
}


@pytest.mark.parametrize('name', CHANGES)
def test_changes_are_continuous(name):
    blended = change(base(), CHANGES[name], T0, DURATION)
    step = 1e-4
    dtheta, ddtheta, dddtheta = jumps(blended, T0, step)
    # A smooth signal moves by about |θ̇|·step per step; a jump would be far bigger.
    assert dtheta < 20.0 * step and ddtheta < 2000.0 * step and dddtheta < 5e5 * step


@pytest.mark.parametrize('name', CHANGES)
def test_the_blend_ends_on_the_target(name):
    target = CHANGES[name]
    blended = change(base(), target, T0, DURATION)
    t = np.linspace(T0 + DURATION, T0 + DURATION + 0.5, 50)
    settled = settle(blended, T0 + DURATION)
    assert settled is not blended
    for a, b in zip(blended.evaluate(t), settled.evaluate(t)):
        assert np.abs(a - b).max() < 1e-12
    before = np.linspace(0.0, T0, 50)
    for a, b in zip(blended.evaluate(before), base().evaluate(before)):
        assert np.abs(a - b).max() < 1e-12


def test_frequency_change_keeps_the_stroke_amplitude():
    """Phase-domain blend: no beat cancellation while 4 Hz becomes 5 Hz."""
    blended = change(base(), CHANGES['frequency'], T0, DURATION)
    t = np.linspace(T0, T0 + DURATION, 2001)
    theta, theta_dot, _ = blended.evaluate(t)
    omega = 2 * np.pi * blended.frequency_at(t[0])
    envelope = np.sqrt(theta[0] ** 2 + (theta_dot[0] / omega) ** 2)
    assert envelope.min() > 0.3
    assert blended.frequency_at(T0 + DURATION) == pytest.approx(5.0)


def test_nested_changes_stay_continuous():
    first = change(base(), CHANGES['amplitude'], T0, DURATION)
    second = change(first, CHANGES['to rest'], T0 + 0.1, DURATION)
    dtheta, ddtheta, _ = jumps(second, T0, 1e-4)
    assert dtheta < 20.0 * 1e-4 and ddtheta < 2000.0 * 1e-4


def test_transition_to_rest_matches_both_ends():
    y0, v0, a0 = np.array([0.3, -0.1]), np.array([2.0, 0.5]), np.array([-10.0, 1.0])
    y1 = np.zeros(2)
    rest = Transition(1.0, 0.4, y0, v0, a0, y1)
    y, v, a = rest.evaluate(np.array([1.0, 1.4, 2.0]))
    assert y[:, 0] == pytest.approx(y0) and v[:, 0] == pytest.approx(v0)
    assert a[:, 0] == pytest.approx(a0)
    assert np.abs(y[:, 1:] - y1[:, None]).max() < 1e-12 and np.abs(v[:, 1:]).max() < 1e-9
