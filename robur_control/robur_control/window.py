"""The trajectory window as plain arrays: sampling on the control grid, validation, interpolation.

A window is the content of one ``/wing/trajectory`` message: a start time (the
header stamp, integer nanoseconds on the control-period grid) and points at
``times`` seconds after it, with positions, velocities and accelerations of the
joints ``JOINTS`` (rad, rad/s, rad/s²). Between points the window is the cubic
Hermite through the given positions and velocities, so interpolation agrees with
the velocities the generator sent; on the grid it returns the samples exactly.
"""
import bisect
import math
from functools import cached_property

import numpy as np

from robur_control.hermite import hermite
from robur_control.kernel import hermite_segment, linear
from robur_control.waveforms import DOFS

JOINTS = DOFS
NS = 1_000_000_000
# Peak-to-peak below this (rad) counts as no stroke: no beat frequency.
_STILL = 1e-4


def grid_start_ns(now_ns, period_ns):
    """The first control tick at or after ``now_ns``: k·period with k = ⌈now/period⌉."""
    return -(-int(now_ns) // int(period_ns)) * int(period_ns)


class Window:
    """Samples of θ*(t) from ``start_ns``: times (n,) s; positions, velocities and
    accelerations (2, n)."""

    def __init__(self, start_ns, times, positions, velocities, accelerations=None):
        self.start_ns = int(start_ns)
        self.start = self.start_ns / NS
        self.times = np.asarray(times, dtype=float)
        self.positions = np.asarray(positions, dtype=float)
        self.velocities = np.asarray(velocities, dtype=float)
        self.accelerations = (np.zeros_like(self.positions) if accelerations is None
                              else np.asarray(accelerations, dtype=float))
        self.end_ns = self.start_ns + round(float(self.times[-1]) * NS)
        self._reversals = {}    # per joint: beat_frequency and phase_table both need them

    # Plain lists for the interpreted per-tick scalar path (numpy costs more than it saves on
    # 2 values), made when it first samples the window: the compiled tick never does.
    @cached_property
    def _t(self):
        return self.times.tolist()

    @cached_property
    def _y(self):
        return self.positions.T.tolist()

    @cached_property
    def _v(self):
        return self.velocities.T.tolist()

    def covers(self, t_ns):
        return self.start_ns <= t_ns <= self.end_ns

    def evaluate(self, t):
        """(θ, θ̇, θ̈) at absolute time(s) t (s), cubic Hermite; clamped to the window's span."""
        return hermite(np.asarray(t, dtype=float) - self.start, self.times, self.positions,
                       self.velocities)

    def at(self, t):
        """(θ, θ̇) lists at one absolute time t (s): the same Hermite, scalar and fast."""
        local = t - self.start
        x = min(max(local, self._t[0]), self._t[-1])
        i = min(max(bisect.bisect_right(self._t, x) - 1, 0), len(self._t) - 2)
        t0, t1 = self._t[i], self._t[i + 1]
        h = t1 - t0
        s = (x - t0) / h
        (a0, a1), (c0, c1) = self._y[i], self._y[i + 1]
        (b0, b1), (d0, d1) = self._v[i], self._v[i + 1]
        theta0, theta_dot0 = hermite_segment(h, s, a0, b0, c0, d0)
        theta1, theta_dot1 = hermite_segment(h, s, a1, b1, c1, d1)
        if x != local:  # held outside the window, as ``hermite`` does
            return [theta0, theta1], [0.0, 0.0]
        return [theta0, theta1], [theta_dot0, theta_dot1]

    def max_abs(self):
        """(2,) max |θ*| over the window: the paper's ϕd comes from it (eq 8 inverse)."""
        return np.abs(self.positions).max(axis=1)

    def reversals(self, dof):
        """Stroke reversal times (s from the start, θ̇* = 0 interpolated) and whether each is a
        maximum of θ*; empty if the joint is still."""
        if dof not in self._reversals:
            self._reversals[dof] = self._find_reversals(dof)
        return self._reversals[dof]

    def _find_reversals(self, dof):
        theta, velocity = self.positions[dof], self.velocities[dof]
        if np.ptp(theta) < _STILL:
            return np.zeros(0), np.zeros(0, dtype=bool)
        crossing = np.nonzero(np.signbit(velocity[:-1]) != np.signbit(velocity[1:]))[0]
        v0, v1 = velocity[crossing], velocity[crossing + 1]
        t0, t1 = self.times[crossing], self.times[crossing + 1]
        return t0 + (t1 - t0) * v0 / np.where(v0 == v1, 1.0, v0 - v1), v0 > 0.0

    def beat_frequency(self, dof):
        """Wing-beat frequency (Hz) of one joint from its stroke reversals, 0 if still."""
        reversals = self.reversals(dof)[0]
        if reversals.size < 2:
            return 0.0
        cycles = (reversals.size - 1) // 2
        if cycles == 0:
            return 0.5 / (reversals[1] - reversals[0])
        return cycles / (reversals[2 * cycles] - reversals[0])

    def phase_table(self, dof):
        """(times, ψ) for ``stroke_phase``: ψ = π/2 at each maximum of θ*, 3π/2 (mod 2π) at
        each minimum, unwrapped, extended by one beat at each end; None if no beat."""
        times, is_max = self.reversals(dof)
        frequency = self.beat_frequency(dof)
        if times.size < 2 or frequency <= 0.0:
            return None
        # (Plain floats: a few reversals, where numpy's per-call cost is most of the work.)
        turn = 2 * math.pi
        marks = [0.5 * math.pi if m else 1.5 * math.pi for m in is_max.tolist()]
        first, advance, psi = marks[0], 0.0, [marks[0]]
        for previous, mark in zip(marks, marks[1:]):
            advance += (mark - previous) % turn
            psi.append(first + advance)
        beat, start, times = 1.0 / float(frequency), self.start, times.tolist()
        times = ([times[0] - beat + start] + [t + start for t in times]
                 + [times[-1] + beat + start])
        return times, [psi[0] - turn] + psi + [psi[-1] + turn]


def stroke_phase(table, t):
    """ψ(t), linear between stroke reversals: θ* ≈ mid + A sin ψ with extremes where the
    mechanism has cos α = 0; None without a beat. Exact for eq (8)'s quasi-sinusoid."""
    if table is None:
        return None
    times, psi = table
    i = min(max(bisect.bisect_right(times, t) - 1, 0), len(times) - 2)
    return linear(times[i], times[i + 1], psi[i], psi[i + 1], t)


def wire_offsets(window):
    """Integer ns after the start of each point, as a JointTrajectory carries them."""
    return [round(t * NS) for t in window.times.tolist()]


def wire_time(sec, nanosec):
    """Seconds a receiver reads from a time_from_start (sec, nanosec)."""
    return sec + nanosec * 1e-9


def wire_times(window):
    """The point times a subscriber reads from ``window`` sent as a JointTrajectory."""
    return np.array([wire_time(o // NS, o % NS) for o in wire_offsets(window)])


def over_the_wire(window, times=None):
    """The Window a subscriber rebuilds from ``window`` sent as a JointTrajectory (the times
    rounded to ns and read back as ``wire_time``; the values are float64 both ways).
    ``times``: ``wire_times(window)`` when known (a generator's windows all share them)."""
    return Window(window.start_ns, wire_times(window) if times is None else times,
                  window.positions, window.velocities, window.accelerations)


def sample(waveform, start_ns, sample_period_ns, count):
    """Window of ``count`` samples of ``waveform`` every ``sample_period_ns`` from ``start_ns``."""
    offsets = np.arange(count, dtype=np.int64) * int(sample_period_ns)
    absolute = (int(start_ns) + offsets) / NS
    theta, theta_dot, theta_ddot = waveform.evaluate(absolute)
    return Window(start_ns, offsets / NS, theta, theta_dot, theta_ddot)


REJECTIONS = ('joint_names', 'empty', 'lengths', 'non_finite', 'non_monotonic', 'unreachable',
              'undecodable')


def validate(joint_names, times, positions, velocities, accelerations):
    """Why a received trajectory is unusable; plus its joint order.

    joint_names: sequence of str; times: (n,) s from the header stamp; positions,
    velocities, accelerations: one sequence per point (or an (n, joints) array). Returns (code, reason,
    order): code one of REJECTIONS and a reason string, or (None, None, order) with
    ``order[i]`` the message column of JOINTS[i].
    """
    names = list(joint_names)
    if sorted(names) != sorted(JOINTS) or len(names) != len(JOINTS):
        return 'joint_names', f'joint names {names} are not {list(JOINTS)}', None
    order = [names.index(j) for j in JOINTS]
    n = len(times)
    if n < 2:
        return 'empty', f'{n} point(s): a window needs at least 2', None
    for kind, rows, optional in (('positions', positions, False),
                                 ('velocities', velocities, False),
                                 ('accelerations', accelerations, True)):
        if (isinstance(rows, np.ndarray) and rows.shape[1:] == (len(JOINTS),)
                and np.isfinite(rows).all()):
            continue        # (one array: every row passes the checks below)
        for i, row in enumerate(rows):
            if len(row) != len(JOINTS) and not (optional and len(row) == 0):
                return 'lengths', (f'point {i} has {len(row)} {kind}, expected {len(JOINTS)}'
                                   + (' or none' if optional else '')), None
            if not all(math.isfinite(x) for x in row):
                return 'non_finite', f'point {i} has a NaN or infinite value in {kind}', None
    t = np.asarray(times, dtype=float)
    if not np.all(np.isfinite(t)) or t[0] < 0.0:
        return 'non_monotonic', 'time_from_start must be finite and not negative', None
    step = np.diff(t)
    if not np.all(step > 0.0):
        i = int(np.argmin(step > 0.0)) + 1
        return 'non_monotonic', f'time_from_start is not increasing at point {i}', None
    return None, None, order
