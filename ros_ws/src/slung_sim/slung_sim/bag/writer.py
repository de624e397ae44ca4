"""A rosbag2 (version 9) writer on rosbags: mcap or sqlite3, zstd, splitting, flushing.

Layout on disk, the same as ``ros2 bag record`` makes::

    <bag>/metadata.yaml          rewritten, atomically, each time a split file closes
    <bag>/<bag>_0.mcap           closed split files (complete, with summary and footer)
    <bag>/<bag>_1.mcap
    <bag>/<bag>_2/<bag>_2.mcap   the split being written (rosbags writes each file into
                                 a directory of its own name; it moves up on close)

Why the flush is explicit: rosbags' mcap writer keeps the open chunk in memory until it
holds 1 MiB (``storage_mcap.McapWriter.write`` closes a chunk past ``2**20`` bytes) and
its file object is buffered, so after a SIGKILL everything since the last 1 MiB would be
gone; at 1 kHz of LoadState plus WallForce that is several seconds. Its sqlite3 writer
commits once, at close, so a killed sqlite3 bag keeps nothing at all. ``BagWriter``
therefore closes the mcap chunk and flushes the file, or commits the sqlite3
transaction, every ``flush_interval_s`` (on ``write`` and on ``flush``, which the
recorder also calls from a timer), so a SIGKILL loses at most the last interval. A
flush reaches the operating system, which is what survives a killed process; it does
not ``fsync`` (a power cut may lose more).
"""
from __future__ import annotations

import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from io import StringIO
from pathlib import Path
from typing import Any, Final, Literal

from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer
from rosbags.typesys.store import Typestore
from ruamel.yaml import YAML

from slung_sim.bag.lock import remove_lock, write_lock
from slung_sim.bag.typestore import project_typestore
from slung_sim.errors import SlungSimError

