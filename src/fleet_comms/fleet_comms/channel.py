"""The acoustic channel between the vehicles and the topside modem: TDMA schedule and link model. ROS-free.

Every time is an integer number of nanoseconds (sim time in lockstep), so a run is reproducible
bit for bit: no float time is ever compared or accumulated.

* ``TdmaSchedule``: a cycle of slots, one per owner (``TOPSIDE`` or a vehicle name), in the
  order given; the cycle repeats from t = 0. ``starts_in(t0, t1)`` says which slots begin in a
  half-open interval (t0, t1], so a caller stepping through time sees each slot start exactly once.
* ``AcousticChannel``: a frame sent at t arrives at
  ``t + frame_duration_ns(len) + propagation_ns(range)`` (transmission at ``bit_rate_bps``, then
  travel at ``sound_speed_mps``), unless it is lost. Loss depends on the range: it is
  ``loss_probability`` up to ``near_range_m``, rises linearly to 1 at ``max_range_m`` and is 1
  beyond. Each ``send`` makes exactly one uniform draw from the channel's generator, in call order,
  so the same seed and the same sends give the same losses. Deliveries wait in a queue until
  ``pop_due(t)``; ``stats`` counts per (sender, receiver) link.

The channel does not arbitrate the medium: keeping senders in their own slots (no collisions) is
the schedule's job, applied by whoever calls ``send``.
"""
from __future__ import annotations

import heapq
import math
import numbers
from dataclasses import dataclass
from fractions import Fraction
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

#: The owner name of the topside modem's slot (every other owner is a vehicle).
TOPSIDE = 'topside'

NS_PER_S = 1_000_000_000


class FrameTooLargeError(ValueError):
    """A payload longer than the channel's ``max_frame_bytes``: the frame would not fit the modem."""

    def __init__(self, nbytes: int, limit: int, sender: str, receiver: str):
        super().__init__(f'{sender}->{receiver}: frame of {nbytes} bytes exceeds the channel limit '
                         f'max_frame_bytes = {limit} bytes')
        self.nbytes = nbytes
        self.limit = limit
        self.sender = sender
        self.receiver = receiver


