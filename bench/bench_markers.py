"""What /wing/markers costs the closed loop: its real-time factor with and without wing_markers.

Run by ``make bench``; about 40 s on a quiet machine. The closed loop of ``bench_hw_sim``
(generator + controller + hw_sim in lockstep on one EventsExecutor, drives armed) runs ``TICKS``
ticks ``PAIRS`` times with the wing_markers node and as often without, alternating in one
process so the shared machine's load falls on both alike. Figures: the best real-time factor of
each set and the least CPU time of the process per tick (all its threads, DDS included), the
best since load only ever slows a run (target: markers on cost < 5 %); the CPU time of the
wing_markers node's own callbacks per tick; and the marker writer alone (µs per MarkerArray)
beside building and serialising the plain message.
"""
import statistics
import time

import rclpy
from bench_hw_sim import LOCKSTEP_WALL, spin_until
from benchlib import machine, report
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from robur_kinematics import DEFAULT_GEOMETRY

from robur_control.controller_node import ControllerNode
from robur_control.generator_node import TrajectoryGeneratorNode
from robur_control.markers import MarkerWriter, Scene, build
from robur_control.markers_node import WingMarkersNode
from robur_hw_sim.node import HwSimNode

PAIRS = 5
TICKS = 3000


def _timed_callback(own):
    """WingMarkersNode's subscription callback, adding its thread CPU time to own[0] (ns; CPU
    time, so that another process preempting the callback does not count)."""
    on_raw = WingMarkersNode._on_raw

    def timed(self, data):
        t = time.thread_time_ns()
        on_raw(self, data)
        own[0] += time.thread_time_ns() - t
    return timed


def closed_loop_rtf(markers: bool):
    """(sim s per wall s, CPU µs per tick, markers drawn, ticks, µs per tick in the markers
    node's callback) of one closed-loop run."""
    context = rclpy.Context()
    rclpy.init(context=context)
    executor = EventsExecutor(context=context)
    sim_param = [Parameter('use_sim_time', value=True)]
    # Armed by hw_sim itself at t = 0.2 s (``arm_time``), which starts the launch ramp.
    nodes = [HwSimNode(context=context, parameter_overrides=[Parameter('arm_time', value=0.2)]),
             TrajectoryGeneratorNode(context=context, parameter_overrides=sim_param),
             ControllerNode(context=context, parameter_overrides=sim_param)]
    own = [0]
    if markers:
        plain, WingMarkersNode._on_raw = WingMarkersNode._on_raw, _timed_callback(own)
        try:   # no clock: it runs on its input's stamps
            nodes.append(WingMarkersNode(context=context))
        finally:
            WingMarkersNode._on_raw = plain
    sim = nodes[0]
    for n in nodes:
        executor.add_node(n)
    spin_until(executor, lambda: sim.tick >= 300, 10.0)
    t0, k0, cpu0 = time.perf_counter_ns(), sim.tick, time.process_time_ns()
    own[0] = 0
    drawn0 = nodes[3].published if markers else 0
    spin_until(executor, lambda: sim.tick - k0 >= TICKS, 10 * LOCKSTEP_WALL)
    ticks, wall = sim.tick - k0, time.perf_counter_ns() - t0
    cpu = time.process_time_ns() - cpu0
    drawn = (nodes[3].published - drawn0) if markers else 0
    executor.shutdown(timeout_sec=1.0)
    for n in nodes:
        n.destroy_node()
    context.try_shutdown()
    return ticks * 1e6 / wall, cpu / ticks / 1e3, drawn, ticks, own[0] / ticks / 1e3


def writer_us(n=2000):
    """µs per marker message: the template writer, and build + serialise_message."""
    scene = Scene(DEFAULT_GEOMETRY)
    writer = MarkerWriter(scene)
    t = time.perf_counter()
    for k in range(n):
        writer.write(k * 20_000_000, (0.001 * k, 0.5), (0.002 * k, 0.2))
    fast = (time.perf_counter() - t) / n * 1e6
    t = time.perf_counter()
    for k in range(n // 10):
        serialize_message(build(scene, k * 20_000_000, (0.001 * k, 0.5), (0.002 * k, 0.2)))
    plain = (time.perf_counter() - t) / (n // 10) * 1e6
    return fast, plain


def main():
    print(f'bench_markers on {machine()}')
    runs = {True: [], False: []}
    for _ in range(PAIRS):
        for markers in (False, True):
            runs[markers].append(closed_loop_rtf(markers))
    rtf_on, rtf_off = (max(r[0] for r in runs[m]) for m in (True, False))
    cpu_on, cpu_off = (min(r[1] for r in runs[m]) for m in (True, False))
    own = statistics.median(r[4] for r in runs[True])
    drawn = sum(r[2] for r in runs[True]) / sum(r[3] for r in runs[True])
    fast, plain = writer_us()
    rows = [
        (f'closed loop RTF with wing_markers (best of {PAIRS})', f'{rtf_on:.2f}x',
         'the same loop without it', f'{rtf_off:.2f}x', f'{rtf_on / rtf_off:.3f}',
         '>= 0.95 (cost < 5 %)'),
        (f'closed loop CPU µs per tick with wing_markers (least of {PAIRS})', f'{cpu_on:.0f}',
         'the same loop without it', f'{cpu_off:.0f}', f'{cpu_on / cpu_off:.3f}',
         '<= 1.05 (cost < 5 %)'),
        ('closed loop runs, RTF on / off', ' '.join(f'{r[0]:.2f}' for r in runs[True]), '',
         ' '.join(f'{r[0]:.2f}' for r in runs[False]), '', ''),
        ('closed loop runs, CPU µs per tick on / off',
         ' '.join(f'{r[1]:.0f}' for r in runs[True]), '',
         ' '.join(f'{r[1]:.0f}' for r in runs[False]), '', ''),
        ('wing_markers callbacks, CPU µs per tick (median)', f'{own:.1f}',
         'CPU per tick without it', f'{cpu_off:.0f}', f'{own / cpu_off:.3f}', '< 0.05'),
        ('markers drawn per 1000 ticks', f'{1000 * drawn:.1f}', '', '', '',
         '50 (50 Hz of sim time)'),
        ('MarkerArray, template writer, µs per message', f'{fast:.1f}',
         'build + serialize_message', f'{plain:.1f}', f'{plain / fast:.1f}x', ''),
    ]
    report('markers', rows)


if __name__ == '__main__':
    main()
