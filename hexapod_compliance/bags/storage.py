# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Writing rosbag2 bags that survive a kill, and mending the ones that did not close.

:class:`BagWriter` wraps ``rosbags.rosbag2.Writer`` (rosbag2 format 9, ``mcap`` or ``sqlite3``
storage, the message definitions of ROS 2 Jazzy) and adds :meth:`BagWriter.flush`: everything
written before a flush is on disk in a readable form. With MCAP the pending chunk is closed
and written (MCAP keeps every completed chunk readable); with sqlite3 the transaction is
committed. What is missing after a SIGKILL is the summary and ``metadata.yaml``, which
:func:`salvage` rebuilds: it reads every complete record of the storage file and writes a new,
valid bag in its place (the damaged file is kept next to it as ``*.damaged``).
"""

from pathlib import Path
import shutil
import sqlite3

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, \
    QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
DEFAULT_QOS = Qos(QosHistory.KEEP_LAST, 10, QosReliability.RELIABLE, QosDurability.VOLATILE,
                  QosTime(0, 0), QosTime(0, 0), QosLiveliness.AUTOMATIC, QosTime(0, 0), False)


class BagError(RuntimeError):
    """A bag cannot be written or read; the message says why."""


def known_type(msgtype):
    """Tell whether ``msgtype`` (``pkg/msg/Name``) is a ROS 2 Jazzy type the bags can hold."""
    return msgtype in TYPESTORE.fielddefs


class BagWriter:
    """
    One rosbag2 bag being written.

    Parameters
    ----------
    path : str or Path
        The bag directory; it must not exist yet.
    storage : {'mcap', 'sqlite3'}

    Raises :class:`BagError` when the directory cannot be created or written.

    """

    def __init__(self, path, storage='mcap'):
        if storage not in STORAGES:
            raise BagError(f'storage must be one of {sorted(STORAGES)}, got {storage!r}')
        self.path = Path(path)
        self.storage = storage
        self.connections = {}
        self.counts = {}
        if self.path.exists():
            raise BagError(f'{self.path} exists already: a bag needs a new directory')
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.writer = Writer(self.path, version=9, storage_plugin=STORAGES[storage])
            self.writer.open()
        except OSError as error:
            raise BagError(f'cannot write a bag at {self.path}: {error.strerror or error}') \
                from error

    def add_topic(self, topic, msgtype, qos_profiles=()):
        """Register ``topic`` of ``msgtype`` with the QoS profiles its publishers offer."""
        if topic in self.connections:
            return self.connections[topic]
        if not known_type(msgtype):
            raise BagError(f'{topic}: type {msgtype} is not a ROS 2 Jazzy message type')
        connection = self.writer.add_connection(
            topic, msgtype, typestore=TYPESTORE,
            offered_qos_profiles=list(qos_profiles) or [DEFAULT_QOS])
        self.connections[topic] = connection
        self.counts[topic] = 0
        return connection

    def write(self, topic, timestamp_ns, data):
        """Write one serialized (CDR) message of a registered topic; OSError on disk errors."""
        self.writer.write(self.connections[topic], int(timestamp_ns), bytes(data))
        self.counts[topic] += 1

    def flush(self):
        """Put everything written so far on disk, readable by :func:`salvage` after a kill."""
        storage = self.writer.storage            # rosbags' storage object (rosbags 0.11)
        if storage is None:
            return
        if self.storage == 'mcap':
            if storage.chunk.bio.tell():
                storage.close_chunk()
            storage.bio.flush()
        else:
            storage.conn.commit()

    def close(self):
        """Finish the bag: summary and ``metadata.yaml``."""
        if self.writer.storage is not None:
            self.writer.close()


def _mcap_records(path):
    """Yield ``(topic, msgtype, qos yaml, timestamp ns, data)`` from a possibly cut MCAP file."""
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    schemas, channels = {}, {}
    with open(path, 'rb') as stream:
        reader = StreamReader(stream, skip_magic=False, emit_chunks=False)
        try:
            for record in reader.records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    channels[record.id] = (record.topic, schemas.get(record.schema_id),
                                           record.metadata.get('offered_qos_profiles', ''))
                elif isinstance(record, Message) and record.channel_id in channels:
                    topic, msgtype, qos = channels[record.channel_id]
                    yield topic, msgtype, qos, record.log_time, record.data
        except (McapError, EOFError, ValueError, OSError):
            return                                # the cut: everything before it is kept


def _sqlite_records(path):
    # Read-write, so that SQLite rolls the killed transaction back from its hot journal.
    connection = sqlite3.connect(path)
    try:
        topics = {row[0]: row[1:] for row in connection.execute(
            'SELECT id, name, type, offered_qos_profiles FROM topics')}
        for topic_id, timestamp, data in connection.execute(
                'SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp'):
            topic, msgtype, qos = topics[topic_id]
            yield topic, msgtype, qos, timestamp, data
    finally:
        connection.close()


def salvage(path):
    """
    Rebuild a valid bag from a recording that was killed before it closed.

    Returns ``{topic: messages kept}``. A bag that closed properly (``metadata.yaml`` present)
    is left alone. Raises :class:`BagError` when the directory holds no storage file.
    """
    from rosbags.rosbag2.metadata import parse_qos
    path = Path(path)
    if (path / 'metadata.yaml').exists():
        return {}
    files = sorted(path.glob('*.mcap')) + sorted(path.glob('*.db3'))
    if not files:
        raise BagError(f'{path} holds no .mcap or .db3 file to salvage')
    source = files[0]
    storage = 'mcap' if source.suffix == '.mcap' else 'sqlite3'
    records = _mcap_records if storage == 'mcap' else _sqlite_records
    rebuilt = path.with_name(path.name + '.salvaging')
    if rebuilt.exists():
        shutil.rmtree(rebuilt)
    writer = BagWriter(rebuilt, storage)
    for topic, msgtype, qos, timestamp, data in records(source):
        if topic not in writer.connections:
            try:
                profiles = parse_qos(qos) if qos else []
            except Exception:                     # noqa: BLE001 - any unreadable QoS text
                profiles = []
            writer.add_topic(topic, msgtype, profiles)
        writer.write(topic, timestamp, data)
    writer.close()
    counts = dict(writer.counts)
    for leftover in [source] + [source.with_name(source.name + tail)
                                for tail in ('-journal', '-wal', '-shm')]:
        if leftover.exists():
            leftover.rename(leftover.with_name(leftover.name + '.damaged'))
    for item in rebuilt.iterdir():
        item.rename(path / (path.name + item.suffix if item.suffix in ('.mcap', '.db3')
                            else item.name))
    rebuilt.rmdir()
    _point_metadata_at(path)
    return counts


def _point_metadata_at(path):
    """Rename the storage file in ``metadata.yaml`` after moving a rebuilt bag in place."""
    metadata = path / 'metadata.yaml'
    text = metadata.read_text(encoding='utf-8')
    old_name = path.name + '.salvaging'
    metadata.write_text(text.replace(old_name, path.name), encoding='utf-8')
