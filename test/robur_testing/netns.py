"""Two test hosts on one machine: network namespaces joined by a veth pair.

Each host gets its own network stack (only ``lo`` and one end of the veth, no
route anywhere else) and, when commands run through :meth:`Host.popen`, its own
private ``/dev/shm``, so DDS cannot shortcut through shared memory: whatever
the two hosts exchange crosses the veth link, as between two machines.
"""
import os
import shutil
import subprocess
from dataclasses import dataclass


class NetnsUnavailable(RuntimeError):
    """The machine cannot create the test hosts (not root, no iproute2, no netns)."""


def _ip(*args: str) -> str:
    result = subprocess.run(['ip', *args], capture_output=True, text=True)
    if result.returncode != 0:
        raise NetnsUnavailable(f"'ip {' '.join(args)}' failed: {result.stderr.strip()}")
    return result.stdout


@dataclass
class Host:
    namespace: str
    interface: str
    address: str

    def popen(self, argv, env, **kwargs) -> subprocess.Popen:
        """Start ``argv`` inside this host, with a private /dev/shm."""
        script = 'mount -t tmpfs tmpfs /dev/shm && exec "$@"'
        return subprocess.Popen(
            ['ip', 'netns', 'exec', self.namespace, 'unshare', '--mount', '--propagation', 'private',
             'sh', '-c', script, 'sh', *argv], env=env, **kwargs)

    def link_bytes(self) -> tuple:
        """(rx_bytes, tx_bytes) counted on this host's end of the veth."""
        base = f'/sys/class/net/{self.interface}/statistics'
        out = subprocess.run(['ip', 'netns', 'exec', self.namespace, 'cat', f'{base}/rx_bytes',
                              f'{base}/tx_bytes'], capture_output=True, text=True, check=True)
        rx, tx = out.stdout.split()
        return int(rx), int(tx)

    def interfaces(self) -> list:
        out = _ip('-n', self.namespace, '-o', 'link', 'show')
        return sorted(line.split(':')[1].strip().split('@')[0] for line in out.splitlines())

    def routes(self) -> list:
        return [r for r in _ip('-n', self.namespace, 'route', 'show').splitlines() if r.strip()]


class TwoHosts:
    """Context manager: creates hosts ``a`` and ``b`` on a /24 link, removes them on exit."""

    def __init__(self, tag: str, subnet: str = '10.203.7'):
        if os.geteuid() != 0:
            raise NetnsUnavailable('creating network namespaces needs root')
        for tool in ('ip', 'unshare'):
            if shutil.which(tool) is None:
                raise NetnsUnavailable(f'{tool!r} not found (install iproute2 / util-linux)')
        self.a = Host(f'robur_{tag}_a', f'rv{tag}a', f'{subnet}.1')
        self.b = Host(f'robur_{tag}_b', f'rv{tag}b', f'{subnet}.2')

    def __enter__(self):
        try:
            for host in (self.a, self.b):
                _ip('netns', 'add', host.namespace)
            _ip('link', 'add', self.a.interface, 'type', 'veth', 'peer', 'name', self.b.interface)
            for host in (self.a, self.b):
                _ip('link', 'set', host.interface, 'netns', host.namespace)
                _ip('-n', host.namespace, 'addr', 'add', f'{host.address}/24', 'dev', host.interface)
                _ip('-n', host.namespace, 'link', 'set', host.interface, 'up')
                _ip('-n', host.namespace, 'link', 'set', 'lo', 'up')
        except NetnsUnavailable:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc):
        for host in (self.a, self.b):
            subprocess.run(['ip', 'netns', 'del', host.namespace], capture_output=True)
