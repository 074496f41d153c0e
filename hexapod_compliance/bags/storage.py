# Copyright 2026 The hexapod_compliance authors
# SPDX-License-Identifier: Apache-2.0
"""
Writing rosbag2 bags that survive a kill, and mending the ones that did not close.

:class:`BagWriter` wraps ``rosbags.rosbag2.Writer`` (rosbag2 format 9, ``mcap`` or ``sqlite3``
storage, the message definitions of ROS 2 Jazzy) and adds :meth:`BagWriter.flush`: everything
written before a flush is on disk in a readable form. With MCAP the pending chunk is closed
and written (MCAP keeps every completed chunk readable); with sqlite3 the transaction is
committed. What is missing after a SIGKILL is the summary and ``metadata.yaml``, which
:func:`salvage` rebuilds: it reads every complete record of the storage files and writes a new,
valid bag in their place (the damaged files are kept next to it as ``*.damaged``). A kill
in the middle of a split leaves a finished file that ``metadata.yaml`` does not list yet;
:func:`salvage` lists it too.

A bag is split into files as ``ros2 bag record --max-bag-size/--max-bag-duration`` does: one
directory, files ``<name>_0.mcap``, ``<name>_1.mcap``, ... and one ``metadata.yaml`` that
lists them. Each file is written by its own rosbags writer in a sub-directory ``<name>_<i>/``
and moved up when it is complete, so that every finished file is a closed, valid storage file.
"""

from pathlib import Path
import shutil
import sqlite3
import struct

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, \
    QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores
import yaml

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
    One rosbag2 bag being written, split into files by size or duration if asked.

    Parameters
    ----------
    path : str or Path
        The bag directory; it must not exist yet.
    storage : {'mcap', 'sqlite3'}
    max_file_bytes : int
        Start a new file at the first flush after the current one reached this size (0: never).
    max_file_duration_ns : int
        Start a new file with the first message this long after the current file's first one
        (0: never).

    Raises :class:`BagError` when the directory cannot be created or written.

    """

    def __init__(self, path, storage='mcap', max_file_bytes=0, max_file_duration_ns=0):
        if storage not in STORAGES:
            raise BagError(f'storage must be one of {sorted(STORAGES)}, got {storage!r}')
        if max_file_bytes < 0 or max_file_duration_ns < 0:
            raise BagError('split limits must be >= 0 (0: no split)')
        self.path = Path(path)
        self.storage = storage
        self.max_file_bytes = int(max_file_bytes)
        self.max_file_duration_ns = int(max_file_duration_ns)
        self.topics = {}                    # topic -> (msgtype, offered QoS profiles)
        self.counts = {}
        self.finished = []                  # bag information of each finished file
        self.writer = None
        if self.path.exists():
            raise BagError(f'{self.path} exists already: a bag needs a new directory')
        try:
            self.path.mkdir(parents=True)
            self._open_file()
        except OSError as error:
            raise BagError(f'cannot write a bag at {self.path}: {error.strerror or error}') \
                from error

    def _open_file(self):
        """Open file ``<name>_<i>`` in its own sub-directory, with every topic known so far."""
        self.writer = Writer(self.path / f'{self.path.name}_{len(self.finished)}', version=9,
                             storage_plugin=STORAGES[self.storage])
        self.writer.open()
        self.connections = {}
        self.file_start_ns = None
        for topic, (msgtype, profiles) in self.topics.items():
            self._connect(topic, msgtype, profiles)

    def _connect(self, topic, msgtype, profiles):
        self.connections[topic] = self.writer.add_connection(
            topic, msgtype, typestore=TYPESTORE, offered_qos_profiles=profiles)

    def _close_file(self):
        """Close the current file, move it up into the bag and list it in ``metadata.yaml``."""
        self.writer.close()
        directory = self.writer.path
        metadata = yaml.safe_load((directory / 'metadata.yaml').read_text(encoding='utf-8'))
        for item in directory.iterdir():
            if item.name != 'metadata.yaml':
                item.rename(self.path / item.name)
        (directory / 'metadata.yaml').unlink()
        directory.rmdir()
        self.writer = None
        self.finished.append(metadata['rosbag2_bagfile_information'])
        write_metadata(self.path, self.finished)

    def add_topic(self, topic, msgtype, qos_profiles=()):
        """Register ``topic`` of ``msgtype`` with the QoS profiles its publishers offer."""
        if topic in self.topics:
            return
        if not known_type(msgtype):
            raise BagError(f'{topic}: type {msgtype} is not a ROS 2 Jazzy message type')
        self.topics[topic] = (msgtype, list(qos_profiles) or [DEFAULT_QOS])
        self.counts[topic] = 0
        self._connect(topic, *self.topics[topic])

    def write(self, topic, timestamp_ns, data):
        """Write one serialized (CDR) message of a registered topic; OSError on disk errors."""
        timestamp_ns = int(timestamp_ns)
        if self.file_start_ns is None:
            self.file_start_ns = timestamp_ns
        elif self.max_file_duration_ns and \
                timestamp_ns - self.file_start_ns >= self.max_file_duration_ns:
            self.split()
            self.file_start_ns = timestamp_ns
        self.writer.write(self.connections[topic], timestamp_ns, bytes(data))
        self.counts[topic] += 1

    def split(self):
        """Finish the current file and go on in a new one."""
        self._close_file()
        self._open_file()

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
        if self.max_file_bytes and storage.path.stat().st_size >= self.max_file_bytes:
            self.split()

    def close(self):
        """Finish the bag: the last file's summary, then ``metadata.yaml`` listing every file."""
        if self.writer is None:
            return
        self._close_file()


