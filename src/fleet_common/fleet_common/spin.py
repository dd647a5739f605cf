"""How every node of the suite is spun: one executor per process, chosen for latency.

``AUV_FLEET_EXECUTOR=events`` (default) uses rclpy's EventsExecutor (rclpy.experimental): on this
class of machine it delivers messages with well under 1 ms of latency at a third of the CPU of the
SingleThreadedExecutor. ``single`` selects the SingleThreadedExecutor. (The MultiThreadedExecutor
collapses under this load on 2 cores; it is not offered.)
"""
from __future__ import annotations

import contextlib
import os
import re
import sys
from typing import Callable

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

EXECUTORS = ('events', 'single')


def make_executor(kind: str = None):
    kind = kind or os.environ.get('AUV_FLEET_EXECUTOR', 'events')
    if kind not in EXECUTORS:
        raise ValueError(f'AUV_FLEET_EXECUTOR must be one of {EXECUTORS} (got {kind!r})')
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    return SingleThreadedExecutor()


#: Events handled between two looks at whether to stop (the end, a signal, shutdown): a look costs
#: about what dispatching an event costs (more in a process of many nodes), so looking after every
#: event took ~10 % of a busy process. With IDLE_WAIT_S, an idle process still sees a stop within
#: EVENTS_PER_LOOK x IDLE_WAIT_S = 0.32 s.
EVENTS_PER_LOOK = 16
IDLE_WAIT_S = 0.02

#: After every node of the process is done: keep spinning this long, so that the reliable
#: protocol delivers (and repeats, if need be) the last messages before the participant goes.
END_LINGER_S = 0.5


def _all_done(nodes) -> bool:
    """Nodes that end by themselves (``exit_at_end``) set ``done`` once their last step is out."""
    return bool(nodes) and all(getattr(node, 'done', False) for node in nodes)


def spin_until(executor, stop: Callable[[], bool]) -> None:
    """Dispatch the executor's events until ``stop()`` (looked at every EVENTS_PER_LOOK events)."""
    while not stop():
        for _ in range(EVENTS_PER_LOOK):
            executor.spin_once(timeout_sec=IDLE_WAIT_S)


def _linger(executor) -> None:
    import time
    deadline = time.monotonic() + END_LINGER_S
    while rclpy.ok() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)


@contextlib.contextmanager
def profiled(nodes):
    """cProfile the block (the process's callbacks) when AUV_FLEET_PROFILE_DIR is set, into
    <dir>/<node names>.<pid>.prof. AUV_FLEET_PROFILE_CLOCK=cpu counts CPU time (what the nodes
    cost the machine) instead of wall time (which, on a busy machine, includes waiting)."""
    profile_dir = os.environ.get('AUV_FLEET_PROFILE_DIR')
    if not profile_dir:
        yield
        return
    import cProfile
    import time
    cpu_clock = os.environ.get('AUV_FLEET_PROFILE_CLOCK', 'wall') == 'cpu'
    profiler = cProfile.Profile(time.thread_time) if cpu_clock else cProfile.Profile()
    profiler.enable()
    try:
        yield
    finally:
        profiler.disable()
        os.makedirs(profile_dir, exist_ok=True)
        name = '_'.join(node.get_fully_qualified_name().strip('/').replace('/', '.') for node in nodes)
        if len(name) > 120:
            name = f'{len(nodes)}_nodes'
        profiler.dump_stats(os.path.join(profile_dir, f'{name or "node"}.{os.getpid()}.prof'))


def spin(nodes, executor=None) -> None:
    """Spin until Ctrl-C / SIGTERM / shutdown, or until every node is done; returns normally then."""
    executor = executor or make_executor()
    for node in nodes:
        executor.add_node(node)
    try:
        with profiled(nodes):
            # spin() of the EventsExecutor does not return on shutdown (rclpy 7): loop on spin_once.
            spin_until(executor, lambda: not rclpy.ok() or _all_done(nodes))
            if _all_done(nodes):
                _linger(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()


# rclpy's InvalidParameterTypeException text: "Trying to set parameter 'NAME' to 'VALUE' of type
# 'GIVEN', expecting type 'EXPECTED': NAME" (rclpy 7); the exception keeps no fields of its own.
_TYPE_ERROR_RE = re.compile(r"parameter '(?P<name>[^']*)' to '(?P<value>.*)' of type '(?P<given>\w+)', "
                            r"expecting type '(?P<expected>\w+)'", re.DOTALL)
_TYPE_WORDS = {'BOOL': 'a bool', 'INTEGER': 'an integer', 'DOUBLE': 'a double', 'STRING': 'a string',
               'BYTE_ARRAY': 'a byte array', 'BOOL_ARRAY': 'a bool array',
               'INTEGER_ARRAY': 'an integer array', 'DOUBLE_ARRAY': 'a double array',
               'STRING_ARRAY': 'a string array', 'NOT_SET': 'no value'}


def describe_parameter_error(err: Exception) -> str:
    """One line for a refused parameter: its name, the expected type and what was given."""
    if isinstance(err, InvalidParameterTypeException):
        match = _TYPE_ERROR_RE.search(str(err))
        if match:
            words = {k: _TYPE_WORDS.get(match[k], match[k].lower()) for k in ('given', 'expected')}
            value = ' '.join(match['value'].split())
            return (f"parameter {match['name']} must be {words['expected']} ({match['expected']}), "
                    f"got {value!r} ({words['given']})")
    return ' '.join(str(err).split())


def run_nodes(program: str, make_nodes, args=None) -> None:
    """The ``main()`` of every node executable: init, create the nodes, spin, shut down cleanly.

    ``make_nodes()`` yields the process's nodes. A bad parameter or parameter file (ValueError,
    OSError, a parameter of the wrong type or out of its declared range) is one clear line on
    stderr and exit code 2.
    """
    rclpy.init(args=args)
    nodes = []
    try:
        for node in make_nodes():
            nodes.append(node)
        spin(nodes)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, OSError, ParameterException) as err:
        print(f'{program}: invalid configuration: {describe_parameter_error(err)}', file=sys.stderr)
        sys.exit(2)
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
