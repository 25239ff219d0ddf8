"""Figure 5 and the Table 1 reachability table, as data plus text formatters.

Pure functions returning arrays and records, for the ``robur figure5`` and
``robur sizing`` commands to build on; only ``draw_figure5`` needs matplotlib,
and imports it when called.
"""
import math
from dataclasses import dataclass

import numpy as np

from robur_kinematics import DEFAULT_GEOMETRY
from robur_kinematics.gears import DEFAULT_MODE, DEFAULT_RATIO, rear_for_incidence
from robur_kinematics.table1 import DOFS, REGIMES, READING, semi_amplitude_range

FIGURE5_PHASES = (0.25, 0.5, 0.75)
# Semi-amplitudes read off the paper's Figure 5 (a 5°-gridded plot: ±1°).
FIGURE5_PAPER_DEG = (8.0, 15.0, 22.0)
FREQUENCIES = (3.0, 4.0, 5.0)
# Crank samples per beat (0.5°) for the motor speeds' extremes.
_BEAT = np.linspace(0.0, 2.0 * math.pi, 721)


@dataclass(frozen=True)
class Figure5:
    """θ(α) of Fig. 5: ``theta[i]`` (rad) over ``alpha`` (rad) for ``phases[i]`` (rad)."""

    alpha: np.ndarray
    phases: tuple
    theta: np.ndarray
    amplitudes: np.ndarray  # eq (7), rad


def figure5(geometry=DEFAULT_GEOMETRY, phases=FIGURE5_PHASES, samples=601):
    """θ(α) for each ϕ of ``phases`` over α ∈ [0, 2π], with the eq (7) amplitudes."""
    alpha = np.linspace(0.0, 2.0 * math.pi, samples)
    phi = np.asarray(phases, dtype=float)
    return Figure5(alpha, tuple(phases), geometry.theta(alpha[None, :], phi[:, None]),
                   geometry.amplitude_for_phase(phi))


def format_figure5(fig, geometry=DEFAULT_GEOMETRY):
    """Text table: per ϕ, the max and min of θ over the beat, eq (7), the paper's reading."""
    lines = [f'Figure 5, {_describe(geometry)}',
             f'{"phi (rad)":>9}  {"max theta":>9}  {"min theta":>9}  {"eq 7":>6}  {"paper":>5}']
    paper = dict(zip(FIGURE5_PHASES, FIGURE5_PAPER_DEG))
    for phi, theta, amp in zip(fig.phases, fig.theta, fig.amplitudes):
        read = f'{paper[phi]:5.0f}' if phi in paper else '    -'
        lines.append(f'{phi:9.2f}  {math.degrees(theta.max()):8.2f}°  '
                     f'{math.degrees(theta.min()):8.2f}°  {math.degrees(amp):5.2f}°  {read}°')
    return '\n'.join(lines)


