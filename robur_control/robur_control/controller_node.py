"""controller: samples /wing/trajectory at each tick and commands the four motors.

Thin shell over ``robur_control.tracker`` (state machine, references, measurement)
and ``robur_control.law`` (the control law per mechanism).

Topics: subscribes ``/wing/trajectory`` (trajectory_msgs/JointTrajectory) and
``/joint_states`` (sensor_msgs/JointState: motor_1..4 positions and velocities,
dihedral, shoulder_incidence) and ``/drives/status`` (robur_msgs/DrivesStatus: until
every drive reports ``armed`` the laws follow the measurement); publishes ``/motor_commands`` (sensor_msgs/JointState
motor_1..4, position rad, velocity rad/s, stamped with the tick), ``/wing/state``
(robur_msgs/WingState) and ``/diagnostics`` (status ``controller``, key ``state``:
waiting_for_joint_states | waiting_for_trajectory | ready (a trajectory is in force,
drives not armed: arm now) | tracking | resting, plus counters).

Ticks are on the ``control_period`` grid of the node clock. With
``use_sim_time`` the node runs in lockstep (common.md): the tick for t_k runs
when the joint state stamped t_k is in (the simulator sends it before /clock =
t_k); when the clock reaches t_k first (seen by a callback on every /clock update,
``robur_control.node_clock``, not a ROS-time timer), the tick waits for that joint
state, at most ``lockstep_timeout`` wall seconds (then it runs on the latest one and
``lockstep_timeouts`` counts it). A joint state
repeated with the stamp of the last tick (a simulator waiting for its first
command) gets the last command again. Without sim time the timer runs the tick on
the latest joint state (and makes up up to ``_CATCH_UP`` ticks a late timer missed).
"""
import math
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from robur_msgs.msg import DrivesStatus, MechanismState, WingState
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from robur_kinematics import DEFAULT_GEOMETRY, Geometry
from robur_control.law import MODES, LawConfig
from robur_control.messages import (MOTORS, diagnostics, motor_command, stamp, stamp_ns,
                                    window_from_msg)
from robur_control.node_clock import on_every_clock_update
from robur_control.params import StartupError, declare, geometry_specs
from robur_control.shell import run_node
from robur_control.tracker import MEASUREMENTS, Measurement, Tracker, TrackerConfig
from robur_control.window import NS, REJECTIONS

_SPECS = [
    ('mode', 'redundant', f'control law: one of {MODES} (DESIGN.md §2)', None, True),
    ('measurement', 'wing_encoders', f'θm, ϕm from: one of {MEASUREMENTS}', None, True),
    ('k_theta', 20.0, 'K1 of eq (11), gain on the measured θ error (1/s)', (0.0, 1e5), True),
    ('k_model', 200.0, 'gain on the commanded configuration\'s θ error (1/s); 0: eq (11) as '
     'published', (0.0, 1e5), True),
    ('k_phi', 20.0, 'K2 of eq (12), ϕ pull toward ϕd (1/s)', (0.0, 1e5), True),
    ('k_alpha', 10.0, 'redundant: crank phase lock onto the stroke (1/s); 0: none', (0.0, 1e4),
     True),
    ('phi_weight', 3.0, 'redundant: cost of ϕ̇ deviations relative to α̇', (1e-6, 1e6), True),
    ('damping', 1e-3, 'redundant: damping μ of the least squares', (1e-9, 1.0), True),
    ('singular_threshold', 0.02, 'paper: |Jα| floor of the division, and the singular flag',
     (1e-9, 1.0), True),
    ('max_error_deg', 5.0, 'θ error clamp of the feedback (degrees)', (0.01, 90.0), True),
    ('max_motor_accel', 5000.0, 'motor acceleration limit at the joint (rad/s²)', (1.0, 1e7),
     True),
    ('trajectory_timeout', 0.2, 'no valid trajectory for this long (s, node clock): rest',
     (0.001, 100.0), True),
    ('rest_dihedral_deg', 0.0, 'rest dihedral (degrees)', (-90.0, 90.0), True),
    ('rest_shoulder_incidence_deg', 0.0, 'rest shoulder incidence (degrees)', (-90.0, 90.0), True),
    ('rest_time', 0.5, 'time (s) to reach the rest angles', (0.01, 100.0), True),
    ('start_blend_time', 0.5, 'time (s) to blend from the held θ into a trajectory',
     (0.001, 100.0), True),
    ('lockstep_timeout', 0.5, 'wall time (s) a tick waits for its joint state under sim time',
     (0.001, 100.0), True),
    ('phi_branch', 'positive', 'branch of ϕ to fly: positive | negative (the same θ(t), the '
     'motors loaded differently) | keep (stay on the branch ϕ is on at arming)', None, True),
    ('state_publish_divider', 1, 'publish /wing/state every N ticks', (1, 100000), True),
]
PHI_BRANCHES = {'positive': 1.0, 'negative': -1.0, 'keep': 0.0}
_DIAG_PERIOD = 1.0
_CATCH_UP = 10  # ticks a late real-time timer may make up
TELEMETRY_DEPTH = 1000  # samples of history on the 1 kHz writers (1 s)


