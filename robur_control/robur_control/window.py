"""The trajectory window as plain arrays: sampling on the control grid, validation, interpolation.

A window is the content of one ``/wing/trajectory`` message: a start time (the
header stamp, integer nanoseconds on the control-period grid) and points at
``times`` seconds after it, with positions, velocities and accelerations of the
joints ``JOINTS`` (rad, rad/s, rad/s²). Between points the window is the cubic
Hermite through the given positions and velocities, so interpolation agrees with
the velocities the generator sent; on the grid it returns the samples exactly.
"""
import math

import numpy as np

from robur_control.hermite import hermite
from robur_control.waveforms import DOFS

JOINTS = DOFS
NS = 1_000_000_000
# Peak-to-peak below this (rad) counts as no stroke: no beat frequency.
_STILL = 1e-4


def grid_start_ns(now_ns, period_ns):
    """The first control tick at or after ``now_ns``: k·period with k = ⌈now/period⌉."""
    return -(-int(now_ns) // int(period_ns)) * int(period_ns)


class Window:
    """Samples of θ*(t) from ``start_ns``: times (n,) s, positions/velocities/accelerations (2, n)."""

    def __init__(self, start_ns, times, positions, velocities, accelerations=None):
        self.start_ns = int(start_ns)
        self.start = self.start_ns / NS
        self.times = np.asarray(times, dtype=float)
        self.positions = np.asarray(positions, dtype=float)
        self.velocities = np.asarray(velocities, dtype=float)
        self.accelerations = (np.zeros_like(self.positions) if accelerations is None
                              else np.asarray(accelerations, dtype=float))
        self.end_ns = self.start_ns + round(self.times[-1] * NS)

    def covers(self, t_ns):
        return self.start_ns <= t_ns <= self.end_ns

    def evaluate(self, t):
        """(θ, θ̇, θ̈) at absolute time(s) t (s), cubic Hermite; clamped to the window's span."""
        return hermite(np.asarray(t, dtype=float) - self.start, self.times, self.positions,
                       self.velocities)

    def max_abs(self):
        """(2,) max |θ*| over the window: the paper's ϕd comes from it (eq 8 inverse)."""
        return np.abs(self.positions).max(axis=1)

    def beat_frequency(self, dof):
        """Wing-beat frequency (Hz) of one joint from its stroke reversals (θ̇ = 0), 0 if still."""
        theta, velocity = self.positions[dof], self.velocities[dof]
        if np.ptp(theta) < _STILL:
            return 0.0
        crossing = np.nonzero(np.signbit(velocity[:-1]) != np.signbit(velocity[1:]))[0]
        if crossing.size < 2:
            return 0.0
        v0, v1 = velocity[crossing], velocity[crossing + 1]
        t0, t1 = self.times[crossing], self.times[crossing + 1]
        reversals = t0 + (t1 - t0) * v0 / np.where(v0 == v1, 1.0, v0 - v1)
        cycles = (reversals.size - 1) // 2
        if cycles == 0:
            return 0.5 / (reversals[1] - reversals[0])
        return cycles / (reversals[2 * cycles] - reversals[0])


def sample(waveform, start_ns, sample_period_ns, count):
    """Window of ``count`` samples of ``waveform`` every ``sample_period_ns`` from ``start_ns``."""
    offsets = np.arange(count, dtype=np.int64) * int(sample_period_ns)
    absolute = (int(start_ns) + offsets) / NS
    theta, theta_dot, theta_ddot = waveform.evaluate(absolute)
    return Window(start_ns, offsets / NS, theta, theta_dot, theta_ddot)


def validate(joint_names, times, positions, velocities, accelerations):
    """Why a received trajectory is unusable, or None; plus its joint order.

    joint_names: sequence of str; times: (n,) s from the header stamp; positions,
    velocities, accelerations: one sequence per point. Returns (reason, order)
    with ``order[i]`` the message column of JOINTS[i].
    """
    names = list(joint_names)
    if sorted(names) != sorted(JOINTS) or len(names) != len(JOINTS):
        return f'joint names {names} are not {list(JOINTS)}', None
    order = [names.index(j) for j in JOINTS]
    n = len(times)
    if n < 2:
        return f'{n} point(s): a window needs at least 2', None
    for kind, rows, optional in (('positions', positions, False),
                                 ('velocities', velocities, False),
                                 ('accelerations', accelerations, True)):
        for i, row in enumerate(rows):
            if len(row) != len(JOINTS) and not (optional and len(row) == 0):
                return (f'point {i} has {len(row)} {kind}, expected {len(JOINTS)}'
                        + (' or none' if optional else '')), None
            if not all(math.isfinite(x) for x in row):
                return f'point {i} has a NaN or infinite value in {kind}', None
    t = np.asarray(times, dtype=float)
    if not np.all(np.isfinite(t)) or t[0] < 0.0:
        return 'time_from_start must be finite and not negative', None
    step = np.diff(t)
    if not np.all(step > 0.0):
        i = int(np.argmin(step > 0.0)) + 1
        return f'time_from_start is not increasing at point {i}', None
    return None, order
