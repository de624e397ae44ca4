"""Read rosbag2 bags (mcap or sqlite3, split or not) into raw messages or numpy arrays.

Every tool and test reads bags through this module, so errors are worded once: a
missing path, a bag left unclosed by a killed recorder (with the command that repairs
it), a corrupt file and a message type that can be neither found nor parsed each get a
``SlungSimError`` naming the bag and what is wrong.
"""
from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.interfaces import Connection, MessageDefinitionFormat
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_types_from_idl
from rosbags.typesys.store import Typestore

from slung_sim.bag.lock import being_recorded_reason, live_writer
from slung_sim.bag.typestore import project_typestore, register_message_definition
from slung_sim.bag.upgrade import outdated_definitions, typestore_for_bag
from slung_sim.bag.writer import METADATA_FILE, load_metadata
from slung_sim.errors import SlungSimError

#: The command that makes a killed recorder's bag readable again.
RECOVER_COMMAND: str = 'slung-bag-recover'

MCAP_MAGIC: bytes = b'\x89MCAP0\r\n'
TIME_TYPES: frozenset[str] = frozenset({'builtin_interfaces/msg/Time'})


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag.

    Attributes
    ----------
    name
        Topic name.
    msgtype
        ``pkg/msg/Name``.
    message_count
        Messages recorded on it [-].
    """

    name: str
    msgtype: str
    message_count: int


@dataclass(frozen=True)
class RawMessage:
    """One recorded message, still serialized.

    Attributes
    ----------
    topic, msgtype
        Where and what it was.
    log_time_ns
        When the recorder received it [ns].
    data
        Its CDR bytes as recorded.
    """

    topic: str
    msgtype: str
    log_time_ns: int
    data: bytes


def one_line(exc: BaseException) -> str:
    """An exception's text on one line (CLI errors are one line)."""
    return ' '.join(str(exc).split())


def unfinished_storage_files(path: Path) -> list[Path]:
    """Return the mcap/sqlite3 files of a bag that a killed recorder left unclosed.

    An unclosed mcap file starts with the mcap magic but has no footer magic at its
    end (a file without the starting magic is not mcap at all, and is reported as
    corrupt when opened, not as unclosed); an unclosed sqlite3 file is
    one that ``metadata.yaml`` does not list (the recorder lists a file when it closes
    it), or any storage file of a bag that has no ``metadata.yaml`` at all.

    Parameters
    ----------
    path
        A bag directory or a single ``.mcap`` / ``.db3`` file.
    """
    if path.is_file():
        return [path] if path.suffix == '.mcap' and not _mcap_has_footer(path) else []
    storage = sorted(p for p in path.rglob('*') if p.suffix in ('.mcap', '.db3')
                     and p.is_file())
    listed: set[str] | None = set()
    if (path / METADATA_FILE).is_file():
        try:
            listed = {Path(x).name
                      for x in load_metadata(path / METADATA_FILE)['relative_file_paths']}
        except Exception:  # unreadable metadata: the reader reports it as corrupt
            listed = None
    unfinished = []
    for file in storage:
        if file.suffix == '.mcap':
            if not _mcap_has_footer(file):
                unfinished.append(file)
        elif file.parent != path or (listed is not None and file.name not in listed):
            unfinished.append(file)
    return unfinished


#: The first bytes of an sqlite3 file.
SQLITE_MAGIC: bytes = b'SQLite format 3\x00'


def _without_metadata_reason(path: Path) -> str:
    """Why a directory without ``metadata.yaml`` cannot be read, naming its files."""
    storage = sorted(p for p in path.rglob('*') if p.suffix in ('.mcap', '.db3')
                     and p.is_file())
    if not storage:
        return (f'bag {str(path)!r}: a directory without metadata.yaml and without '
                'mcap/db3 files is not a bag')
    unreadable = []
    for file in storage:
        magic = MCAP_MAGIC if file.suffix == '.mcap' else SQLITE_MAGIC
        try:
            with file.open('rb') as stream:
                head = stream.read(len(magic))
        except OSError as error:
            unreadable.append(f'{file.name} ({error.strerror})')
            continue
        if head != magic:
            kind = 'mcap' if file.suffix == '.mcap' else 'sqlite3'
            unreadable.append(f'{file.name} (not {kind}: it does not start with the '
                              f'{kind} magic)')
    if unreadable:
        return (f'bag {str(path)!r}: unreadable storage file(s): {", ".join(unreadable)}, '
                'and no metadata.yaml')
    return (f'bag {str(path)!r}: {", ".join(f.name for f in storage)} without '
            f'metadata.yaml; run `{RECOVER_COMMAND} {path}` to rebuild it')


def _mcap_has_footer(path: Path) -> bool:
    """False only for a file that starts as mcap and lacks the closing magic."""
    try:
        with path.open('rb') as stream:
            if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                return True  # not mcap: let the reader call it corrupt
            size = stream.seek(0, 2)
            if size < 2 * len(MCAP_MAGIC):
                return False
            stream.seek(-len(MCAP_MAGIC), 2)
            return stream.read(len(MCAP_MAGIC)) == MCAP_MAGIC
    except OSError:
        return True