def write_metadata(path, parts):
    """
    Write the ``metadata.yaml`` of the bag at ``path`` made of ``parts``.

    Each part is rosbag2 bag information (as in a ``metadata.yaml``) of one or more files: a
    finished file's own, or that of the files a killed recording had finished. Files and
    paths are concatenated, message counts summed per topic, the time span is their union.
    """
    topics, counts = {}, {}
    for part in parts:
        for entry in part['topics_with_message_count']:
            name = entry['topic_metadata']['name']
            topics.setdefault(name, entry['topic_metadata'])
            counts[name] = counts.get(name, 0) + entry['message_count']
    spans = [(f['starting_time']['nanoseconds_since_epoch'], f['duration']['nanoseconds'])
             for part in parts for f in part['files'] if f['message_count']]
    start = min(begin for begin, _ in spans) if spans else 0
    information = dict(parts[-1])
    information.update({
        'relative_file_paths': [name for part in parts for name in part['relative_file_paths']],
        'files': [entry for part in parts for entry in part['files']],
        'starting_time': {'nanoseconds_since_epoch': start},
        'duration': {'nanoseconds': max(b + d for b, d in spans) - start if spans else 0},
        'message_count': sum(counts.values()),
        'topics_with_message_count': [{'topic_metadata': metadata, 'message_count': counts[name]}
                                      for name, metadata in topics.items()],
    })
    temporary = path / 'metadata.yaml.tmp'
    temporary.write_text(yaml.safe_dump({'rosbag2_bagfile_information': information},
                                        default_flow_style=False), encoding='utf-8')
    temporary.replace(path / 'metadata.yaml')


def read_metadata(path):
    """Return the bag information of ``path/metadata.yaml`` (None when there is none)."""
    metadata = Path(path) / 'metadata.yaml'
    if not metadata.exists():
        return None
    return yaml.safe_load(metadata.read_text(encoding='utf-8'))['rosbag2_bagfile_information']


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
        except (McapError, EOFError, ValueError, OSError, struct.error):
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


def _file_index(file):
    """Sort key of a storage file ``<name>_<i>.<ext>``: by ``i`` (files named otherwise last)."""
    index = file.stem.rsplit('_', 1)[-1]
    return (0, int(index), file.name) if index.isdigit() else (1, 0, file.name)


def _unlisted_files(path, listed):
    """
    Return the storage files of the bag at ``path`` that ``listed`` lacks, in file order.

    They are the file a killed recording was writing (in ``<name>_<i>/``) and a finished file
    that the kill caught after it was moved up into the bag, before ``metadata.yaml`` listed it.
    """
    patterns = ('*.mcap', '*.db3', '*/*.mcap', '*/*.db3')
    found = [f for pattern in patterns for f in path.glob(pattern)
             if f.name not in listed and not f.parent.name.endswith('.salvaging')]
    return sorted(found, key=_file_index)


def _rebuild(path, source):
    """
    Write the complete records of ``source`` anew as file ``source.name`` of the bag at ``path``.

    The file it was read from (and, for the one being written, its sub-directory's journal and
    metadata) is kept as ``*.damaged``. Returns the bag information of the new file.
    """
    from rosbags.rosbag2.metadata import parse_qos
    storage = 'mcap' if source.suffix == '.mcap' else 'sqlite3'
    records = _mcap_records if storage == 'mcap' else _sqlite_records
    rebuilt = path / (source.stem + '.salvaging')
    if rebuilt.exists():
        shutil.rmtree(rebuilt)
    writer = BagWriter(rebuilt, storage)
    for topic, msgtype, qos, timestamp, data in records(source):
        if topic not in writer.topics:
            try:
                profiles = parse_qos(qos) if qos else []
            except Exception:                     # noqa: BLE001 - any unreadable QoS text
                profiles = []
            writer.add_topic(topic, msgtype, profiles)
        writer.write(topic, timestamp, data)
    writer.close()
    if source.parent == path:                     # finished, moved up, not listed
        source.rename(path / (source.name + '.damaged'))
        if (path / source.stem).is_dir():         # its sub-directory, left with its metadata
            shutil.rmtree(path / source.stem)
    else:                                         # the cut file, its journal, any metadata
        for leftover in source.parent.iterdir():
            leftover.rename(path / (leftover.name + '.damaged'))
        source.parent.rmdir()
    information = writer.finished[0]
    (rebuilt / information['relative_file_paths'][0]).rename(path / source.name)
    shutil.rmtree(rebuilt)
    information['relative_file_paths'] = [source.name]
    information['files'] = [dict(information['files'][0], path=source.name)]
    return information


def salvage(path):
    """
    Rebuild a valid bag from a recording that was killed before it closed.

    The files ``metadata.yaml`` lists are kept as they are; every other storage file (the one
    being written, or one finished but not yet listed when the kill came) is read up to its last
    complete record and written anew. Returns ``{topic: messages in the bag}``; a bag that closed
    properly is left alone (``{}``). Raises :class:`BagError` when the directory holds no
    storage file.
    """
    path = Path(path)
    finished = read_metadata(path)               # the files listed before the kill
    sources = _unlisted_files(path, set(finished['relative_file_paths']) if finished else set())
    if not sources:
        if finished is not None:
            return {}
        raise BagError(f'{path} holds no .mcap or .db3 file to salvage')
    parts = ([finished] if finished else []) + [_rebuild(path, source) for source in sources]
    write_metadata(path, parts)
    return {entry['topic_metadata']['name']: entry['message_count']
            for entry in read_metadata(path)['topics_with_message_count']}
