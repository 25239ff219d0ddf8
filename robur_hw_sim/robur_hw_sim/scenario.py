"""In-process drivers of the plant: the constant-speed crank feed-forward and a tick loop.

The crank law is eq (8): α̇ = 2πf, ϕ fixed per mechanism, ramped up from rest over
``ramp`` seconds (α = α0 + ω t²/(2 ramp) first); the motor setpoints are
robur_kinematics' ``motor_angles`` and ``motor_velocities`` of that (α, ϕ).
"""
import math

HALF_PI = 0.5 * math.pi


class CrankCommand:
    """Setpoints of the four motors for cranks turning at 2πf with phases (ϕ_f, ϕ_r)."""

    def __init__(self, geometry, frequency, phi_front, phi_rear, ramp=0.25, alpha0=HALF_PI,
                 rear_lead=0.0):
        self.g, self.omega = geometry, 2.0 * math.pi * frequency
        self.phis, self.ramp, self.alpha0 = (phi_front, phi_rear), ramp, alpha0
        self.leads = (0.0, rear_lead)   # rear crank angle ahead of the front one, rad

    def alpha(self, t):
        """(α, α̇) of both mechanisms at time t."""
        w, r = self.omega, self.ramp
        if t < r:
            return self.alpha0 + 0.5 * w * t * t / r, w * t / r
        return self.alpha0 + w * (t - 0.5 * r), w

    def theta(self, t):
        """θ*(t) of each mechanism (rad) that robur_kinematics predicts."""
        alpha, _ = self.alpha(t)
        return tuple(float(self.g.theta(alpha + lead, phi))
                     for phi, lead in zip(self.phis, self.leads))

    def setpoints(self, t):
        """[(u, u̇, τ_ff)] for motor_1..4 at time t."""
        alpha, alpha_dot = self.alpha(t)
        out = []
        for phi, lead in zip(self.phis, self.leads):
            u1, u2 = self.g.motor_angles(alpha + lead, phi)
            w1, w2 = self.g.motor_velocities(alpha + lead, phi, alpha_dot, 0.0)
            out += [(float(u1), float(w1), 0.0), (float(u2), float(w2), 0.0)]
        return out


def run(plant, supervisor, command, ticks, substeps=10, on_tick=None):
    """Closed loop at the control rate: command stamped t_k, supervise, ``substeps`` steps."""
    period = substeps * plant.h
    for _ in range(ticks):
        t = plant.t
        supervisor.command(command.setpoints(t), t)
        supervisor.check(t)
        plant.advance(substeps)
        if on_tick is not None:
            on_tick(plant)
    return period * ticks
