"""Continuous changes of the desired motion: θ, θ̇ and θ̈ never jump.

``change(current, target, t0, duration)`` is the one entry point for every change
(amplitude, frequency, regime, waveform kind, manoeuvre). Between two periodic
waveforms the blend runs in the phase domain: the target's clock takes over the
current phase and ramps the frequency, and both shapes are crossfaded on that one
clock, so no beat cancels another. Otherwise the blend is a time-domain crossfade.
The weight is the quintic smoothstep S (C²), so the blend is C² wherever both
ends are.
"""
import numpy as np

from robur_control.waveforms import Periodic, PhaseClock, smoothstep


class CrossFade:
    """θ = a + S(τ)(b − a), τ = (t − t0)/T, with the product rule for θ̇, θ̈."""

    def __init__(self, old, new, t0, duration):
        self.old, self.new = old, new
        self.t0, self.duration = float(t0), float(duration)

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)
        a, da, dda = self.old.evaluate(t)
        b, db, ddb = self.new.evaluate(t)
        s, ds, dds = smoothstep((t - self.t0) / self.duration)
        ds, dds = ds / self.duration, dds / self.duration ** 2
        diff, ddiff, dddiff = b - a, db - da, ddb - dda
        return (a + s * diff, da + s * ddiff + ds * diff,
                dda + s * dddiff + 2.0 * ds * ddiff + dds * diff)

    def frequency_at(self, t):
        s = float(smoothstep((t - self.t0) / self.duration)[0])
        return (1.0 - s) * self.old.frequency_at(t) + s * self.new.frequency_at(t)

    def settled(self, t):
        """The target once the blend is over at t, else this blend."""
        return self.new if t >= self.t0 + self.duration else self


def change(current, target, t0, duration):
    """Blend from ``current`` to ``target`` starting at t0 over ``duration`` seconds.

    ``target`` is a waveform, or for a periodic change a ``(shape, frequency)``
    pair: its clock is then the current clock ramped to ``frequency``. A
    ``duration`` of 0 switches at once (only safe before anything moved).
    """
    if isinstance(target, tuple):
        shape, frequency = target
        clock = (current.clock.ramped_to(frequency, t0, duration) if isinstance(current, Periodic)
                 else PhaseClock(frequency, t0))
        target = Periodic(shape, clock)
        if isinstance(current, Periodic):
            current = current.retimed(clock)
    if duration <= 0.0:
        return target
    return CrossFade(current, target, t0, duration)


def settle(waveform, t):
    """Drop finished blends, so chains of changes stay short."""
    while isinstance(waveform, CrossFade) and waveform.settled(t) is not waveform:
        waveform = waveform.settled(t)
    if isinstance(waveform, CrossFade):
        waveform.old = settle(waveform.old, t)
    return waveform


class Transition:
    """Quintic from (y0, v0, a0) at t0 to rest at y1 at t0 + T, then held: the rest motion.

    y0, v0, a0, y1: (2,) arrays (rad, rad/s, rad/s²). The quintic matches position,
    velocity and acceleration at both ends, so entering rest never jumps.
    """

    def __init__(self, t0, duration, y0, v0, a0, y1):
        self.t0, self.duration = float(t0), float(duration)
        T = self.duration
        y0, v0, a0, y1 = (np.asarray(x, dtype=float).reshape(2, 1) for x in (y0, v0, a0, y1))
        d = y1 - y0 - v0 * T - 0.5 * a0 * T * T
        # Coefficients of c3 τ³ + c4 τ⁴ + c5 τ⁵ (τ in seconds) that bring v, a to 0 at T.
        m = np.array([[T ** 3, T ** 4, T ** 5], [3 * T ** 2, 4 * T ** 3, 5 * T ** 4],
                      [6 * T, 12 * T ** 2, 20 * T ** 3]])
        rhs = np.hstack([d, -v0 - a0 * T, -a0]).T  # (3, 2)
        self.coefficients = np.vstack([y0.T, v0.T, 0.5 * a0.T, np.linalg.solve(m, rhs)])
        self.target = y1.ravel()

    def evaluate(self, t):
        t = np.asarray(t, dtype=float)
        tau = np.clip(t - self.t0, 0.0, self.duration).ravel()
        powers = np.vstack([tau ** k for k in range(6)])  # (6, N)
        c = self.coefficients  # (6, 2)
        k = np.arange(6)[:, None]
        y = c.T @ powers
        v = (c[1:] * k[1:]).T @ powers[:-1]
        a = (c[2:] * (k[2:] * (k[2:] - 1))).T @ powers[:-2]
        shape = (2,) + t.shape
        return y.reshape(shape), v.reshape(shape), a.reshape(shape)

    def frequency_at(self, t):
        return 0.0
