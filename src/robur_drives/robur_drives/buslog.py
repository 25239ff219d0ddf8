"""Every frame on a python-can bus, from a bus of its own: how the tests and the bench watch
the traffic between the bridge and the drives (the ``virtual`` interface delivers each frame
to every other bus on its channel)."""
import threading

import can


class BusLog(can.Listener):
    """(wall time, COB-ID, bytes) of every frame on ``channel``, in arrival order."""

    def __init__(self, channel, interface='virtual'):
        self.frames = []
        self.lock = threading.Lock()
        self.bus = can.Bus(interface=interface, channel=channel)
        self.notifier = can.Notifier(self.bus, [self], timeout=0.01)

    def on_message_received(self, msg):
        with self.lock:
            self.frames.append((msg.timestamp, msg.arbitration_id, bytes(msg.data)))

    def close(self):
        self.notifier.stop()
        self.bus.shutdown()
