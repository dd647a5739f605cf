"""Messages into an open rosbags MCAP bag, at the cost of one record each.

rosbags' ``Writer.write`` checks ``connection in connections`` (a list of dataclasses, compared
field by field: 800 comparisons per message in a 200-vehicle recording) and its ``McapWriter``
builds each record from ten small writes; ``add_connection`` regenerates the message definition
of the type and dumps the QoS text for every topic. A recording at 22 messages per 0.1 s step spent ~10 % of a mission's
CPU there. ``MessageWriter`` writes the same bytes (the MCAP Message record: opcode 0x05, record
length, channel id, sequence 0, log time, publish time = log time, data) into the writer's pending
chunk, keeps the counts rosbags keeps (the chunk's message index, the statistics, metadata.yaml's
message counts, start and duration) and caches the definition per type. It relies on McapWriter internals, checked
when it is made (``MessageWriterError``), as the recorder's flush does.
"""
from __future__ import annotations

import struct
from io import StringIO
from typing import Dict, List, Sequence, Tuple

from rosbags.interfaces import Connection, ConnectionExtRosbag2, MessageDefinition, MessageDefinitionFormat
from rosbags.rosbag2.metadata import dump_qos_v9
from ruamel.yaml import YAML

#: opcode, record length, channel id, sequence, log time, publish time (MCAP Message record).
_MESSAGE_HEADER = struct.Struct('<BQHIQQ')
_MESSAGE_OPCODE = 0x05
_RECORD_FIELDS_BYTES = _MESSAGE_HEADER.size - 9       # the record's fields before the data
#: McapWriter closes a chunk past this many bytes (as its own write does).
_CHUNK_BYTES = 2 ** 20


class MessageWriterError(RuntimeError):
    """The rosbags writer lacks an internal MessageWriter needs (a version to adapt to)."""


class MessageWriter:
    """``write(connection, timestamp_ns, data)`` as rosbags' Writer.write, byte for byte."""

    def __init__(self, writer):
        storage = getattr(writer, 'storage', None)
        chunk = getattr(storage, 'chunk', None)
        needed = {
            'Writer.counts': isinstance(getattr(writer, 'counts', None), dict),
            'Writer.min_timestamp/max_timestamp': all(
                isinstance(getattr(writer, a, None), int) for a in ('min_timestamp', 'max_timestamp')),
            'McapWriter.channel_stats': isinstance(getattr(storage, 'channel_stats', None), dict),
            'McapWriter.message_start_time/end_time': all(
                isinstance(getattr(storage, a, None), int) for a in ('message_start_time', 'message_end_time')),
            'McapWriter.close_chunk()': callable(getattr(storage, 'close_chunk', None)),
            'McapWriter.chunk.bio/msgs': chunk is not None and hasattr(chunk, 'bio') and hasattr(chunk, 'msgs'),
            'Writer.connections/added_types': isinstance(getattr(writer, 'connections', None), list)
            and isinstance(getattr(writer, 'added_types', None), set),
            'Writer.version 9': getattr(writer, 'version', None) == 9,
        }
        missing = [name for name, ok in needed.items() if not ok]
        if missing:
            raise MessageWriterError(f'rosbags writer without {", ".join(missing)}: adapt fleet_mission.message_writer')
        self._writer = writer
        self._storage = storage
        self._definitions: Dict[str, Tuple[str, str]] = {}   # msgtype -> (definition, RIHS01 hash)
        self._dumped: Dict[str, str] = {}                     # repr(offered profiles) -> QoS text

    def add_connection(self, topic: str, msgtype: str, typestore, offered_qos_profiles: Sequence):
        """rosbags' Writer.add_connection (the same Connection, Channel and Schema records), with
        the type's definition and hash made once per type and the QoS text once per distinct
        offer: rosbags dumps both anew for every topic (~4 ms each, 3 s for 800 topics)."""
        writer = self._writer
        if any(known.topic == topic for known in writer.connections):
            raise MessageWriterError(f'{topic}: a connection exists already')
        msgdef, rihs01 = self._definition(msgtype, typestore)
        profiles = list(offered_qos_profiles)
        connection = Connection(
            id=len(writer.connections) + 1, topic=topic, msgtype=msgtype,
            msgdef=MessageDefinition(MessageDefinitionFormat.MSG, msgdef), digest=rihs01, msgcount=0,
            ext=ConnectionExtRosbag2(serialization_format='cdr', offered_qos_profiles=profiles), owner=writer)
        if msgtype not in writer.added_types:
            writer.storage.add_msgtype(connection)
            writer.added_types.add(msgtype)
        writer.storage.add_connection(connection, self._dumped_qos(profiles))
        writer.connections.append(connection)
        writer.counts[connection.id] = 0
        return connection

    def _definition(self, msgtype: str, typestore) -> Tuple[str, str]:
        if msgtype not in self._definitions:
            msgdef, _ = typestore.generate_msgdef(msgtype, ros_version=2)
            if msgdef.startswith('=' * 80 + '\nIDL: '):
                raise MessageWriterError(f'{msgtype}: an IDL definition; MessageWriter writes .msg ones')
            self._definitions[msgtype] = (msgdef, typestore.hash_rihs01(msgtype))
        return self._definitions[msgtype]

    def _dumped_qos(self, profiles: List) -> str:
        """The offered QoS as metadata.yaml and the MCAP channel carry them (rosbag2 version 9)."""
        key = repr(profiles)
        if key not in self._dumped:
            stream = StringIO()
            yaml = YAML(typ='safe')
            yaml.default_flow_style = False
            yaml.dump(dump_qos_v9(profiles), stream)
            self._dumped[key] = stream.getvalue().strip()
        return self._dumped[key]

    def write(self, connection, timestamp: int, data: bytes) -> None:
        storage = self._storage
        chunk = storage.chunk
        cid = connection.id
        if timestamp < storage.message_start_time:
            storage.message_start_time = timestamp
        if timestamp > storage.message_end_time:
            storage.message_end_time = timestamp
        if timestamp < chunk.message_start_time:
            chunk.message_start_time = timestamp
        if timestamp > chunk.message_end_time:
            chunk.message_end_time = timestamp
        storage.channel_stats[cid] += 1
        bio = chunk.bio
        chunk.msgs[cid].append((timestamp, bio.tell()))
        bio.write(_MESSAGE_HEADER.pack(_MESSAGE_OPCODE, _RECORD_FIELDS_BYTES + len(data), cid, 0,
                                       timestamp, timestamp))
        bio.write(data)
        if bio.tell() > _CHUNK_BYTES:
            storage.close_chunk()
        writer = self._writer
        writer.counts[cid] += 1
        if timestamp < writer.min_timestamp:
            writer.min_timestamp = timestamp
        if timestamp > writer.max_timestamp:
            writer.max_timestamp = timestamp
