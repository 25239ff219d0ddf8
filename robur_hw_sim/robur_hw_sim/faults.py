"""Drive supervision: arming, command watchdog, trips to a safe stop, injectable faults.

Evaluated once per control tick on a ``Plant``. Safe states: a disarmed drive HOLDs
its position with the bounded ``hold_current``; a drive that trips is switched OFF
(no current), and a trip or a watchdog timeout disarms all four, so moving again is
an explicit ``arm(True)``. Fault codes are plain ints (``Fault``) whose values match
robur_msgs/DriveStatus FAULT_* (the node maps them by name).
"""
import enum
import math
from dataclasses import dataclass

from robur_hw_sim import supervision
from robur_hw_sim.drive import ACTIVE, HOLD, OFF
from robur_hw_sim.kernel import ENC, LIMITED, MODE, T_CMD, U_CMD, U_HOLD, W_CMD, W_EST
from robur_hw_sim.supervision import ACCEPTED


class Fault(enum.IntEnum):
    NONE = 0
    OVER_TEMPERATURE = 1
    OVER_CURRENT = 2
    WATCHDOG = 3
    STUCK = 4
    UNDER_VOLTAGE = 5
    TRIPPED = 6
    ENCODER = 7


class Injection(enum.IntEnum):
    CLEAR = 0
    ENCODER_NOISE = 1
    ENCODER_DROPOUT = 2
    STUCK = 3
    SUPPLY_SAG = 4
    TRIP = 5


@dataclass(frozen=True)
class FaultParams:
    watchdog_timeout: float = 0.05     # s of sim time without a valid command
    overcurrent_time: float = 0.5      # s at the current limit before tripping
    following_error: float = 0.3       # rad: a rotor this far behind its setpoint ...
    stuck_speed: float = 0.5           # rad/s ... and slower than this (not just saturated) ...
    stuck_time: float = 0.1            # s ... for this long is stuck
    encoder_missed: int = 50           # consecutive missing encoder samples
    min_voltage: float = 12.0          # V, under-voltage trip (3.0 V/cell on 4S)
    # A commanded |u̇| above the drive's clamp (DriveParams.max_speed) × (1 + this) is rejected:
    # robur_control's own limit (max_motor_speed, 80 rad/s) sits above the 60 rad/s clamp, and
    # the drive clamps what lies between.
    speed_margin: float = 0.5

    def validate(self):
        for name in ('watchdog_timeout', 'overcurrent_time', 'following_error', 'stuck_speed',
                     'stuck_time', 'encoder_missed', 'min_voltage', 'speed_margin'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'fault parameter {name} must be finite and > 0, got {value!r}')
        return self