#: Storage plugins by name, and the file suffix each writes.
STORAGE_PLUGINS: dict[str, StoragePlugin] = {
    'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
STORAGE_SUFFIXES: dict[str, str] = {'mcap': '.mcap', 'sqlite3': '.db3'}
COMPRESSIONS: tuple[str, ...] = ('none', 'zstd')

#: rosbag2 format version written.
BAG_VERSION: Final[Literal[9]] = 9

METADATA_FILE: str = 'metadata.yaml'


@dataclass(frozen=True)
class BagWriterOptions:
    """How a bag is written.

    Attributes
    ----------
    storage
        ``'mcap'`` (default; opens in mcap readers, Foxglove, PlotJuggler) or ``'sqlite3'``.
    compression
        ``'none'`` or ``'zstd'``. mcap compresses each chunk (standard mcap, every mcap
        reader decodes it); sqlite3 compresses each message (rosbag2's ``message`` mode).
    split_size_bytes
        Start a new file once the current one reaches this size [bytes]; 0 = never.
    split_duration_s
        Start a new file once the current one spans this much log time [s]; 0 = never.
    flush_interval_s
        Longest time data waits in memory before reaching the file [s]; bounds what a
        SIGKILL loses. Must be positive.
    """

    storage: str = 'mcap'
    compression: str = 'none'
    split_size_bytes: int = 0
    split_duration_s: float = 0.0
    flush_interval_s: float = 1.0

    def __post_init__(self) -> None:
        """Check every option at the boundary."""
        if self.storage not in STORAGE_PLUGINS:
            raise SlungSimError(
                f'storage: {self.storage!r} is not one of {sorted(STORAGE_PLUGINS)}')
        if self.compression not in COMPRESSIONS:
            raise SlungSimError(
                f'compression: {self.compression!r} is not one of {list(COMPRESSIONS)}')
        if not isinstance(self.split_size_bytes, int) or self.split_size_bytes < 0:
            raise SlungSimError(
                f'split_size_bytes: {self.split_size_bytes!r} must be an integer >= 0')
        if not math.isfinite(self.split_duration_s) or self.split_duration_s < 0.0:
            raise SlungSimError(
                f'split_duration_s: {self.split_duration_s!r} must be finite and >= 0')
        if not math.isfinite(self.flush_interval_s) or self.flush_interval_s <= 0.0:
            raise SlungSimError(
                f'flush_interval_s: {self.flush_interval_s!r} must be finite and > 0')


@dataclass
class _TopicSpec:
    """A topic to (re-)declare in every split file."""

    msgtype: str
    msgdef: str | None
    rihs01: str | None
    offered_qos_profiles: Sequence[Qos] = ()


@dataclass
class _OpenSplit:
    """The split file being written."""

    index: int
    staging_dir: Path
    writer: Writer
    connections: dict[str, Connection] = field(default_factory=dict)
    first_timestamp_ns: int | None = None
    bytes_since_flush: int = 0
    last_flush_monotonic_s: float = 0.0


def refuse_existing(path: Path) -> None:
    """Raise a clear error if ``path`` exists; a bag is never overwritten.

    Raises
    ------
    SlungSimError
        When ``path`` exists (file or directory).
    """
    if path.exists() or path.is_symlink():
        raise SlungSimError(
            f'bag output path: {str(path)!r} already exists; refusing to overwrite it '
            '(choose a new path or remove the old bag)')


def split_file_name(bag_dir: Path, index: int, storage: str) -> str:
    """Return the name of split file ``index`` of ``bag_dir``, e.g. ``run_0.mcap``."""
    return f'{bag_dir.name}_{index}{STORAGE_SUFFIXES[storage]}'


def _yaml() -> YAML:
    yaml = YAML(typ='safe')
    yaml.default_flow_style = False
    return yaml


def load_metadata(path: Path) -> dict[str, Any]:
    """Load a ``metadata.yaml`` and return its ``rosbag2_bagfile_information`` mapping."""
    document = _yaml().load(path.read_text(encoding='utf-8'))
    return dict(document['rosbag2_bagfile_information'])


def write_combined_metadata(bag_dir: Path, file_metadata: Sequence[dict[str, Any]]) -> None:
    """Write ``bag_dir/metadata.yaml`` describing every file of ``file_metadata``.

    Parameters
    ----------
    bag_dir
        The bag directory; the files named in ``file_metadata`` lie directly in it.
    file_metadata
        One ``rosbag2_bagfile_information`` mapping per file, in order, each as rosbags
        wrote it for a one-file bag (its ``relative_file_paths`` naming that file).

    Notes
    -----
    The file is written to a temporary name and renamed, so a reader (or a kill) sees
    either the previous complete metadata or the new one.
    """
    if not file_metadata:
        raise SlungSimError(f'bag {str(bag_dir)!r}: no closed file to describe')
    first = file_metadata[0]
    topics: dict[tuple[str, str], dict[str, Any]] = {}
    files: list[dict[str, Any]] = []
    start_ns = 2**63 - 1
    end_ns = 0
    total = 0
    for meta in file_metadata:
        count = int(meta['message_count'])
        total += count
        if count:
            file_start = int(meta['starting_time']['nanoseconds_since_epoch'])
            start_ns = min(start_ns, file_start)
            end_ns = max(end_ns, file_start + int(meta['duration']['nanoseconds']))
        for entry in meta['topics_with_message_count']:
            key = (entry['topic_metadata']['name'], entry['topic_metadata']['type'])
            if key in topics:
                topics[key]['message_count'] += int(entry['message_count'])
            else:
                topics[key] = {'topic_metadata': dict(entry['topic_metadata']),
                               'message_count': int(entry['message_count'])}
        files.extend(meta['files'])
    if not total:
        start_ns, end_ns = 0, 0
    combined = dict(first)
    combined.update({
        'version': BAG_VERSION,
        'relative_file_paths': [f['path'] for f in files],
        'duration': {'nanoseconds': end_ns - start_ns},
        'starting_time': {'nanoseconds_since_epoch': start_ns},
        'message_count': total,
        'topics_with_message_count': list(topics.values()),
        'files': files,
    })
    stream = StringIO()
    _yaml().dump({'rosbag2_bagfile_information': combined}, stream)
    tmp = bag_dir / (METADATA_FILE + '.tmp')
    tmp.write_text(stream.getvalue(), encoding='utf-8')
    os.replace(tmp, bag_dir / METADATA_FILE)


def promote_staged_file(bag_dir: Path, staging_dir: Path) -> dict[str, Any]:
    """Move a closed one-file bag out of its staging directory into ``bag_dir``.

    Parameters
    ----------
    bag_dir
        The bag directory.
    staging_dir
        ``bag_dir/<stem>``, holding ``<stem>.<suffix>`` and its ``metadata.yaml`` as
        rosbags' Writer left them on close.

    Returns
    -------
    dict
        That file's metadata mapping, for ``write_combined_metadata``.
    """
    meta = load_metadata(staging_dir / METADATA_FILE)
    (name,) = meta['relative_file_paths']
    os.replace(staging_dir / name, bag_dir / name)
    (staging_dir / METADATA_FILE).unlink()
    staging_dir.rmdir()
    return meta


class BagWriter:
    """Write serialized (CDR) messages into a rosbag2 bag.

    Parameters
    ----------
    path
        The bag directory to create; it must not exist.
    options
        Storage, compression, splitting and flushing.
    typestore
        Where message definitions come from; the project typestore by default.

    Examples
    --------
    >>> with BagWriter(tmp / 'run', BagWriterOptions(compression='zstd')) as bag:
    ...     bag.add_topic('/slung/load_state', 'slung_interfaces/msg/LoadState')
    ...     bag.write('/slung/load_state', stamp_ns, cdr_bytes)
    """

    def __init__(self, path: Path | str, options: BagWriterOptions | None = None,
                 typestore: Typestore | None = None) -> None:
        self.path = Path(path)
        self.options = options if options is not None else BagWriterOptions()
        self.typestore = typestore if typestore is not None else project_typestore()
        refuse_existing(self.path)
        self._topics: dict[str, _TopicSpec] = {}
        self._split: _OpenSplit | None = None
        self._closed_metadata: list[dict[str, Any]] = []
        self._next_index = 0
        self.message_counts: dict[str, int] = {}
        self._is_open = False

    # -- life cycle ------------------------------------------------------------------
    def open(self) -> None:
        """Create the bag directory and its first split file.

        Raises
        ------
        SlungSimError
            When the path exists or cannot be created.
        """
        refuse_existing(self.path)
        try:
            self.path.mkdir(parents=True)
        except FileExistsError:
            refuse_existing(self.path)
        except OSError as exc:
            raise SlungSimError(
                f'bag output path: cannot create {str(self.path)!r}: {exc.strerror}') from exc
        # While this process lives, recovery and readers leave the bag alone (bag.lock).
        try:
            write_lock(self.path)
        except OSError as exc:
            raise SlungSimError(
                f'bag output path: cannot write in {str(self.path)!r}: {exc.strerror}') from exc
        self._is_open = True
        self._open_split()

    def close(self) -> None:
        """Close the current file and write the bag's ``metadata.yaml``; the lock goes
        last, also when closing fails (a full disk): the bag is then for recovery."""
        if not self._is_open:
            return
        self._is_open = False
        try:
            self._close_split()
        finally:
            remove_lock(self.path)

    def __enter__(self) -> BagWriter:
        self.open()
        return self

    def __exit__(self, *exc_info: object) -> None:
        # Close cleanly even on an exception: what was written stays readable.
        self.close()

    @property
    def files(self) -> list[Path]:
        """Paths of the closed split files, in order."""
        return [self.path / name
                for meta in self._closed_metadata for name in meta['relative_file_paths']]

    # -- topics and messages ----------------------------------------------------------
    def add_topic(self, topic: str, msgtype: str, *, msgdef: str | None = None,
                  rihs01: str | None = None,
                  offered_qos_profiles: Sequence[Qos] = ()) -> None:
        """Declare a topic; it is declared again in every later split file.

        Parameters
        ----------
        topic
            Topic name, e.g. ``/slung/load_state``.
        msgtype
            ``pkg/msg/Name``. Without ``msgdef``/``rihs01`` the definition embedded in
            the bag is generated from the typestore.
        msgdef, rihs01
            An explicit definition and type hash (for re-writing a recovered bag).
        offered_qos_profiles
            The publishers' QoS, stored as rosbag2 stores it.

        Raises
        ------
        SlungSimError
            When the bag is not open, the topic is already declared with another type,
            or the type is unknown to the typestore and no definition was given.
        """
        self.check_topic(topic, msgtype,
                         explicit_definition=msgdef is not None and rihs01 is not None)
        if topic in self._topics:
            return
        spec = _TopicSpec(msgtype, msgdef, rihs01, tuple(offered_qos_profiles))
        self._topics[topic] = spec
        self.message_counts[topic] = 0
        assert self._split is not None
        self._declare(self._split, topic, spec)

    def check_topic(self, topic: str, msgtype: str, *, explicit_definition: bool = False) -> None:
        """Raise what :meth:`add_topic` would raise for ``topic``, declaring nothing.

        Raises
        ------
        SlungSimError
            When the bag is not open, the topic is already declared with another type,
            or the type is unknown to the typestore and no definition is given.
        """
        self._require_open()
        if topic in self._topics:
            if self._topics[topic].msgtype != msgtype:
                raise SlungSimError(
                    f'topic {topic!r}: already recorded as {self._topics[topic].msgtype}, '
                    f'cannot add it again as {msgtype}')
            return
        if not explicit_definition and msgtype not in self.typestore.fielddefs:
            raise SlungSimError(
                f'topic {topic!r}: message type {msgtype!r} is unknown to the typestore '
                '(ROS 2 Jazzy plus slung_interfaces), so its definition cannot be embedded')

    def write(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        """Write one serialized message.

        Parameters
        ----------
        topic
            A declared topic.
        timestamp_ns
            Log (receive) time [ns since the epoch of the recorder's clock].
        data
            The CDR bytes as received; written unchanged.
        """
        self._require_open()
        split = self._split
        assert split is not None
        connection = split.connections.get(topic)
        if connection is None:
            raise SlungSimError(f'topic {topic!r}: not declared with add_topic before write')
        if self._should_split(split, timestamp_ns):
            self._close_split()
            self._open_split()
            split = self._split
            assert split is not None
            connection = split.connections[topic]
        if split.first_timestamp_ns is None:
            split.first_timestamp_ns = timestamp_ns
        split.writer.write(connection, timestamp_ns, data)
        split.bytes_since_flush += len(data)
        self.message_counts[topic] += 1
        self.flush_if_due()

    def flush_if_due(self) -> bool:
        """Flush when ``flush_interval_s`` has passed since the last flush.

        Returns
        -------
        bool
            Whether it flushed.
        """
        split = self._split
        if split is None or (time.monotonic() - split.last_flush_monotonic_s
                             < self.options.flush_interval_s):
            return False
        self.flush()
        return True

    def flush(self) -> None:
        """Move everything written so far into the file (mcap chunk / sqlite3 commit).

        Called by ``write`` every ``flush_interval_s`` and by the recorder's timer, so
        that data does not wait in memory while no message arrives.
        """
        split = self._split
        if split is None:
            return
        storage = _storage_of(split)
        if isinstance(storage, McapWriter):
            # Internals of rosbags' McapWriter (checked in _open_split): the pending
            # chunk and the buffered file object.
            if storage.chunk.bio.tell():
                storage.close_chunk()
            storage.bio.flush()
        else:
            storage.conn.commit()
        split.bytes_since_flush = 0
        split.last_flush_monotonic_s = time.monotonic()

    # -- internals --------------------------------------------------------------------
    def _require_open(self) -> None:
        if not self._is_open:
            raise SlungSimError(f'bag {str(self.path)!r}: not open for writing')

    def _should_split(self, split: _OpenSplit, timestamp_ns: int) -> bool:
        if split.first_timestamp_ns is None:
            return False  # never leave a split file empty
        if (self.options.split_duration_s > 0.0 and timestamp_ns - split.first_timestamp_ns
                >= int(self.options.split_duration_s * 1e9)):
            return True
        return (self.options.split_size_bytes > 0
                and self._split_size_bytes(split) >= self.options.split_size_bytes)

    def _split_size_bytes(self, split: _OpenSplit) -> int:
        """Bytes in the current split file, counting what is still in memory."""
        storage = _storage_of(split)
        if isinstance(storage, McapWriter):
            return storage.bio.tell() + storage.chunk.bio.tell()
        return os.stat(storage.path).st_size + split.bytes_since_flush

    def _open_split(self) -> None:
        index = self._next_index
        self._next_index += 1
        stem = Path(split_file_name(self.path, index, self.options.storage)).stem
        staging_dir = self.path / stem
        writer = Writer(staging_dir, version=BAG_VERSION,
                        storage_plugin=STORAGE_PLUGINS[self.options.storage])
        if self.options.compression == 'zstd':
            mode = (CompressionMode.STORAGE if self.options.storage == 'mcap'
                    else CompressionMode.MESSAGE)
            writer.set_compression(mode, CompressionFormat.ZSTD)
        writer.open()
        storage = writer.storage
        needed = (('chunk', 'close_chunk', 'bio') if self.options.storage == 'mcap'
                  else ('conn',))
        if not (isinstance(storage, (McapWriter, Sqlite3Writer))
                and all(hasattr(storage, name) for name in needed)):
            writer.abort()
            raise SlungSimError(
                f'rosbags {self.options.storage} writer: lacks {needed}, which the '
                'periodic flush relies on; this rosbags version is not supported')
        split = _OpenSplit(index, staging_dir, writer,
                           last_flush_monotonic_s=time.monotonic())
        for topic, spec in self._topics.items():
            self._declare(split, topic, spec)
        self._split = split

    def _declare(self, split: _OpenSplit, topic: str, spec: _TopicSpec) -> None:
        split.connections[topic] = split.writer.add_connection(
            topic, spec.msgtype, typestore=self.typestore, msgdef=spec.msgdef,
            rihs01=spec.rihs01, offered_qos_profiles=spec.offered_qos_profiles)

    def _close_split(self) -> None:
        split, self._split = self._split, None
        if split is None:
            return
        split.writer.close()
        self._closed_metadata.append(promote_staged_file(self.path, split.staging_dir))
        write_combined_metadata(self.path, self._closed_metadata)


def _storage_of(split: _OpenSplit) -> McapWriter | Sqlite3Writer:
    """The open split's storage plugin, one of the two _open_split accepted."""
    storage = split.writer.storage
    if not isinstance(storage, (McapWriter, Sqlite3Writer)):
        raise SlungSimError(f'bag split {split.index}: its storage is not open')
    return storage