class ControllerNode(Node):
    """Jacobian velocity controller of both mechanisms; see the module docstring."""

    def __init__(self, **node_kwargs):
        super().__init__('controller', **node_kwargs)
        self.p = declare(self, geometry_specs(DEFAULT_GEOMETRY) + _SPECS)
        geometry, law_config, tracker_config = self._validate(self.p)
        self.tracker = Tracker(geometry, law_config, tracker_config)
        self.period_ns = round(self.p['control_period'] * NS)
        self.lockstep = self.get_parameter('use_sim_time').value
        self.measurement = None
        self.drives_armed = False  # no /drives/status yet: not armed
        self.measured_ns = -1
        self.last_tick_ns = -1
        self.last_command = None
        self.pending_ns = None
        self.pending_wall = 0.0
        self.ticks = 0
        self.counters = dict({f'rejected_{r}': 0 for r in REJECTIONS}, rejected_joint_states=0,
                             lockstep_timeouts=0, speed_saturated_ticks=0,
                             accel_saturated_ticks=0, singular_ticks=0)
        self.reported_state = None
        # Reliable writers drop unacknowledged samples once the history is full: 1 s of history
        # lets a recorder across a link catch up after a hiccup instead of losing data.
        self.command_pub = self.create_publisher(JointState, '/motor_commands', TELEMETRY_DEPTH)
        self.state_pub = self.create_publisher(WingState, '/wing/state', TELEMETRY_DEPTH)
        self.state_msg = WingState(front=MechanismState(name='front'),
                                   rear=MechanismState(name='rear'))
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_subscription(JointState, '/joint_states', self._on_joint_states, 10)
        self.create_subscription(JointTrajectory, '/wing/trajectory', self._on_trajectory, 10)
        self.create_subscription(DrivesStatus, '/drives/status', self._on_drives, 10)
        if self.lockstep:
            # Every /clock update, not a ROS-time timer (robur_control.node_clock says why).
            self.clock_handle = on_every_clock_update(self, self._on_timer)
        else:
            self.create_timer(self.p['control_period'], self._on_timer)
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(min(_DIAG_PERIOD, 0.25 * self.p['lockstep_timeout']), self._on_wall,
                          clock=wall)
        self.next_diagnostics = 0.0

    @staticmethod
    def _validate(p):
        """All start-up checks; raises StartupError naming the parameter."""
        try:
            geometry = Geometry(p['geometry.a'], p['geometry.b'], p['geometry.L'])
        except ValueError as error:
            raise StartupError(f'geometry.a/geometry.b/geometry.L: {error}') from None
        for name, allowed in (('mode', MODES), ('measurement', MEASUREMENTS),
                              ('phi_branch', tuple(PHI_BRANCHES)),
                              ('incidence_gear_mode', ('direct', 'differential'))):
            if p[name] not in allowed:
                raise StartupError(f'{name}: must be one of {allowed}, got {p[name]!r}')
        if p['incidence_gear_ratio'] == 0.0:
            raise StartupError('incidence_gear_ratio: must not be 0')
        fields = dict(mode=p['mode'], period=p['control_period'], k_theta=p['k_theta'],
                      k_model=p['k_model'],
                      k_phi=p['k_phi'], k_alpha=p['k_alpha'], phi_weight=p['phi_weight'],
                      damping=p['damping'],
                      singular_threshold=p['singular_threshold'],
                      max_error=math.radians(p['max_error_deg']),
                      max_phi=math.radians(p['max_phi_deg']),
                      max_motor_speed=p['max_motor_speed'], max_motor_accel=p['max_motor_accel'],
                      phi_branch=PHI_BRANCHES[p['phi_branch']])
        try:
            law_config = LawConfig(**fields).check()
        except ValueError as error:
            raise StartupError(f'{error} (parameters k_theta, control_period, ...)') from None
        tracker_config = TrackerConfig(
            measurement=p['measurement'], timeout=p['trajectory_timeout'],
            rest_angles=(math.radians(p['rest_dihedral_deg']),
                         math.radians(p['rest_shoulder_incidence_deg'])),
            rest_time=p['rest_time'], start_blend=p['start_blend_time'],
            gear_mode=p['incidence_gear_mode'], gear_ratio=p['incidence_gear_ratio'])
        return geometry, law_config, tracker_config

    # -- inputs ------------------------------------------------------------------------

    def _reject(self, key, reason):
        self.counters[key] += 1
        self.get_logger().warning(f'{key}: {reason}', throttle_duration_sec=1.0)

    def _on_trajectory(self, msg):
        window, code, reason = window_from_msg(msg)
        if window is None:
            self._reject(f'rejected_{code}', f'trajectory rejected, last valid one kept: {reason}')
            return
        now = max(self.get_clock().now().nanoseconds, window.start_ns) / NS
        refused = self.tracker.accept_window(window, now)
        if refused:
            self._reject(f'rejected_{refused[0]}', f'trajectory rejected: {refused[1]}')

    def _on_drives(self, msg):
        self.drives_armed = bool(msg.drives) and all(d.armed for d in msg.drives)

    def _on_joint_states(self, msg):
        values = dict(zip(msg.name, msg.position))
        speeds = dict(zip(msg.name, msg.velocity)) if len(msg.velocity) == len(msg.name) else {}
        try:
            u = [values[m] for m in MOTORS]
            u_dot = [speeds.get(m, 0.0) for m in MOTORS]
            wings = (values['dihedral'], values['shoulder_incidence']) \
                if self.p['measurement'] == 'wing_encoders' else (0.0, 0.0)
        except KeyError as missing:
            self._reject('rejected_joint_states', f'joint state without {missing}')
            return
        if not all(math.isfinite(x) for x in u + u_dot + list(wings)):
            self._reject('rejected_joint_states', 'joint state with a NaN or infinite value')
            return
        self.measurement = Measurement(u, *wings, u_dot)
        self.measured_ns = stamp_ns(msg.header.stamp)
        if not self.lockstep:
            return
        tick_ns = self.measured_ns - self.measured_ns % self.period_ns
        if tick_ns > self.last_tick_ns:
            self._tick(tick_ns)
        elif tick_ns == self.last_tick_ns and self.last_command is not None:
            self.command_pub.publish(self.last_command)

    def _on_timer(self):
        now_ns = self.get_clock().now().nanoseconds
        tick_ns = now_ns - now_ns % self.period_ns
        if tick_ns <= self.last_tick_ns or self.measurement is None:
            return
        if not self.lockstep:
            # A late timer: run the ticks it missed (at most _CATCH_UP), so the integrated
            # (α, ϕ) keeps time with the clock; each one is published with its stamp.
            first = max(self.last_tick_ns + self.period_ns, tick_ns - _CATCH_UP * self.period_ns)
            for missed_ns in range(first if self.last_tick_ns >= 0 else tick_ns, tick_ns + 1,
                                   self.period_ns):
                self._tick(missed_ns)
        elif self.pending_ns is None:  # the clock came first: wait for the joint state
            self.pending_ns, self.pending_wall = tick_ns, time.monotonic()

    def _on_wall(self):
        if (self.pending_ns is not None and self.pending_ns > self.last_tick_ns
                and time.monotonic() - self.pending_wall > self.p['lockstep_timeout']):
            self.counters['lockstep_timeouts'] += 1
            self._tick(self.pending_ns)
        if time.monotonic() >= self.next_diagnostics:
            self.publish_diagnostics()

    # -- the tick ----------------------------------------------------------------------

    def _tick(self, tick_ns):
        self.pending_ns = None
        result = self.tracker.tick(tick_ns, self.measurement, self.drives_armed)
        front, rear = result.commands
        positions = [front.u1, front.u2, rear.u1, rear.u2]
        velocities = [front.u1_dot, front.u2_dot, rear.u1_dot, rear.u2_dot]
        if not all(math.isfinite(x) for x in positions + velocities):
            self._reject('rejected_non_finite', 'non-finite command not sent')
            return
        self.last_command = motor_command(tick_ns, positions, velocities)
        self.command_pub.publish(self.last_command)
        self.last_tick_ns = tick_ns
        self.ticks += 1
        for c in result.commands:
            self.counters['speed_saturated_ticks'] += c.speed_saturated
            self.counters['accel_saturated_ticks'] += c.accel_saturated
            self.counters['singular_ticks'] += c.singular
        if self.ticks % self.p['state_publish_divider'] == 0:
            self.state_pub.publish(self._wing_state(tick_ns, result))
        if self.tracker.state != self.reported_state:
            self.publish_diagnostics()

    def _wing_state(self, tick_ns, result):
        """The /wing/state message, one object reused (field setters cost less than __init__)."""
        msg = self.state_msg
        msg.mode = result.mode
        msg.header.stamp = stamp(tick_ns)
        g = self.tracker.g
        for i, (state, c) in enumerate(zip((msg.front, msg.rear), result.commands)):
            lam = g.L - 2.0 * g.a * math.sin(c.theta)  # eq (4) inverted
            state.alpha, state.alpha_dot, state.phi, state.phi_dot = (
                c.alpha, c.alpha_dot, c.phi, c.phi_dot)
            state.phi_desired = float(result.phi_desired[i])
            state.theta = c.theta
            state.theta_measured = float(result.theta_measured[i])
            state.theta_desired = float(result.theta_desired[i])
            state.theta_dot_desired = float(result.theta_dot_desired[i])
            state.lambda_distance, state.j_alpha, state.j_phi = lam, c.j_alpha, c.j_phi
            state.root_margin = g.L - 2.0 * g.b * abs(math.cos(c.alpha) * math.sin(c.phi))
            state.reach_margin = 2.0 * g.a - abs(g.L - lam)
            state.monotonic_margin = 1.0 + c.j_phi
            state.singular = bool(c.singular)
            state.speed_saturated = bool(c.speed_saturated)
            state.accel_saturated = bool(c.accel_saturated)
        return msg

    def publish_diagnostics(self):
        self.next_diagnostics = time.monotonic() + _DIAG_PERIOD
        state = self.tracker.state
        self.reported_state = state
        values = dict({'state': state, 'mode': self.p['mode'], 'ticks': self.ticks,
                       'lockstep': self.lockstep, 'drives_armed': self.drives_armed},
                      **self.counters)
        self.diag_pub.publish(diagnostics('controller', state == 'tracking', state, values,
                                          self.get_clock().now()))


def main(argv=None):
    """Run the node on an EventsExecutor; exit 2 with one line on invalid parameters."""
    return run_node(ControllerNode, argv)


if __name__ == '__main__':
    sys.exit(main())