class BagReader:
    """An open bag: its topics and its messages, in log-time order.

    Parameters
    ----------
    path
        A bag directory (with ``metadata.yaml``) or one ``.mcap`` / ``.db3`` file.
    typestore
        Where message classes come from; the project typestore by default. Types the
        store lacks are registered from the definitions the bag embeds.

    Raises
    ------
    SlungSimError
        When the path is missing, the bag is unclosed or corrupt, or a type is unknown.
    """

    def __init__(self, path: Path | str, typestore: Typestore | None = None) -> None:
        self.path = Path(path)
        self.typestore = typestore if typestore is not None else project_typestore()
        if not self.path.exists():
            raise SlungSimError(f'bag {str(self.path)!r}: no such file or directory')
        recorder = live_writer(self.path)
        if recorder is not None:
            raise SlungSimError(being_recorded_reason(self.path, recorder))
        unfinished = unfinished_storage_files(self.path)
        if unfinished:
            raise SlungSimError(
                f'bag {str(self.path)!r}: {[str(f) for f in unfinished]} were not closed '
                f'(the recorder was killed?); run `{RECOVER_COMMAND} {self.path}` to make '
                'it readable')
        if self.path.is_dir() and not (self.path / 'metadata.yaml').is_file():
            raise SlungSimError(_without_metadata_reason(self.path))
        self._reader = Reader(self.path)
        try:
            self._reader.open()
        except Exception as exc:
            hint = (f' (if only metadata.yaml is damaged, `{RECOVER_COMMAND} {self.path}` '
                    'rebuilds it from the storage files)' if self.path.is_dir() else '')
            raise SlungSimError(
                f'bag {str(self.path)!r}: corrupt or unreadable: {one_line(exc)}{hint}') from exc
        try:
            #: ``{msgtype: the bag's definition}`` of project types recorded with another
            #: definition than the installed one (an older contract): decoded with the
            #: bag's own (``bag.upgrade``), so this reader's typestore is the bag's.
            self.outdated_types: dict[str, str] = outdated_definitions({
                c.msgtype: c.msgdef.data for c in self._reader.connections
                if c.msgdef.format == MessageDefinitionFormat.MSG}, self.typestore)
            if self.outdated_types:
                self.typestore = typestore_for_bag(self.outdated_types, self.typestore)
            for connection in self._reader.connections:
                self._ensure_type(connection)
        except SlungSimError:
            self._reader.close()
            raise

    def _ensure_type(self, connection: Connection) -> None:
        if connection.msgtype in self.typestore.fielddefs:
            return
        msgdef = connection.msgdef
        if msgdef.format == MessageDefinitionFormat.IDL:
            try:
                self.typestore.register(get_types_from_idl(msgdef.data))
            except Exception as exc:
                raise SlungSimError(
                    f'bag {str(self.path)!r}: topic {connection.topic!r} has type '
                    f'{connection.msgtype!r} whose embedded IDL does not parse: {exc}') from exc
            return
        try:
            register_message_definition(self.typestore, connection.msgtype, msgdef.data)
        except SlungSimError as exc:
            raise SlungSimError(f'bag {str(self.path)!r}: topic {connection.topic!r}: {exc}') \
                from exc

    # -- context manager ----------------------------------------------------------------
    def close(self) -> None:
        """Close the bag's files."""
        if self._reader.is_open:
            self._reader.close()

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    # -- contents -----------------------------------------------------------------------
    @property
    def topics(self) -> dict[str, TopicInfo]:
        """Topics by name, with type and message count."""
        counts: dict[str, int] = {}
        types: dict[str, str] = {}
        for connection in self._reader.connections:
            counts[connection.topic] = counts.get(connection.topic, 0) + connection.msgcount
            types[connection.topic] = connection.msgtype
        return {name: TopicInfo(name, types[name], counts[name]) for name in sorted(counts)}

    @property
    def start_time_ns(self) -> int:
        """Log time of the first message [ns]."""
        return int(self._reader.start_time)

    @property
    def end_time_ns(self) -> int:
        """Log time just after the last message [ns]."""
        return int(self._reader.end_time)

    @property
    def message_count(self) -> int:
        """Messages in the bag [-]."""
        return int(self._reader.message_count)

    def messages(self, topics: Iterable[str] | None = None, start_ns: int | None = None,
                 stop_ns: int | None = None) -> Iterator[RawMessage]:
        """Yield raw messages in log-time order.

        Parameters
        ----------
        topics
            Only these topics (all when None). A topic the bag lacks is an error.
        start_ns, stop_ns
            Only log times in ``[start_ns, stop_ns)`` [ns].
        """
        connections = self._connections(topics)
        if not connections:
            return
        try:
            for connection, timestamp, data in self._reader.messages(
                    connections, start=start_ns, stop=stop_ns):
                yield RawMessage(connection.topic, connection.msgtype, int(timestamp),
                                 bytes(data))
        except SlungSimError:
            raise
        except Exception as exc:
            raise SlungSimError(
                f'bag {str(self.path)!r}: corrupt data while reading messages: {one_line(exc)}') \
                from exc

    def deserialize(self, message: RawMessage) -> Any:
        """Decode a raw message into a rosbags message object."""
        try:
            return self.typestore.deserialize_cdr(message.data, message.msgtype)
        except Exception as exc:
            raise SlungSimError(
                f'bag {str(self.path)!r}: a {message.msgtype} message on {message.topic!r} '
                f'at log time {message.log_time_ns} ns does not decode: {exc}') from exc

    def _connections(self, topics: Iterable[str] | None) -> list[Connection]:
        if topics is None:
            return list(self._reader.connections)
        wanted = set(topics)
        known = {c.topic for c in self._reader.connections}
        missing = sorted(wanted - known)
        if missing:
            raise SlungSimError(
                f'bag {str(self.path)!r}: no topic {missing}; it holds {sorted(known)}')
        return [c for c in self._reader.connections if c.topic in wanted]

    def read_topic_arrays(self, topic: str) -> dict[str, np.ndarray]:
        """Return one topic's messages as numpy arrays, one per flattened field.

        Parameters
        ----------
        topic
            A topic of the bag.

        Returns
        -------
        dict of str to numpy.ndarray
            Each array has shape (N,) for N messages, in log-time order:

            - ``log_time_ns`` (int64): receive time [ns];
            - ``stamp_ns`` (int64) and ``stamp_s`` (float64): ``header.stamp``, when the
              type has a header;
            - every leaf field by its dotted path, e.g. ``swing_angle_rad``,
              ``centre_position_m.y``, ``header.frame_id``; a ``builtin_interfaces/Time``
              field becomes one int64 [ns]; strings are ``str`` arrays; variable-length
              sequences are object arrays of numpy arrays.
        """
        columns: dict[str, list[Any]] = {'log_time_ns': []}
        for message in self.messages([topic]):
            columns['log_time_ns'].append(message.log_time_ns)
            row = flatten_message(self.deserialize(message), self.typestore)
            for name, value in row.items():
                columns.setdefault(name, []).append(value)
        arrays: dict[str, np.ndarray] = {}
        for name, values in columns.items():
            arrays[name] = _to_array(values)
        if 'header.stamp' in arrays:
            arrays['stamp_ns'] = arrays['header.stamp']
            arrays['stamp_s'] = arrays['header.stamp'] * 1e-9
        elif len(arrays['log_time_ns']) == 0:
            arrays['stamp_ns'] = np.zeros(0, dtype=np.int64)
            arrays['stamp_s'] = np.zeros(0, dtype=np.float64)
        return arrays


