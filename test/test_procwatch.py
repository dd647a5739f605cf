"""The bench's process watcher names a node process by its own program, even when it first saw it
between fork and exec (with its parent's command line)."""
import subprocess
import sys
import time

from fleet_bench.bench_tools import procwatch

# The parent forks; the child waits, then runs a program of its own.
_FORK_THEN_EXEC = ("import os, time\n"
                   "pid = os.fork()\n"
                   "if pid == 0:\n"
                   "    time.sleep(1.0)\n"
                   "    os.execv('/bin/sleep', ['sleep', '1.5'])\n"
                   "os.waitpid(pid, 0)\n")


def test_a_child_seen_before_exec_is_named_after_its_own_program():
    root = subprocess.Popen([sys.executable, '-c', _FORK_THEN_EXEC])
    watcher = procwatch.TreeWatcher(root.pid, period_s=0.05).start()
    try:
        deadline = time.monotonic() + 5.0
        while not watcher.forked and time.monotonic() < deadline:
            time.sleep(0.02)
        assert watcher.forked, 'the watcher did not see the child before its exec'
        (child,) = watcher.forked
        while watcher.labels.get(child) != 'sleep' and time.monotonic() < deadline:
            time.sleep(0.02)
        assert watcher.labels[child] == 'sleep' and child not in watcher.forked
    finally:
        root.wait(10)
        watcher.stop()