def draw_figure5(path, geometry=DEFAULT_GEOMETRY):
    """Draw Fig. 5 (θ in degrees against α in rad, as in the paper) to ``path``; returns it."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot as plt

    fig = figure5(geometry)
    figure, axes = plt.subplots(figsize=(7.0, 4.5))
    try:
        for phi, theta in zip(fig.phases, fig.theta):
            axes.plot(fig.alpha, np.degrees(theta), label=f'ϕ = {phi:.2f} rad')
        axes.set_xlim(0.0, 2.0 * math.pi)
        top = max(25.0, 1.05 * math.degrees(float(np.max(np.abs(fig.theta)))))
        axes.set_ylim(-top, top)
        axes.set_xlabel('α (rad)')
        axes.set_ylabel('θ (deg)')
        axes.set_title(f'Flapping angle θ for different phases ϕ\n{_describe(geometry)}')
        axes.grid(True, alpha=0.4)
        axes.legend()
        figure.tight_layout()
        figure.savefig(path, dpi=120)
    finally:
        plt.close(figure)
    return path


@dataclass(frozen=True)
class Reach:
    """One Table 1 range against one mechanism: can it fly the top of the range, and how fast.

    ``semi_amplitude``: what the range needs of the wing (rad, hi/2 under the
    peak-to-peak reading); ``mechanism_amplitude``: what that asks of the
    mechanism's θ (the rear one goes through the incidence gears); ``phi``: the
    eq (8) half-phase for it (None if beyond reach); per frequency f, the crank
    speed α̇ = 2πf and the motor speeds u̇ = α̇ (1 ∓ Jα) over a beat at constant
    α̇ and ϕ (their minimum and peak, rad/s).
    """

    regime: str
    dof: str
    printed: tuple
    semi_amplitude: float
    mechanism_amplitude: float
    reachable: bool
    phi: object
    crank_speed: dict
    motor_speed_min: dict
    motor_speed_peak: dict


def reachability(geometry=DEFAULT_GEOMETRY, frequencies=FREQUENCIES, gear_mode=DEFAULT_MODE,
                 gear_ratio=DEFAULT_RATIO):
    """Rows of ``Reach`` for every regime of Table 1 and each actuated degree of freedom."""
    rows = []
    for regime in REGIMES:
        dihedral = semi_amplitude_range(regime, 'dihedral')[1]
        for dof in DOFS:
            need = semi_amplitude_range(regime, dof)[1]
            # The rear stroke is worst when the dihedral peaks at the same time.
            theta = need if dof == 'dihedral' else abs(
                rear_for_incidence(need, dihedral, gear_mode, gear_ratio))
            reachable = theta <= geometry.theta_reach
            phi = geometry.phase_for_amplitude(theta) if reachable else None
            speeds = {f: 2.0 * math.pi * f for f in frequencies}
            lows, peaks = {}, {}
            if reachable:
                for f, alpha_dot in speeds.items():
                    u_dot = np.concatenate(geometry.motor_velocities(_BEAT, phi, alpha_dot, 0.0))
                    lows[f], peaks[f] = float(u_dot.min()), float(np.abs(u_dot).max())
            rows.append(Reach(regime.name, dof, getattr(regime, dof), need, theta,
                              bool(reachable), None if phi is None else float(phi),
                              speeds, lows, peaks))
    return rows


def format_reachability(rows, geometry=DEFAULT_GEOMETRY):
    """Text table of ``reachability`` rows."""
    freqs = list(rows[0].crank_speed)
    lines = [f'Table 1 reachability ({READING} reading), {_describe(geometry)}: reach '
             f'{math.degrees(geometry.theta_reach):.1f}° at phi_max = {geometry.phi_max:.3f} rad',
             'need: semi-amplitude the range asks of the wing; mech: of the mechanism; per '
             'frequency the crank speed a_dot = 2 pi f and the joint speeds u_dot = '
             'a_dot (1 -/+ J_alpha) over a beat (min..peak), rad/s',
             f'{"regime":<10} {"dof":<18} {"range":>7} {"need":>6} {"mech":>6} {"ok":>3} '
             f'{"phi":>6}' + ''.join(f' | {f:g} Hz: a_dot  u_dot min..peak' for f in freqs)]
    for r in rows:
        cells = ''.join(
            f' | {r.crank_speed[f]:12.2f}  {r.motor_speed_min[f]:6.2f}..{r.motor_speed_peak[f]:<6.2f}'
            if r.reachable else f' | {r.crank_speed[f]:12.2f}  {"-":^14}' for f in freqs)
        phi = f'{r.phi:6.3f}' if r.reachable else f'{"-":>6}'
        lines.append(f'{r.regime:<10} {r.dof:<18} {r.printed[0]:>3g}-{r.printed[1]:<3g} '
                     f'{math.degrees(r.semi_amplitude):5.1f}° '
                     f'{math.degrees(r.mechanism_amplitude):5.1f}° '
                     f'{"yes" if r.reachable else "NO":>3} {phi}{cells}')
    return '\n'.join(lines)


def _describe(geometry):
    return (f'a = {geometry.a * 1e3:g} mm, b = {geometry.b * 1e3:g} mm, '
            f'L = {geometry.L * 1e3:g} mm')