class Supervisor:
    """Arming state and fault logic of the four drives of ``plant``."""

    def __init__(self, plant, params=None):
        self.plant = plant
        self.params = (params or FaultParams()).validate()
        self.armed = False
        self.faults = [Fault.NONE] * 4
        self.tripped = [False] * 4          # injected TRIP still active
        self.last_command = None            # sim time of the last valid command
        self._limited_since = [None] * 4
        self._lagging_since = [None] * 4
        self.watchdog_events = 0
        self.fault_events = 0
        self.supply = plant.params.drive.supply_voltage
        # |u̇| a command may ask of each drive (``out_of_range``)
        self._speed_bounds = [d.max_speed * (1.0 + self.params.speed_margin)
                              for d in plant.drives]
        self._bounds = tuple(self._speed_bounds)     # (the compiled screen's argument)
        # the compiled trip screen's constants (``_quiet``)
        self._quiet_limits = (plant.params.thermal.trip, self.params.following_error,
                              self.params.stuck_speed)

    # -- commands and arming -----------------------------------------------------

    def command(self, setpoints, t):
        """Valid setpoints [(u, u̇, τ_ff)] × 4 stamped t: feed the watchdog, latch if armed."""
        self.last_command = t
        if self.armed:
            for drive, (u, w, tau) in zip(self.plant.drives, setpoints):
                drive.command(u, w, t, tau)

    def screen(self, values, t, command=False):
        """``parse_setpoints`` and ``out_of_range`` at once, compiled, for a command in motor
        order, flat: ``values`` = (u × 4, u̇ × 4, then τ × 4 or none). ``supervision.NON_FINITE``
        (a value is not finite), ``supervision.ACCEPTED``, or the index of the first motor out
        of range (``out_of_range`` names why); None where it does not apply (a plant not
        live, no numba): the caller then takes the Python path. With ``command``, an accepted
        command is also taken at once, as ``command_values`` takes it (one call less)."""
        plant = self.plant
        if not plant.live or supervision.screen is None:
            return None
        verdict = supervision.screen(plant._ds, values, t, self._bounds,
                                     self.params.following_error, command and self.armed)
        if command and verdict == ACCEPTED:
            self.last_command = t
        return verdict

    def command_values(self, values, t):
        """``command`` of the flat ``values`` of ``screen`` (τ 0 without efforts)."""
        if self.armed and not (self.plant.live and supervision.latch is not None):
            self.command(setpoints_of(values), t)
            return
        self.last_command = t
        if self.armed:
            supervision.latch(self.plant._ds, values, t)

    def out_of_range(self, setpoints, t):
        """Why setpoints [(u, u̇, τ)] × 4 at time t are out of range: (motor index, reason) or None.

        Only drives that follow commands (ACTIVE) are checked. Out of range: |u̇| above the
        drive's speed clamp × (1 + ``speed_margin``), or a position step, a u farther than
        ``following_error`` from both the encoder reading and the drive's present target. A
        stuck or current-limited rotor lags its target while the controller's commands stay
        continuous: those commands are accepted, so the STUCK and OVER_CURRENT trips still
        name the cause instead of the watchdog that rejected commands would starve.
        """
        bound = self.params.following_error
        rows = self.plant.supervision_state()[0]
        for k, (row, (u, w, _), too_fast) in enumerate(zip(rows, setpoints, self._speed_bounds)):
            if row[MODE] != ACTIVE:
                continue
            if abs(w) > too_fast:
                speed = self.plant.drives[k].max_speed
                return k, f'|velocity| {abs(w):.6g} rad/s above the drive limit ' \
                          f'{speed:g} rad/s (+{self.params.speed_margin:.0%})'
            enc = row[ENC]
            if abs(u - enc) > bound and abs(u - _target(row, t)) > bound:
                return k, f'position {u:.6g} rad steps more than {bound:g} rad from the ' \
                          f'encoder {enc:.6g} rad'
        return None

    def arm(self, on, t):
        """Arm or disarm; returns (success, message). Arming clears latched faults."""
        drives = self.plant.drives
        if not on:
            self._disarm()
            return True, 'disarmed'
        blocker = self._arm_blocker()
        if blocker:
            return False, blocker
        self.faults = [Fault.NONE] * 4
        self._limited_since = [None] * 4
        self._lagging_since = [None] * 4
        for k, drive in enumerate(drives):
            # Start from where the rotor is: no jump to a stale setpoint.
            drive.command(drive.enc, 0.0, t)
            drive.set_mode(ACTIVE)
        self.last_command = t
        self.armed = True
        return True, 'armed'

    def _arm_blocker(self):
        p = self.plant
        hot = [k for k in range(4) if p.temperature[k] > p.params.thermal.reset]
        if hot:
            return f'motor_{hot[0] + 1} winding at {p.temperature[hot[0]]:.1f} °C, above the ' \
                   f're-arm limit {p.params.thermal.reset:g} °C'
        if any(self.tripped):
            return f'motor_{self.tripped.index(True) + 1} is tripped (clear the injected fault)'
        if any(s is not None for s in p.stuck):
            return 'a motor is stuck (clear the injected fault)'
        if self.supply < self.params.min_voltage:
            return f'supply {self.supply:.2f} V below the minimum {self.params.min_voltage:g} V'
        return ''

    def _disarm(self):
        self.armed = False
        for drive in self.plant.drives:
            if drive.mode != OFF:
                drive.set_mode(HOLD)

    def _trip(self, k, fault):
        """Safe stop: drive k torque off with its fault code; the others hold."""
        if self.faults[k] == Fault.NONE:
            self.fault_events += 1
        self.faults[k] = fault
        self.plant.drives[k].set_mode(OFF)
        self._disarm()

    # -- injection ---------------------------------------------------------------

    def inject(self, k, kind, value):
        """Inject (or CLEAR) a fault on motor k (0..3); returns (success, message)."""
        kind = Injection(kind)
        drive = self.plant.drives[k]
        if kind == Injection.CLEAR:
            drive.noise = drive.dropout = 0.0
            self.plant.set_stuck(k, False)
            self.tripped[k] = False
            if drive.mode == OFF:
                drive.set_mode(HOLD)
        elif kind == Injection.ENCODER_NOISE:
            if not (math.isfinite(value) and value >= 0.0):
                return False, 'encoder noise must be a finite standard deviation ≥ 0 rad'
            drive.noise = value
        elif kind == Injection.ENCODER_DROPOUT:
            if not (0.0 <= value <= 1.0):
                return False, 'encoder dropout must be a probability in [0, 1]'
            drive.dropout = value
        elif kind == Injection.STUCK:
            self.plant.set_stuck(k, True)
        elif kind == Injection.SUPPLY_SAG:
            if not (math.isfinite(value) and value >= 0.0):
                return False, 'supply voltage must be finite and ≥ 0 V'
            self.supply = value
            for d in self.plant.drives:
                d.bus = value
        elif kind == Injection.TRIP:
            self.tripped[k] = True
            self._trip(k, Fault.TRIPPED)
        return True, f'{kind.name.lower()} on motor_{k + 1}'

    # -- per-tick checks ---------------------------------------------------------

    def check(self, t):
        """Run the watchdog and trip checks at sim time t (once per control tick)."""
        p = self.params
        plant = self.plant
        if self.armed and (self.last_command is None or t - self.last_command > p.watchdog_timeout):
            self.watchdog_events += 1
            self.faults = [f or Fault.WATCHDOG for f in self.faults]
            self._disarm()
        if self.supply < p.min_voltage:
            for k in range(4):
                if self.faults[k] != Fault.UNDER_VOLTAGE:
                    self._trip(k, Fault.UNDER_VOLTAGE)
        limited_since, lagging_since = self._limited_since, self._lagging_since
        if limited_since == _UNTIMED and lagging_since == _UNTIMED and self._quiet(t):
            return      # (the usual tick: no condition holds, none was holding)
        trip, bound, slow = self._quiet_limits
        rows, temperature = plant.supervision_state()
        for k, drive in enumerate(plant.drives):
            row = rows[k]
            mode = row[MODE]
            if mode == OFF:
                continue
            active = mode == ACTIVE
            if temperature[k] >= trip:
                self._trip(k, Fault.OVER_TEMPERATURE)
            elif drive.missed >= p.encoder_missed:
                self._trip(k, Fault.ENCODER)
            # A holding drive is bounded on purpose (hold_current): a load beyond it back-drives
            # the linkage to where it carries the load itself, and the thermal trip still holds.
            # (``_held`` only where a condition holds or has held: it changes nothing otherwise.)
            elif (row[LIMITED] and active or limited_since[k] is not None) and self._held(
                    limited_since, k, row[LIMITED] and active, t, p.overcurrent_time):
                self._trip(k, Fault.OVER_CURRENT)
            else:
                # lagging: the encoder far from the target (``_target``), and slow
                lagging = (active and abs(row[U_CMD] + row[W_CMD] * (t - row[T_CMD]) - row[ENC])
                           > bound and abs(row[W_EST]) < slow)
                if not ((lagging or lagging_since[k] is not None)
                        and self._held(lagging_since, k, lagging, t, p.stuck_time)):
                    continue
                self._trip(k, Fault.STUCK)
            rows, temperature = plant.supervision_state()   # a trip changed the drives' modes

    def _quiet(self, t):
        """True if the trip checks have nothing to do at t (``supervision.quiet`` on a live
        plant, no encoder ``encoder_missed`` samples in a row); False: the checks run."""
        plant = self.plant
        if not plant.live or supervision.quiet is None:
            return False
        missed = self.params.encoder_missed
        d0, d1, d2, d3 = plant.drives
        if d0.missed >= missed or d1.missed >= missed or d2.missed >= missed \
                or d3.missed >= missed:
            return False
        return supervision.quiet(plant._ds, plant._s, t, *self._quiet_limits)

    @staticmethod
    def _held(since, k, condition, t, duration):
        """True once ``condition`` has held continuously for ``duration`` (s)."""
        if not condition:
            since[k] = None
            return False
        if since[k] is None:
            since[k] = t
        return t - since[k] >= duration


_UNTIMED = [None] * 4     # ``_limited_since``, ``_lagging_since``: no condition holding


def setpoints_of(values):
    """[(u, u̇, τ)] × 4 of the flat ``values`` of ``Supervisor.screen``."""
    return list(zip(values[:4], values[4:8], values[8:] or (0.0,) * 4))


def _target(row, t):
    """The position a drive (its ``Plant.supervision_state`` row) is told to be at, time t:
    its setpoint extrapolated, or the hold."""
    if row[MODE] == ACTIVE:
        return row[U_CMD] + row[W_CMD] * (t - row[T_CMD])
    return row[U_HOLD]