def _time_ns(value, name: str) -> int:
    """An integer time in ns (Python or numpy integer; bool and float are refused)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f'{name} must be an integer number of nanoseconds (got {value!r})')
    return int(value)


@dataclass(frozen=True)
class Slot:
    """One slot of the TDMA cycle: ``owner`` may transmit from ``offset_ns`` for ``length_ns``."""

    owner: str
    offset_ns: int
    length_ns: int


class TdmaSchedule:
    """A TDMA cycle: one slot per owner, in the order given, the cycle the sum of their lengths."""

    def __init__(self, owners: Sequence[str], lengths_s: Sequence[float]):
        owners = list(owners)
        lengths_s = list(lengths_s)
        if not owners:
            raise ValueError('a TDMA schedule needs at least one slot (owners is empty)')
        if len(lengths_s) != len(owners):
            raise ValueError(f'a TDMA schedule needs one slot length per owner '
                             f'({len(owners)} owners, {len(lengths_s)} lengths)')
        for owner in owners:
            if not isinstance(owner, str) or not owner:
                raise ValueError(f'a slot owner must be a non-empty string (got {owner!r})')
        duplicates = sorted({o for o in owners if owners.count(o) > 1})
        if duplicates:
            raise ValueError(f'a TDMA schedule gives each owner one slot; duplicate owners: {duplicates}')
        slots, offset = [], 0
        for owner, length_s in zip(owners, lengths_s):
            length_ns = self._length_ns(owner, length_s)
            slots.append(Slot(owner, offset, length_ns))
            offset += length_ns
        self.slots: Tuple[Slot, ...] = tuple(slots)
        self.cycle_ns: int = offset
        self._by_owner = {s.owner: s for s in self.slots}

    @staticmethod
    def _length_ns(owner: str, length_s) -> int:
        try:
            value = float(length_s)
        except (TypeError, ValueError):
            raise ValueError(f'slot length of {owner!r} must be a number of seconds (got {length_s!r})') from None
        length_ns = round(value * NS_PER_S) if math.isfinite(value) else 0
        if not (math.isfinite(value) and value > 0.0 and length_ns >= 1):
            raise ValueError(f'slot length of {owner!r} must be a finite number of seconds > 0 (got {length_s!r})')
        return length_ns

    @property
    def owners(self) -> Tuple[str, ...]:
        return tuple(s.owner for s in self.slots)

    def slot_of(self, owner: str) -> Slot:
        """The slot of ``owner``; ValueError naming the known owners if it has none."""
        try:
            return self._by_owner[owner]
        except KeyError:
            raise ValueError(f'{owner!r} has no slot in the TDMA schedule (owners: {list(self.owners)})') from None

    def starts_in(self, t0_ns: Optional[int], t1_ns: int) -> List[Tuple[int, Slot]]:
        """(absolute start time, slot) of every slot starting at s with t0 < s <= t1, sorted by time.

        ``t0_ns`` None means from t = 0 inclusive (0 <= s <= t1). Slot k of cycle c starts at
        ``c * cycle_ns + offset_ns``; cycles are counted from t = 0 (no starts before it)."""
        t1 = _time_ns(t1_ns, 't1_ns')
        lowest = 0 if t0_ns is None else max(0, _time_ns(t0_ns, 't0_ns') + 1)   # first admissible s
        if t1 < lowest:
            return []
        starts = []
        for slot in self.slots:
            first = -(-(lowest - slot.offset_ns) // self.cycle_ns)             # ceil: first cycle in range
            last = (t1 - slot.offset_ns) // self.cycle_ns
            starts.extend((c * self.cycle_ns + slot.offset_ns, slot) for c in range(max(first, 0), last + 1))
        starts.sort(key=lambda item: item[0])          # offsets differ, so no two starts tie
        return starts

    def active_at(self, t_ns: int) -> Tuple[int, Slot]:
        """(start time, slot) of the slot running at ``t_ns`` >= 0 (a slot holds [start, start + length))."""
        t = _time_ns(t_ns, 't_ns')
        if t < 0:
            raise ValueError(f'the TDMA cycle starts at t = 0 (got t_ns = {t})')
        cycle_start = t - t % self.cycle_ns
        phase = t - cycle_start
        slot = next(s for s in reversed(self.slots) if s.offset_ns <= phase)
        return cycle_start + slot.offset_ns, slot


@dataclass(frozen=True)
class ChannelConfig:
    """The link's figures. Loss: ``loss_probability`` up to ``near_range_m``, rising linearly to 1
    at ``max_range_m``, 1 beyond. ``seed`` seeds the loss draws when no generator is given."""

    bit_rate_bps: float
    max_frame_bytes: int
    sound_speed_mps: float = 1500.0
    loss_probability: float = 0.0
    near_range_m: float = 1000.0
    max_range_m: float = 5000.0
    seed: int = 0

    def __post_init__(self):
        def positive(name):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real) \
                    or not math.isfinite(value) or value <= 0:
                raise ValueError(f'ChannelConfig.{name} must be a finite number > 0 (got {value!r})')
        positive('bit_rate_bps')
        positive('sound_speed_mps')
        positive('max_range_m')
        for name, least in (('max_frame_bytes', 1), ('seed', 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < least:
                raise ValueError(f'ChannelConfig.{name} must be an integer >= {least} (got {value!r})')
        p = self.loss_probability
        if isinstance(p, bool) or not isinstance(p, numbers.Real) or not 0.0 <= p <= 1.0:
            raise ValueError(f'ChannelConfig.loss_probability must be a probability in [0, 1] (got {p!r})')
        near = self.near_range_m
        if isinstance(near, bool) or not isinstance(near, numbers.Real) or not 0.0 <= near < self.max_range_m:
            raise ValueError(f'ChannelConfig.near_range_m must be a number in [0, max_range_m = '
                             f'{self.max_range_m}) (got {near!r})')


@dataclass(frozen=True)
class Delivery:
    """A frame that will arrive (or has arrived) at ``t_ns``; ``seq`` is its send order, unique per channel
    (a lost frame uses its number too, so a gap in a receiver's seqs is a loss or a frame to another)."""

    t_ns: int
    t_sent_ns: int
    sender: str
    receiver: str
    payload: bytes
    seq: int


@dataclass
class LinkStats:
    """Counters of one (sender, receiver) link. ``delivered`` and the latencies count frames popped
    (arrived), ``lost`` those the draw dropped; the rest of ``sent`` is still in flight."""

    sent: int = 0
    delivered: int = 0
    lost: int = 0
    latency_sum_ns: int = 0
    latency_max_ns: int = 0

    @property
    def in_flight(self) -> int:
        return self.sent - self.delivered - self.lost

    @property
    def mean_latency_ns(self) -> Optional[float]:
        """Mean arrival minus send time of the delivered frames; None before the first delivery."""
        return self.latency_sum_ns / self.delivered if self.delivered else None


class AcousticChannel:
    """The seeded channel model (module docstring). One instance carries every link of a fleet."""

    def __init__(self, config: ChannelConfig, rng: Optional[np.random.Generator] = None):
        self.config = config
        self._rng = rng if rng is not None else np.random.default_rng(config.seed)
        self._bit_rate = Fraction(config.bit_rate_bps)      # exact: ceil of a ratio of integers
        self._queue: List[Tuple[int, int, Delivery]] = []
        self._next_seq = 0
        self.stats: Dict[Tuple[str, str], LinkStats] = {}

    def frame_duration_ns(self, nbytes: int) -> int:
        """Time to transmit ``nbytes`` at the bit rate, ceil(8 * nbytes / bit_rate) in ns, exact."""
        if isinstance(nbytes, bool) or not isinstance(nbytes, numbers.Integral) or nbytes < 0:
            raise ValueError(f'nbytes must be an integer >= 0 (got {nbytes!r})')
        return math.ceil(Fraction(8 * int(nbytes) * NS_PER_S) / self._bit_rate)

    def propagation_ns(self, range_m: float) -> int:
        """Travel time of sound over ``range_m``, round(range / c * 1e9) ns."""
        return int(round(self._range(range_m) / self.config.sound_speed_mps * NS_PER_S))

    def loss_probability(self, range_m):
        """Probability that a frame over ``range_m`` is lost (float for a scalar, array for an array)."""
        r = np.asarray(range_m, dtype=float)
        if not np.all(np.isfinite(r)) or np.any(r < 0.0):
            raise ValueError(f'range_m must be finite and >= 0 (got {range_m!r})')
        c = self.config
        rise = np.clip((r - c.near_range_m) / (c.max_range_m - c.near_range_m), 0.0, 1.0)
        p = c.loss_probability + (1.0 - c.loss_probability) * rise
        return float(p) if p.ndim == 0 else p

    def send(self, t_ns: int, sender: str, receiver: str, payload: bytes,
             range_m: float) -> Optional[Delivery]:
        """Transmit ``payload`` at ``t_ns`` over ``range_m``: the queued Delivery, or None if lost.

        FrameTooLargeError (before any draw) if the payload exceeds ``max_frame_bytes``. One uniform
        draw u per accepted call: the frame is lost if u < loss_probability(range_m)."""
        t = _time_ns(t_ns, 't_ns')
        if not isinstance(payload, (bytes, bytearray, memoryview)):
            raise ValueError(f'{sender}->{receiver}: payload must be bytes (got {type(payload).__name__})')
        if sender == receiver:
            raise ValueError(f'{sender}->{receiver}: a frame needs a receiver other than its sender')
        payload = bytes(payload)
        if len(payload) > self.config.max_frame_bytes:
            raise FrameTooLargeError(len(payload), self.config.max_frame_bytes, sender, receiver)
        p_loss = self.loss_probability(self._range(range_m))
        stats = self.stats.setdefault((sender, receiver), LinkStats())
        stats.sent += 1
        seq, self._next_seq = self._next_seq, self._next_seq + 1
        if self._rng.random() < p_loss:
            stats.lost += 1
            return None
        arrival = t + self.frame_duration_ns(len(payload)) + self.propagation_ns(range_m)
        delivery = Delivery(arrival, t, sender, receiver, payload, seq)
        heapq.heappush(self._queue, (arrival, seq, delivery))
        return delivery

    def pop_due(self, t_ns: int) -> List[Delivery]:
        """Remove and return the queued deliveries arriving at or before ``t_ns``, by (arrival, seq)."""
        t = _time_ns(t_ns, 't_ns')
        due = []
        while self._queue and self._queue[0][0] <= t:
            delivery = heapq.heappop(self._queue)[2]
            stats = self.stats[(delivery.sender, delivery.receiver)]
            latency = delivery.t_ns - delivery.t_sent_ns
            stats.delivered += 1
            stats.latency_sum_ns += latency
            stats.latency_max_ns = max(stats.latency_max_ns, latency)
            due.append(delivery)
        return due

    @property
    def pending(self) -> int:
        """How many delivered-to-be frames are still travelling."""
        return len(self._queue)

    def next_arrival_ns(self) -> Optional[int]:
        """Arrival time of the earliest queued frame (None if none): the next instant pop_due matters."""
        return self._queue[0][0] if self._queue else None

    @staticmethod
    def _range(range_m) -> float:
        if isinstance(range_m, bool) or not isinstance(range_m, numbers.Real) \
                or not math.isfinite(range_m) or range_m < 0:
            raise ValueError(f'range_m must be a finite number >= 0 (got {range_m!r})')
        return float(range_m)
