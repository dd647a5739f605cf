"""The shared-memory segment a local mission's process sends from, sized by what it sends.

Fast DDS copies every sample a process sends over shared memory into that process's segment
(``/dev/shm/fastrtps_<id>``, 512 KiB unless a profile says otherwise), and the buffer stays taken
until every receiving process has read it. When the segment is full, Fast DDS takes back the
oldest buffers even if a reader has not read them yet, and the reader never gets them: the
recorder reports them lost (``messages_lost``), and no reliable repair comes. (This is inferred
from the losses falling with the segment's size, below; it was not seen inside Fast DDS.)

How much a sender needs: its samples per step, times the steps a reader may hold them (the
recorder may lag ``recorder_max_lag_steps`` behind the clock, plus the step in flight and the
one being sent), times the room one sample takes. 200 vehicles over five processes (make bench,
fleet200 grouped, 10 s): with the 512 KiB default the simulator's segment lost 3793 messages to
the recorder, with 8 MiB 554, with 16 MiB none. ``BYTES_PER_SAMPLE`` is chosen so that the
simulator of that mission gets 29 MiB, nearly twice what was enough. (With it, two of five runs
still lost one burst of one or two steps, which 29 MiB should have held: not everything is explained.)

The whole segment is written when it is created, so it costs its size in ``/dev/shm`` for the
whole mission: a process only gets more than the default when its streams need it.
"""
from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Optional, Tuple

#: Fast DDS's own segment size (2.14): what every process has without a segment_size of ours.
FAST_DDS_DEFAULT_SEGMENT_BYTES = 512 * 1024
#: Room budgeted per sample held: an Odometry message is ~0.7 KiB with its RTPS headers, plus
#: the segment's allocation overhead; 16 MiB (2.3 KiB per sample held) sufficed in the run above.
BYTES_PER_SAMPLE = 4096
#: Steps a sample may be held beyond the recorder's lag: the step in flight and the one being sent.
STEPS_IN_FLIGHT = 2
MIB = 1024 * 1024
_NS = {'dds': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}


def segment_bytes(samples_per_step: int, recorder_lag_steps: int) -> int:
    """The segment a sender of ``samples_per_step`` needs, whole MiB, never below Fast DDS's default."""
    held = samples_per_step * (recorder_lag_steps + STEPS_IN_FLIGHT) * BYTES_PER_SAMPLE
    if held <= FAST_DDS_DEFAULT_SEGMENT_BYTES:
        return FAST_DDS_DEFAULT_SEGMENT_BYTES
    return -(-held // MIB) * MIB


def larger_segment(samples_per_step: int, recorder_lag_steps: int, free_bytes: Optional[int],
                   reserved_bytes: int = 0) -> Tuple[Optional[int], bool]:
    """(the segment to give a sender, or None for Fast DDS's default; whether it needed more room
    than there is). ``free_bytes``: free in /dev/shm (None: unknown, not checked);
    ``reserved_bytes``: given to the mission's processes that are not started yet, which have not
    taken theirs. A segment is given only with twice its size free beyond those."""
    size = segment_bytes(samples_per_step, recorder_lag_steps)
    if size <= FAST_DDS_DEFAULT_SEGMENT_BYTES:
        return None, False
    if free_bytes is not None and free_bytes - reserved_bytes < 2 * size:
        return None, True
    return size, False


def simulator_samples_per_step(vehicles: int) -> int:
    """Per vehicle odometry, water velocity and ground truth; /tf, /clock, /obstacles, /diagnostics."""
    return 3 * vehicles + 4


def supervisor_samples_per_step(vehicles: int) -> int:
    """Per vehicle mu; /fleet/status, /fleet/markers, /diagnostics."""
    return vehicles + 3


def controllers_samples_per_step(vehicles: int) -> int:
    """The controllers of one process: per vehicle the wrench and the hand state; /diagnostics."""
    return 2 * vehicles + 1


def profile_with_segment(base_profile: Path, size_bytes: int, out_path: Path) -> Path:
    """Write ``base_profile`` with the segment_size of its shared-memory transport set to ``size_bytes``."""
    ET.register_namespace('', _NS['dds'])
    tree = ET.parse(base_profile, ET.XMLParser(target=ET.TreeBuilder(insert_comments=True)))
    shm = [descriptor for descriptor in tree.getroot().iterfind('.//dds:transport_descriptor', _NS)
           if descriptor.findtext('dds:type', namespaces=_NS) == 'SHM']
    if len(shm) != 1:
        raise ValueError(f'{base_profile}: {len(shm)} shared-memory transport descriptors, expected one')
    size = shm[0].find('dds:segment_size', _NS)
    if size is None:
        last = shm[0][-1]
        size = ET.SubElement(shm[0], f'{{{_NS["dds"]}}}segment_size')
        size.tail, last.tail = last.tail, shm[0].text      # one element per line, as the rest
        shm[0].insert(len(shm[0]) - 1, ET.Comment(f' fleet_mission (dds_segment): {int(size_bytes) // MIB} MiB '
                                                  'for what this process sends while the recorder lags '))
        shm[0][-2].tail = shm[0].text
    size.text = str(int(size_bytes))
    out_path.parent.mkdir(parents=True, exist_ok=True)
    tree.write(out_path, encoding='UTF-8', xml_declaration=True)
    return out_path


def shm_free_bytes(shm_dir: str = '/dev/shm') -> Optional[int]:
    """Free bytes where Fast DDS creates its segments, or None where there is no such directory."""
    try:
        return shutil.disk_usage(shm_dir).free
    except OSError:
        return None
