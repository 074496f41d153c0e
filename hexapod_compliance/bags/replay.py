# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
What a replay publishes and when, without ROS.

:func:`load_messages` reads the chosen topics of a bag (serialized, in time order) with their
types and offered QoS; :class:`ReplayTimeline` maps bag time to wall time for a ``rate``, a
start offset and pauses: message k is due at
``wall_start + (t_k - t_start) / rate + paused``, and the bag time shown on ``/clock`` at wall
time w is ``t_start + (w - wall_start - paused) rate``.
"""

from dataclasses import dataclass
from pathlib import Path

from hexapod_compliance.bags.storage import BagError


@dataclass(frozen=True)
class BagTopic:
    """A topic of a bag: name, type and the QoS profiles its publishers offered."""

    name: str
    msgtype: str
    qos_profiles: tuple


def parse_remaps(remaps):
    """Parse ``['/a:=/b', ...]`` into ``{'/a': '/b'}``; ValueError names a bad entry."""
    result = {}
    for entry in remaps:
        if not entry:
            continue
        source, separator, target = entry.partition(':=')
        if not separator or not source.startswith('/') or not target.startswith('/'):
            raise ValueError(f'remap {entry!r} is not /from:=/to')
        result[source] = target
    return result


def load_messages(path, topics=(), start_offset_s=0.0):
    """
    Read a bag: ``(topics, messages)``.

    ``topics`` maps each chosen topic name to its :class:`BagTopic`; ``messages`` is a list of
    ``(timestamp ns, topic, data bytes)`` in time order, from ``start_offset_s`` after the
    bag's first message on. ``topics`` empty chooses every topic. Raises :class:`BagError`.
    """
    from rosbags.highlevel import AnyReader
    path = Path(path)
    if not (path / 'metadata.yaml').exists():
        raise BagError(f'{path} is not a closed rosbag2 bag (no metadata.yaml); if the '
                       'recording was killed, run: hexapod-compliance bag salvage ' + str(path))
    with AnyReader([path]) as reader:
        chosen = [c for c in reader.connections if not topics or c.topic in topics]
        missing = sorted(set(topics) - {c.topic for c in reader.connections})
        if missing:
            raise BagError(f'{path} has no topic {missing}')
        bag_topics = {c.topic: BagTopic(c.topic, c.msgtype,
                                        tuple(getattr(c.ext, 'offered_qos_profiles', ()) or ()))
                      for c in chosen}
        start = reader.start_time + int(start_offset_s * 1e9)
        messages = [(timestamp, connection.topic, bytes(data))
                    for connection, timestamp, data in reader.messages(connections=chosen,
                                                                       start=start)]
    messages.sort(key=lambda item: item[0])
    return bag_topics, messages


class ReplayTimeline:
    """
    Bag time against wall time (see module docstring); times in seconds.

    Parameters
    ----------
    bag_start : float
        Bag time (s) at which the replay starts.
    rate : float
        Replay speed: 2 plays twice as fast.

    """

    def __init__(self, bag_start, rate=1.0):
        if not rate > 0.0:
            raise ValueError(f'rate must be positive, got {rate}')
        self.bag_start = float(bag_start)
        self.rate = float(rate)
        self.wall_start = None
        self.paused_total = 0.0
        self.paused_at = None

    def start(self, wall_now):
        """Start the replay at wall time ``wall_now``."""
        self.wall_start = float(wall_now)
        self.paused_total = 0.0
        self.paused_at = None

    def due(self, bag_time):
        """Return the wall time a message is due at, for its bag time (inf while paused)."""
        if self.paused_at is not None:
            return float('inf')
        return self.wall_start + (bag_time - self.bag_start) / self.rate + self.paused_total

    def bag_time(self, wall_now):
        """Bag time shown at ``wall_now`` (it stands still while paused)."""
        wall = self.paused_at if self.paused_at is not None else wall_now
        return self.bag_start + (wall - self.wall_start - self.paused_total) * self.rate

    def pause(self, wall_now):
        """Stop the bag's time; no-op when already paused."""
        if self.paused_at is None:
            self.paused_at = float(wall_now)

    def resume(self, wall_now):
        """Let the bag's time run again from where it stopped."""
        if self.paused_at is not None:
            self.paused_total += float(wall_now) - self.paused_at
            self.paused_at = None

    @property
    def paused(self):
        """Tell whether the replay is paused."""
        return self.paused_at is not None
