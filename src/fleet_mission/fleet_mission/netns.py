"""Two "machines" on one host: Linux network namespaces joined by a veth pair.

``VethLink`` creates two network namespaces, a veth pair with one end in each, an address of its
own on each end, ``lo`` up in each and a multicast route over the veth (a namespace has no default
route; Fast DDS discovery sends to 239.255.0.1, as over a LAN). Neither end is in the host's
own network: processes in one namespace reach the other only through the veth, so a fleet split
this way talks over a network as it would between a topside computer and the vehicles.
``in_namespace`` prefixes a command with ``ip netns exec``, which execs it: the process id is the
node's own, so ``ProcessGroup`` signals reach it.

Plain subprocess calls of iproute2 (ROS-free). Needs root (CAP_SYS_ADMIN and CAP_NET_ADMIN);
``NetnsUnavailable`` carries the system's own error when namespaces cannot be created.
"""
from __future__ import annotations

import dataclasses
import json
import os
import shutil
import subprocess
from pathlib import Path
from typing import Dict, List, Sequence, Tuple

#: Where ``ip netns`` keeps the named namespaces (a bind mount of each one's /proc/<pid>/ns/net).
NETNS_DIR = Path('/run/netns')
#: Addresses of the two ends: a subnet of their own, never seen by the host's network.
DEFAULT_ADDRESSES = ('10.77.0.1/24', '10.77.0.2/24')
MULTICAST_NET = '224.0.0.0/4'


class IpCommandFailed(RuntimeError):
    """An ``ip`` command failed; the message has the command and the system's error."""


class NetnsUnavailable(RuntimeError):
    """Network namespaces cannot be created here (no ``ip``, not root, no veth in the kernel)."""


def in_namespace(namespace: str, argv: Sequence[str]) -> List[str]:
    """``argv`` run inside the named network namespace."""
    return ['ip', 'netns', 'exec', namespace, *argv]


@dataclasses.dataclass(frozen=True)
class LinkEnd:
    namespace: str
    device: str
    address: str            # with its prefix length, e.g. 10.77.0.1/24

    @property
    def ip(self) -> str:
        return self.address.split('/')[0]


class VethLink:
    """Two namespaces ``<prefix>-a`` and ``<prefix>-b`` joined by a veth pair; ``close`` removes them."""

    def __init__(self, prefix: str, addresses: Tuple[str, str] = DEFAULT_ADDRESSES):
        self.ends = (LinkEnd(f'{prefix}-a', 'veth-a', addresses[0]), LinkEnd(f'{prefix}-b', 'veth-b', addresses[1]))
        self._created: List[str] = []

    def create(self) -> 'VethLink':
        """Namespaces, veth, addresses, routes; ``NetnsUnavailable`` (and nothing left) if that fails."""
        if shutil.which('ip') is None:
            raise NetnsUnavailable('the ip command (iproute2) is not installed')
        a, b = self.ends
        try:
            for end in self.ends:
                _ip('netns', 'add', end.namespace)
                self._created.append(end.namespace)
            _ip('link', 'add', a.device, 'netns', a.namespace, 'type', 'veth',
                'peer', 'name', b.device, 'netns', b.namespace)
            for end in self.ends:
                for args in (('link', 'set', 'lo', 'up'), ('addr', 'add', end.address, 'dev', end.device),
                             ('link', 'set', end.device, 'up'), ('route', 'add', MULTICAST_NET, 'dev', end.device)):
                    _ip('-n', end.namespace, *args)
        except (IpCommandFailed, OSError) as err:
            self.close()
            raise NetnsUnavailable(str(err)) from err
        return self

    def close(self) -> None:
        """Remove the namespaces (the veth goes with them once no process is left inside)."""
        while self._created:
            subprocess.run(['ip', 'netns', 'del', self._created.pop()], capture_output=True, timeout=30)

    def statistics(self, end: LinkEnd) -> Dict[str, int]:
        """{'rx_bytes', 'rx_packets', 'tx_bytes', 'tx_packets'} of the veth end, as the kernel counts them."""
        shown = json.loads(_ip('-n', end.namespace, '-j', '-s', 'link', 'show', 'dev', end.device))[0]['stats64']
        return {f'{way}_{what}': shown[way][what] for way in ('rx', 'tx') for what in ('bytes', 'packets')}

    @staticmethod
    def holds(end: LinkEnd, pid: int) -> bool:
        """Whether process ``pid`` runs in ``end``'s network namespace."""
        try:
            return os.stat(f'/proc/{pid}/ns/net').st_ino == os.stat(NETNS_DIR / end.namespace).st_ino
        except OSError:
            return False

    def __enter__(self) -> 'VethLink':
        return self.create()

    def __exit__(self, *exc) -> None:
        self.close()


def _ip(*args: str) -> str:
    """``ip args``; its output, or ``IpCommandFailed`` with the command and the system's error."""
    done = subprocess.run(['ip', *args], capture_output=True, text=True, timeout=30)
    if done.returncode != 0:
        raise IpCommandFailed(f"'ip {' '.join(args)}' failed: {done.stderr.strip() or done.returncode}")
    return done.stdout
