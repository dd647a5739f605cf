"""Start ROS 2 nodes as real OS processes, watch them, and stop every one of them.

ROS-free: this is plain subprocess management. ``ros2 launch`` is not available
from the PyPI wheels, so the mission orchestrator and the integration tests use
this module to start nodes exactly as ``ros2 run`` would (the installed
executable under ``install/<pkg>/lib/<pkg>/``) with ``--ros-args``.

Isolation: every mission (and every test) gets a ROS domain id of its own,
reserved with a lock file so that concurrent missions on one machine never share
a DDS graph. A local mission (the default) binds DDS to the loopback interface
(``dds/loopback_only.xml``); a multi-host one uses subnet discovery (see
``ros_environment``).
"""
from __future__ import annotations

import dataclasses
import fcntl
import os
import random
import shutil
import signal
import subprocess
import time
from pathlib import Path
from typing import Dict, List, Optional, Sequence

# Fast DDS maps domain ids to UDP ports; 0..101 is the range ROS 2 documents as
# safe on Linux alongside ephemeral ports. 0 is the default everyone uses: skip it.
DOMAIN_ID_RANGE = range(1, 102)
_LOCK_DIR = Path(os.environ.get('AUV_FLEET_LOCK_DIR', '/tmp/auv-fleet-domains'))
#: Fast DDS profile of local missions: every socket on 127.0.0.1 (UDP) or shared memory, unicast discovery.
LOOPBACK_PROFILE = Path(__file__).resolve().parent / 'dds' / 'loopback_only.xml'
#: Fast DDS profile of a fleet split across machines when shared memory must be off: UDPv4 only.
UDP_ONLY_PROFILE = Path(__file__).resolve().parent / 'dds' / 'udp_only.xml'
#: 'local': this host only, sockets on the loopback interface; 'multi-host': subnet discovery.
NETWORK_MODES = ('local', 'multi-host')
PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')  # Fast DDS 2.x, 3.x
_FAST_DDS_RMWS = ('', 'rmw_fastrtps_cpp', 'rmw_fastrtps_dynamic_cpp')