def _to_array(values: list[Any]) -> np.ndarray:
    if values and isinstance(values[0], np.ndarray):
        out = np.empty(len(values), dtype=object)
        for i, value in enumerate(values):
            out[i] = value
        return out
    if values and isinstance(values[0], str):
        return np.asarray(values, dtype=str)
    if values and isinstance(values[0], bool):
        return np.asarray(values, dtype=bool)
    if values and isinstance(values[0], int):
        return np.asarray(values, dtype=np.int64 if max(values) < 2**63 else np.uint64)
    return np.asarray(values, dtype=np.float64)


def flatten_message(message: Any, typestore: Typestore, prefix: str = '') -> dict[str, Any]:
    """Flatten a rosbags message into ``{dotted.field.path: leaf value}``.

    ``builtin_interfaces/msg/Time`` fields become one integer [ns]; nested messages
    are walked; sequences of numbers become numpy arrays.
    """
    msgtype = message.__msgtype__
    if msgtype in TIME_TYPES:
        return {prefix.rstrip('.'): int(message.sec) * 1_000_000_000 + int(message.nanosec)}
    _, fields = typestore.fielddefs[msgtype]
    row: dict[str, Any] = {}
    for name, _ in fields:
        value = getattr(message, name)
        path = f'{prefix}{name}'
        if hasattr(value, '__msgtype__'):
            row.update(flatten_message(value, typestore, path + '.'))
        elif isinstance(value, np.ndarray):
            row[path] = value.copy()
        elif isinstance(value, (list, tuple)):
            row[path] = np.asarray(value, dtype=object)
        else:
            row[path] = value
    return row


def list_topics(path: Path | str) -> dict[str, TopicInfo]:
    """Return the topics of the bag at ``path`` (see ``BagReader.topics``)."""
    with BagReader(path) as bag:
        return bag.topics


def read_topic_arrays(path: Path | str, topic: str) -> dict[str, np.ndarray]:
    """Return one topic of the bag at ``path`` as arrays (see ``BagReader.read_topic_arrays``)."""
    with BagReader(path) as bag:
        return bag.read_topic_arrays(topic)
