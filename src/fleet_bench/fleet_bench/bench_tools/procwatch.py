"""Watch the process tree of a running command from outside (Linux /proc only).

Used by the bench around ``fleet_mission run``: it names the node processes, reads their CPU
time (utime + stime) while they run, takes snapshots at moments the caller chooses (e.g. when
the simulator's log says it started and when it says it reached the end time), reads the
ROS_DOMAIN_ID the mission reserved from a child's environment, and accounts the CPU time the
rest of the machine used meanwhile (so a run disturbed by other work is visible).
"""
from __future__ import annotations

import os
import threading
import time
from pathlib import Path
from typing import Callable, Dict, List, Optional, Set

CLK_TCK = os.sysconf('SC_CLK_TCK')


def machine_busy_s() -> float:
    """CPU seconds all cores spent non-idle since boot (/proc/stat, user..steal, no guest)."""
    with open('/proc/stat') as fh:
        parts = fh.readline().split()
    user, nice, system, idle, iowait, irq, softirq, steal = (int(x) for x in parts[1:9])
    return (user + nice + system + irq + softirq + steal) / CLK_TCK


def cpu_s(pid: int) -> Optional[float]:
    """utime + stime of one process [s], None if it is gone."""
    try:
        with open(f'/proc/{pid}/stat') as fh:
            text = fh.read()
    except OSError:
        return None
    fields = text[text.rindex(')') + 2:].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def children(pid: int) -> List[int]:
    try:
        with open(f'/proc/{pid}/task/{pid}/children') as fh:
            return [int(x) for x in fh.read().split()]
    except OSError:
        pass
    out = []   # kernels without the children file: scan /proc
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            try:
                with open(f'/proc/{entry}/stat') as fh:
                    text = fh.read()
                if int(text[text.rindex(')') + 2:].split()[1]) == pid:
                    out.append(int(entry))
            except (OSError, ValueError, IndexError):
                continue
    return out


def descendants(pid: int) -> List[int]:
    out, todo = [], [pid]
    while todo:
        for child in children(todo.pop()):
            out.append(child)
            todo.append(child)
    return out


def cmdline(pid: int) -> List[str]:
    try:
        with open(f'/proc/{pid}/cmdline', 'rb') as fh:
            return [a.decode(errors='replace') for a in fh.read().split(b'\0') if a]
    except OSError:
        return []


def environ_value(pid: int, key: str) -> Optional[str]:
    try:
        with open(f'/proc/{pid}/environ', 'rb') as fh:
            for item in fh.read().split(b'\0'):
                k, _, v = item.partition(b'=')
                if k.decode(errors='replace') == key:
                    return v.decode(errors='replace')
    except OSError:
        pass
    return None


def label(argv: List[str]) -> str:
    """A short name for a node process from its command line."""
    if not argv:
        return '?'
    if '-m' in argv:
        module = argv[argv.index('-m') + 1] if argv.index('-m') + 1 < len(argv) else '?'
        name = module.rsplit('.', 1)[-1]
    else:
        script = argv[1] if len(argv) > 1 and argv[0].split('/')[-1].startswith('python') else argv[0]
        name = script.rsplit('/', 1)[-1]
    for a in argv:
        if a.startswith('__ns:='):
            name += ' ' + a[len('__ns:='):].strip('/')
    if '--vehicles' in argv:
        k = argv.index('--vehicles') + 1
        names = []
        while k < len(argv) and not argv[k].startswith('-'):
            names.append(argv[k])
            k += 1
        if names:
            name += f' {names[0]}..{names[-1]} ({len(names)})'
    return name


class TreeWatcher:
    """Polls the descendants of ``root_pid`` in a thread; see the module docstring."""

    def __init__(self, root_pid: int, period_s: float = 0.25,
                 triggers: Optional[Dict[str, Callable[[], bool]]] = None,
                 on_domain: Optional[Callable[[int], None]] = None):
        self.root_pid = root_pid
        self.period_s = period_s
        self.triggers = dict(triggers or {})
        self.on_domain = on_domain
        self.labels: Dict[int, str] = {}
        self.root_argv: Optional[List[str]] = None
        self.forked: Set[int] = set()          # children not exec'd yet when last looked at
        self.last_cpu: Dict[int, float] = {}
        self.snapshots: Dict[str, dict] = {}
        self.domain_id: Optional[int] = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> 'TreeWatcher':
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5.0)

    def _poll(self) -> None:
        if self.root_argv is None:
            self.root_argv = cmdline(self.root_pid) or []
        for pid in descendants(self.root_pid):
            # A child seen between fork and exec still has its parent's command line and
            # environment (a grouped controller process was once named after fleet_mission):
            # look again until it runs a program of its own.
            if pid not in self.labels or pid in self.forked:
                argv = cmdline(pid)
                if not argv:
                    continue
                self.labels[pid] = label(argv)
                if argv == self.root_argv:
                    self.forked.add(pid)
                    continue
                self.forked.discard(pid)
                if self.domain_id is None:
                    value = environ_value(pid, 'ROS_DOMAIN_ID')
                    if value is not None and value.isdigit():
                        self.domain_id = int(value)
                        if self.on_domain is not None:
                            self.on_domain(self.domain_id)
            value = cpu_s(pid)
            if value is not None:
                self.last_cpu[pid] = value

    def snapshot(self, name: str) -> None:
        self._poll()
        self.snapshots[name] = {'wall': time.monotonic(), 'machine_busy_s': machine_busy_s(),
                                'cpu': dict(self.last_cpu)}

    def _run(self) -> None:
        while not self._stop.is_set():
            self._poll()
            for name, check in list(self.triggers.items()):
                try:
                    fired = check()
                except OSError:
                    fired = False
                if fired:
                    self.snapshot(name)
                    del self.triggers[name]
            self._stop.wait(self.period_s)

    def cpu_between(self, first: str, last: str) -> Optional[dict]:
        """CPU seconds per process label between two snapshots, the wall time and the machine's busy time."""
        a, b = self.snapshots.get(first), self.snapshots.get(last)
        if a is None or b is None:
            return None
        per: Dict[str, float] = {}
        for pid, value in b['cpu'].items():
            name = self.labels.get(pid, str(pid))
            per[name] = per.get(name, 0.0) + value - a['cpu'].get(pid, 0.0)
        return {'wall_s': b['wall'] - a['wall'], 'machine_busy_s': b['machine_busy_s'] - a['machine_busy_s'],
                'per_process_cpu_s': per, 'tree_cpu_s': sum(per.values())}


def log_contains(path: Path, text: str) -> Callable[[], bool]:
    """A trigger: True once ``text`` appears in the file (read incrementally)."""
    state = {'pos': 0, 'tail': ''}

    def check() -> bool:
        try:
            with open(path, 'r', errors='replace') as fh:
                fh.seek(state['pos'])
                chunk = fh.read()
                state['pos'] = fh.tell()
        except OSError:
            return False
        data = state['tail'] + chunk
        state['tail'] = data[-len(text):]
        return text in data
    return check