class DomainReservation:
    """An exclusively held ROS domain id (released on close or process exit)."""

    def __init__(self, domain_id: int, lock_file):
        self.domain_id = domain_id
        self._lock_file = lock_file

    def close(self) -> None:
        if self._lock_file is not None:
            fcntl.flock(self._lock_file, fcntl.LOCK_UN)
            self._lock_file.close()
            self._lock_file = None

    def __enter__(self) -> 'DomainReservation':
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def reserve_domain_id(preferred: Optional[int] = None) -> DomainReservation:
    """Reserve a free ROS domain id on this machine (flock on a per-id file)."""
    _LOCK_DIR.mkdir(parents=True, exist_ok=True)
    candidates = list(DOMAIN_ID_RANGE)
    random.shuffle(candidates)
    if preferred is not None:
        candidates = [preferred]
    for domain_id in candidates:
        lock_file = open(_LOCK_DIR / f'domain-{domain_id}.lock', 'w')
        try:
            fcntl.flock(lock_file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            lock_file.close()
            continue
        return DomainReservation(domain_id, lock_file)
    raise RuntimeError(
        f'no free ROS domain id in {DOMAIN_ID_RANGE.start}..{DOMAIN_ID_RANGE.stop - 1}'
        + (f' (asked for {preferred})' if preferred is not None else ''))


def ros_environment(domain_id: int, localhost_only: bool = True,
                    base: Optional[Dict[str, str]] = None) -> Dict[str, str]:
    """The environment for nodes of one isolated graph (network mode: ``network_environment``)."""
    env = network_environment(dict(os.environ if base is None else base), localhost_only)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['PYTHONUNBUFFERED'] = '1'
    # One node per process: keep each process on one BLAS thread (2-core machine).
    env.setdefault('OMP_NUM_THREADS', '1')
    env.setdefault('OPENBLAS_NUM_THREADS', '1')
    return env


def network_environment(env: Dict[str, str], localhost_only: bool = True) -> Dict[str, str]:
    """``env`` with the DDS network mode of a mission set.

    ``localhost_only`` (a local mission): with Fast DDS, the loopback profile and
    ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT``. (``LOCALHOST`` alone keeps discovery on the
    host but rmw_fastrtps then adds a UDP transport on every interface, so each node still has
    sockets on the machine's external addresses; with a profile of ours it adds that transport
    next to ours.) With another RMW: ``LOCALHOST``. Otherwise (multi-host): ``SUBNET``, with
    the caller's own Fast DDS profile file if it sets one (e.g. an interface allowlist of the
    vehicles' network).
    """
    env = dict(env)
    env.pop('ROS_LOCALHOST_ONLY', None)  # deprecated in Jazzy; the range below wins
    if not localhost_only:
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'
    elif env.get('RMW_IMPLEMENTATION', '') in _FAST_DDS_RMWS:
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SYSTEM_DEFAULT'
        env.update({variable: str(LOOPBACK_PROFILE) for variable in PROFILE_VARIABLES})
    else:
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return env


def find_executable(package: str, executable: str) -> str:
    """Resolve ``package executable`` the way ``ros2 run`` does (ament prefixes)."""
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if not prefix:
            continue
        candidate = Path(prefix) / 'lib' / package / executable
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return str(candidate)
    raise FileNotFoundError(
        f"executable '{executable}' of package '{package}' not found under any "
        f"AMENT_PREFIX_PATH prefix (is install/setup.bash sourced and the workspace built?)")


@dataclasses.dataclass
class ManagedProcess:
    name: str
    argv: List[str]
    log_path: Path
    popen: subprocess.Popen

    def poll(self) -> Optional[int]:
        return self.popen.poll()

    @property
    def pid(self) -> int:
        return self.popen.pid

    def cpu_time_s(self) -> Optional[float]:
        """User + system CPU seconds of the process so far (Linux /proc), None if gone."""
        try:
            fields = Path(f'/proc/{self.pid}/stat').read_text().rsplit(')', 1)[1].split()
        except (OSError, IndexError):
            return None
        ticks = os.sysconf('SC_CLK_TCK')
        return (int(fields[11]) + int(fields[12])) / ticks

    def log_tail(self, lines: int = 20) -> str:
        try:
            text = self.log_path.read_text(errors='replace')
        except OSError:
            return ''
        return '\n'.join(text.splitlines()[-lines:])


def describe_exit(code: int) -> str:
    if code < 0:
        try:
            return f'killed by {signal.Signals(-code).name}'
        except ValueError:
            return f'killed by signal {-code}'
    return f'exited with code {code}'


class ProcessGroup:
    """Processes of one graph: started with logs to files, always stopped.

    Use as a context manager; every process is stopped on exit, even on errors.
    """

    def __init__(self, log_dir: Path, env: Dict[str, str]):
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.env = env
        self.processes: List[ManagedProcess] = []

    def start(self, name: str, argv: Sequence[str], extra_env: Optional[Dict[str, str]] = None
              ) -> ManagedProcess:
        log_path = self.log_dir / f'{name}.log'
        log_file = open(log_path, 'ab')
        env = dict(self.env)
        if extra_env:
            env.update(extra_env)
        popen = subprocess.Popen(
            list(argv), stdout=log_file, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
            env=env, start_new_session=True)  # own process group: signals reach children
        log_file.close()
        proc = ManagedProcess(name, list(argv), log_path, popen)
        self.processes.append(proc)
        return proc

    def start_node(self, name: str, package: str, executable: str, ros_args: Sequence[str] = (),
                   args: Sequence[str] = (), prefix: Sequence[str] = (),
                   extra_env: Optional[Dict[str, str]] = None) -> ManagedProcess:
        """``prefix``: a command that runs the node, e.g. ``fleet_mission.netns.in_namespace(ns, [])``."""
        argv = [*prefix, find_executable(package, executable), *args]
        if ros_args:
            argv += ['--ros-args', *ros_args]
        return self.start(name, argv, extra_env)

    def first_dead(self) -> Optional[ManagedProcess]:
        for proc in self.processes:
            if proc.poll() is not None:
                return proc
        return None

    def stop(self, proc: ManagedProcess, timeout_s: float = 5.0) -> Optional[int]:
        """SIGINT (like Ctrl-C), then SIGTERM, then SIGKILL to the process group."""
        for sig, wait_s in ((signal.SIGINT, timeout_s), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
            if proc.poll() is not None:
                break
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                proc.popen.wait(wait_s)
            except subprocess.TimeoutExpired:
                continue
        return proc.poll()

    def stop_all(self, timeout_s: float = 5.0) -> None:
        # Signal everyone first so they shut down in parallel, then wait.
        for proc in self.processes:
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + timeout_s
        for proc in self.processes:
            remaining = max(0.1, deadline - time.monotonic())
            try:
                proc.popen.wait(remaining)
            except subprocess.TimeoutExpired:
                self.stop(proc, timeout_s=0.5)

    def __enter__(self) -> 'ProcessGroup':
        return self

    def __exit__(self, *exc) -> None:
        self.stop_all()


def which(name: str) -> Optional[str]:
    return shutil.which(name)
