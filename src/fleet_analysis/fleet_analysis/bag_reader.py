"""A rosbag2 bag read as rosbags' ``AnyReader`` reads it, with each message definition parsed once.

``AnyReader`` parses the definition stored with every connection. A 200-vehicle bag has ~800
topics of about ten types, and that parsing was ~60 % of the time it took to open the bag
(cProfile of ``fleet_mission report``). :class:`BagReader` parses each distinct definition once
and registers the same types, checks the same type hashes, and deserializes with them, so its
messages are AnyReader's (``test_bag_reader.py`` compares the two on a recorded bag).
"""
from __future__ import annotations

from pathlib import Path
from typing import Collection, Dict, Iterator, Tuple

from .typestore import default_typestore


class BagTypeError(RuntimeError):
    """A stored definition does not match the type hash the bag records for it."""


def _types_of(connection) -> Dict[str, object]:
    """The field definitions a connection's stored message definition declares."""
    from rosbags.interfaces import MessageDefinitionFormat
    from rosbags.typesys import get_types_from_idl, get_types_from_msg
    msgdef = connection.msgdef
    if msgdef.format == MessageDefinitionFormat.MSG:
        return get_types_from_msg(msgdef.data, connection.msgtype)
    separator = '=' * 80 + '\n'
    if not msgdef.data.startswith(f'{separator}IDL: '):
        return get_types_from_idl(msgdef.data)
    types: Dict[str, object] = {}
    for part in msgdef.data.split(separator)[1:]:      # several IDL files, each after its header
        types.update(get_types_from_idl(part.split('\n', 1)[1]))
    return types


def bag_typestore(connections):
    """A typestore of the connections' own definitions (each distinct one parsed once), or the
    Jazzy + fleet_msgs one when the bag stores none; the stored type hashes are checked."""
    from rosbags.interfaces import MessageDefinitionFormat
    from rosbags.typesys import Stores, get_typestore
    defined = [c for c in connections if c.msgdef.format != MessageDefinitionFormat.NONE]
    if not defined:
        return default_typestore()
    types: Dict[str, object] = {}
    digests: Dict[str, str] = {}
    parsed = set()
    for connection in defined:         # in order, as AnyReader: a later definition replaces one before
        key = (connection.msgtype, connection.msgdef.format, connection.msgdef.data)
        if key not in parsed:
            parsed.add(key)
            types.update(_types_of(connection))
        if connection.digest:
            digests[connection.msgtype] = connection.digest
    typestore = get_typestore(Stores.EMPTY)
    typestore.register(types)
    for msgtype, digest in digests.items():
        if (have := typestore.hash_rihs01(msgtype)) != digest:
            raise BagTypeError(f'message type {msgtype!r}: its stored definition hashes to {have}, '
                               f'the bag records {digest}')
    return typestore


class BagReader:
    """``with BagReader(bag_dir) as reader:`` ``reader.connections``, ``reader.messages()``
    (connection, log time [ns], raw CDR) in log-time order, ``reader.deserialize(raw, msgtype)``."""

    def __init__(self, bag_dir):
        from rosbags.rosbag2 import Reader
        self._reader = Reader(Path(bag_dir))
        self.connections: list = []
        self.typestore = None

    def open(self) -> None:
        self._reader.open()
        try:
            self.connections = list(self._reader.connections)
            self.typestore = bag_typestore(self.connections)
        except BaseException:
            self._reader.close()
            raise

    def close(self) -> None:
        self._reader.close()

    def __enter__(self) -> 'BagReader':
        self.open()
        return self

    def __exit__(self, *_exc) -> bool:
        self.close()
        return False

    def messages(self, connections: Collection = ()) -> Iterator[Tuple[object, int, bytes]]:
        return self._reader.messages(connections=connections)

    def deserialize(self, raw: bytes, msgtype: str):
        return self.typestore.deserialize_cdr(raw, msgtype)
