"""The live view of a mission: a Foxglove WebSocket server fed by the recorder.

``fleet_mission run --foxglove [PORT]`` starts the recorder with ``--foxglove PORT``; every
message the recorder writes is handed to :class:`LiveView` as it is written: the same CDR bytes
(no re-encoding), the bag's message definition as the channel's ``ros2msg`` schema and the
bag's log time (sim time in lockstep), so the live view and the bag show one timeline. /clock
also sets the server's time (the ``time`` capability), which Foxglove's timeline follows.

A WebSocket has no transient local: for the latched topics the last message is kept and sent to
each client that subscribes (so /tf_static, /fleet/path, /obstacles and /robot_description
appear whenever a client joins).

A client never slows or stops the mission: ``Channel.log`` only queues (the server sends from
its own threads), each client's queue holds at most ``BACKLOG`` messages and drops the oldest
when the client does not read, and a client whose control queue fills is disconnected. With no
client connected a message costs a check that nobody subscribes.

The server listens on 127.0.0.1 only (``--foxglove-host`` of the recorder to change it).
"""
from __future__ import annotations

import errno
import socket
import threading
from typing import Dict, Iterable, Mapping, Optional, Tuple

from .timeline import CLOCK_TYPE

#: Messages queued per client before the oldest is dropped (foxglove-sdk's default is 1024; a
#: lockstep step of a 5-vehicle mission is about 40 messages, so this is ~100 steps).
BACKLOG = 4096
#: Wall time the server may take to stop at the end of a mission.
CLOSE_TIMEOUT_S = 2.0
DEFAULT_PORT = 8765
DEFAULT_HOST = '127.0.0.1'
REQUIREMENTS = 'tools/requirements-viz.txt'


class LiveViewError(RuntimeError):
    """The live view cannot start (port in use, foxglove-sdk missing); the text says what to do."""


def foxglove_module():
    """``foxglove`` (foxglove-sdk), or LiveViewError naming how to install it."""
    try:
        import foxglove
        import foxglove.websocket  # noqa: F401 - the server side
    except ImportError as err:
        raise LiveViewError(f'the live view needs foxglove-sdk ({err}): install it with '
                            f'`.venv/bin/pip install -r {REQUIREMENTS}`') from None
    return foxglove


def check_port_free(port: int, host: str = DEFAULT_HOST) -> None:
    """LiveViewError if ``host:port`` cannot be listened on (in use, not allowed, bad number)."""
    if not 0 < int(port) < 65536:
        raise LiveViewError(f'port {port} is not a TCP port (1-65535)')
    probe = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        probe.bind((host, int(port)))
    except OSError as err:
        why = 'is in use' if err.errno == errno.EADDRINUSE else f'cannot be used ({err.strerror})'
        raise LiveViewError(f'port {port} on {host} {why}: pick another one, e.g. --foxglove '
                            f'{int(port) + 1}') from None
    finally:
        probe.close()


class LiveView:
    """A Foxglove WebSocket server streaming what the recorder writes (see the module text)."""

    def __init__(self, port: int, host: str = DEFAULT_HOST, latched: Iterable[str] = (),
                 name: str = 'auv-fleet', channels: Mapping[str, Tuple[str, str]] = None):
        foxglove = foxglove_module()
        from foxglove.websocket import Capability, ServerListener
        check_port_free(port, host)
        self._foxglove = foxglove
        self._latched = frozenset(latched)
        self._last: Dict[str, Tuple[bytes, int]] = {}   # latched topic -> last (data, log time)
        self._channels: Dict[str, object] = {}
        self._context = foxglove.Context()
        # Every channel known in advance exists before the server does: a client that connects is
        # advertised all of them at once. A channel added while a client is connected is advertised
        # to it too, but a subscription that reaches the server in the same moment can be refused
        # ("unknown channel"; seen for /tf in about one mission in four), so only topics that appear
        # later (discovered ones) are added then.
        for topic, (msgtype, msgdef) in (channels or {}).items():
            self._channel(topic, msgtype, msgdef)
        view = self

        class Listener(ServerListener):
            def on_subscribe(self, client, channel):
                view._send_latched(client.id, channel.topic)

        self._server = foxglove.start_server(
            name=name, host=host, port=int(port), capabilities=[Capability.Time],
            server_listener=Listener(), context=self._context, message_backlog_size=BACKLOG)
        self.port = self._server.port

    @property
    def url(self) -> str:
        return f'ws://localhost:{self.port}'

    def log(self, topic: str, msgtype: str, msgdef: str, data: bytes, log_time_ns: int) -> None:
        """Stream one serialized (CDR) message; ``msgdef``: its ros2msg definition (as in the bag)."""
        channel = self._channel(topic, msgtype, msgdef)
        data = bytes(data)
        if topic in self._latched:
            self._last[topic] = (data, log_time_ns)
        channel.log(data, log_time=log_time_ns)
        if msgtype == CLOCK_TYPE:
            self._server.broadcast_time(log_time_ns)

    def _channel(self, topic: str, msgtype: str, msgdef: str):
        channel = self._channels.get(topic)
        if channel is None:
            channel = self._channels[topic] = self._foxglove.Channel(
                topic, message_encoding='cdr', context=self._context,
                schema=self._foxglove.Schema(name=msgtype, encoding='ros2msg', data=msgdef.encode()))
        return channel

    def _send_latched(self, client_id: int, topic: str) -> None:
        # Runs on a server thread; dict look-ups are atomic, a message logged meanwhile only
        # makes the client see the newer one next.
        last: Optional[Tuple[bytes, int]] = self._last.get(topic)
        if last is not None:
            self._channels[topic].log(last[0], log_time=last[1], sink_id=client_id)

    def close(self) -> bool:
        """Stop the server; False if it did not stop within CLOSE_TIMEOUT_S (a client that stopped
        reading can hold its send thread): it is then left to end with the process, which must not
        wait for a client at the end of a mission any more than during it."""
        stopping = threading.Thread(target=self._server.stop, name='live-view-stop', daemon=True)
        stopping.start()
        stopping.join(CLOSE_TIMEOUT_S)
        return not stopping.is_alive()
