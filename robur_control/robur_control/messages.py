"""Message ⇄ plain-array translation for the trajectory window and the motor commands (no rclpy)."""
import numpy as np
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from robur_control.window import JOINTS, NS, Window, validate, wire_offsets, wire_time

MOTORS = ('motor_1', 'motor_2', 'motor_3', 'motor_4')


def stamp(t_ns):
    return Time(sec=int(t_ns // NS), nanosec=int(t_ns % NS))


def stamp_ns(msg_stamp):
    return msg_stamp.sec * NS + msg_stamp.nanosec


def window_to_msg(window):
    """JointTrajectory of a Window: header stamp = window start, joints ``JOINTS``."""
    msg = JointTrajectory()
    msg.header.stamp = stamp(window.start_ns)
    msg.joint_names = list(JOINTS)
    pos, vel, acc = (x.T.tolist() for x in (window.positions, window.velocities,
                                            window.accelerations))
    points = []
    for i, offset in enumerate(wire_offsets(window)):
        points.append(JointTrajectoryPoint(
            positions=pos[i], velocities=vel[i], accelerations=acc[i],
            time_from_start=Duration(sec=offset // NS, nanosec=offset % NS)))
    msg.points = points
    return msg


def window_from_msg(msg):
    """(Window, None, None) or (None, code, reason) for a received JointTrajectory."""
    points = msg.points
    times = [wire_time(p.time_from_start.sec, p.time_from_start.nanosec) for p in points]
    positions = [p.positions for p in points]
    velocities = [p.velocities for p in points]
    accelerations = [p.accelerations for p in points]
    return window_from_points(stamp_ns(msg.header.stamp), msg.joint_names, times, positions,
                              velocities, accelerations)


def window_from_points(start_ns, joint_names, times, positions, velocities, accelerations):
    """``window_from_msg`` of a trajectory's fields: a row per point (sequences, or one
    (points, joints) array per kind as ``robur_control.wire.read_trajectory`` gives them)."""
    code, reason, order = validate(joint_names, times, positions, velocities, accelerations)
    if code is not None:
        return None, code, reason

    def columns(rows):
        if isinstance(rows, np.ndarray):
            return rows[:, order].T
        return [[row[j] for row in rows] for j in order] if rows and len(rows[0]) else None

    return (Window(start_ns, times, columns(positions), columns(velocities),
                   columns(accelerations)), None, None)


def motor_command(t_ns, positions, velocities):
    msg = JointState()
    msg.header.stamp = stamp(t_ns)
    msg.name = list(MOTORS)
    msg.position = positions
    msg.velocity = velocities
    return msg


def diagnostics(name, ok, message, values, now):
    """DiagnosticArray with one status ``name`` (OK or WARN) and ``values`` as strings."""
    status = DiagnosticStatus(level=DiagnosticStatus.OK if ok else DiagnosticStatus.WARN,
                              name=name, message=message, hardware_id='robur')
    status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
    msg = DiagnosticArray(status=[status])
    msg.header.stamp = now.to_msg()
    return msg
