"""Make a bag left by a killed recorder readable again (``slung-bag-recover BAG``).

What a SIGKILL leaves (see ``writer.py`` for the layout): the closed split files and a
``metadata.yaml`` for them, plus the split being written, still in its staging
directory ``<bag>/<bag>_<k>/``:

- mcap: a file without summary or footer, whose complete chunks hold everything up to
  the last flush (the writer closes a chunk every ``flush_interval_s``). rosbags'
  reader refuses a file without footer; ``mcap``'s stream reader reads it record by
  record, and recovery re-writes every message of every complete chunk, byte for
  byte with its log time, into a new complete file. The torn last chunk (what was not
  yet flushed) is all that is lost. The original is kept beside it as ``*.killed``.
- sqlite3: a database whose last transaction was open. The writer commits every
  ``flush_interval_s``, so everything up to the last commit is in the database; on
  the first read-write open SQLite rolls the hot ``-journal`` back, which is what
  recovery does before it moves the file up. (rosbags' own sqlite3 writer commits only
  at close, so without that periodic commit a killed sqlite3 bag keeps nothing.)

Finally ``metadata.yaml`` is rebuilt from the content of every complete file.
"""
from __future__ import annotations

import os
import re
import shutil
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from rosbags.interfaces import Connection, ConnectionExtRosbag2
from rosbags.rosbag2 import Reader, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.rosbag2.metadata import parse_qos

from slung_sim.bag.lock import being_recorded_reason, live_writer, remove_lock
from slung_sim.bag.reader import unfinished_storage_files
from slung_sim.bag.typestore import project_typestore, register_message_definition
from slung_sim.bag.writer import BAG_VERSION, promote_staged_file, write_combined_metadata
from slung_sim.errors import SlungSimError

ZSTD_MAGIC: bytes = b'\x28\xb5\x2f\xfd'
KILLED_SUFFIX: str = '.killed'


@dataclass(frozen=True)
class RecoveredFile:
    """What recovery did to one unclosed file.

    Attributes
    ----------
    original
        The unclosed file as the recorder left it (for mcap, the copy kept beside the
        recovered file as ``*.mcap.killed``).
    recovered
        The complete file now listed in ``metadata.yaml``.
    message_count
        Messages recovered [-].
    discarded_bytes
        Bytes of the torn tail that held no complete chunk (mcap) [bytes].
    """

    original: Path
    recovered: Path
    message_count: int
    discarded_bytes: int


@dataclass(frozen=True)
class _McapContent:
    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    messages: list[Message]
    compression: str
    complete_bytes: int


def read_complete_chunks(path: Path) -> _McapContent:
    """Read every record of every complete chunk of a possibly torn mcap file.

    Returns
    -------
    _McapContent
        Schemas, channels and messages in file order, the chunk compression seen and
        the offset just after the last complete record.
    """
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    compression = ''
    complete_bytes = 0
    with path.open('rb') as stream:
        reader = StreamReader(stream, emit_chunks=True, record_size_limit=None)
        records = reader.records
        while True:
            try:
                record = next(records)
            except StopIteration:
                break
            except Exception:  # the torn tail: a truncated record or chunk
                break
            complete_bytes = stream.tell()
            inner = breakup_chunk(record) if isinstance(record, Chunk) else [record]
            if isinstance(record, Chunk) and record.compression:
                compression = record.compression
            for item in inner:
                if isinstance(item, Schema):
                    schemas[item.id] = item
                elif isinstance(item, Channel):
                    channels[item.id] = item
                elif isinstance(item, Message):
                    messages.append(item)
    return _McapContent(schemas, channels, messages, compression, complete_bytes)


def _rosbag2_ext(connection: Connection) -> ConnectionExtRosbag2:
    """The rosbag2 part of a connection read from a rosbag2 file (never a rosbag1 one)."""
    if not isinstance(connection.ext, ConnectionExtRosbag2):
        raise SlungSimError(f'topic {connection.topic!r}: not a rosbag2 connection')
    return connection.ext


def _qos_of(channel: Channel) -> list[Any]:
    text = channel.metadata.get('offered_qos_profiles', '')
    try:
        return parse_qos(text) if text else []
    except Exception:
        return []  # unparsable QoS metadata should not cost the messages


def _rewrite_mcap(original: Path, staging_dir: Path) -> tuple[int, int]:
    """Write the complete chunks of ``original`` as a new one-file bag in ``staging_dir``.

    Returns
    -------
    (int, int)
        Messages written, and bytes of ``original`` after its last complete record.
    """
    content = read_complete_chunks(original)
    store = project_typestore()
    writer = Writer(staging_dir, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
    if content.compression == 'zstd':
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    writer.open()
    try:
        connections = {}
        for channel_id, channel in content.channels.items():
            schema = content.schemas.get(channel.schema_id)
            if schema is None:
                raise SlungSimError(
                    f'recovery of {str(original)!r}: channel {channel.topic!r} names schema '
                    f'{channel.schema_id}, which the file does not hold')
            msgtype = schema.name
            msgdef = schema.data.decode('utf-8')
            register_message_definition(store, msgtype, msgdef)
            connections[channel_id] = writer.add_connection(
                channel.topic, msgtype, msgdef=msgdef, rihs01=store.hash_rihs01(msgtype),
                offered_qos_profiles=_qos_of(channel))
        for message in content.messages:
            if message.channel_id in connections:
                writer.write(connections[message.channel_id], message.log_time, message.data)
        count = sum(writer.counts.values())
        writer.close()
    except BaseException:
        writer.abort()
        raise
    return count, original.stat().st_size - content.complete_bytes


def _rollback_sqlite(path: Path) -> int:
    """Roll back the open transaction of a killed sqlite3 file; return its message count."""
    try:
        connection = sqlite3.connect(str(path))
        try:
            (check,) = connection.execute('PRAGMA integrity_check').fetchone()
            if check != 'ok':
                raise SlungSimError(
                    f'recovery of {str(path)!r}: the sqlite3 database fails its integrity '
                    f'check: {check}')
            (count,) = connection.execute('SELECT COUNT(*) FROM messages').fetchone()
        finally:
            connection.close()
    except sqlite3.DatabaseError as exc:
        raise SlungSimError(f'recovery of {str(path)!r}: not a readable sqlite3 database: '
                            f'{exc}') from exc
    return int(count)


def file_metadata(bag_dir: Path, file: Path) -> dict[str, Any]:
    """Describe one complete storage file as a one-file ``rosbag2_bagfile_information``."""
    reader = Reader(file)
    try:
        reader.open()
    except Exception as exc:
        raise SlungSimError(f'recovery of {str(bag_dir)!r}: {file.name} is unreadable even '
                            f'after recovery: {exc}') from exc
    try:
        compressed = False
        if file.suffix == '.db3':
            first = next(reader.messages(), None)
            compressed = first is not None and bytes(first[2][:4]) == ZSTD_MAGIC
        count = reader.message_count
        start = reader.start_time if count else 0
        duration = reader.end_time - reader.start_time - 1 if count else 0
        topics = [{
            'topic_metadata': {
                'name': c.topic, 'type': c.msgtype,
                'serialization_format': _rosbag2_ext(c).serialization_format,
                'offered_qos_profiles': _dump_qos(_rosbag2_ext(c).offered_qos_profiles),
                'type_description_hash': c.digest,
            },
            'message_count': c.msgcount,
        } for c in reader.connections]
    finally:
        reader.close()
    return {
        'version': BAG_VERSION,
        'storage_identifier': 'mcap' if file.suffix == '.mcap' else 'sqlite3',
        'relative_file_paths': [file.name],
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': topics,
        'compression_format': 'zstd' if compressed else '',
        'compression_mode': 'message' if compressed else '',
        'files': [{'path': file.name, 'starting_time': {'nanoseconds_since_epoch': start},
                   'duration': {'nanoseconds': duration}, 'message_count': count}],
        'custom_data': None,
        'ros_distro': 'rosbags',
    }


def _dump_qos(profiles: list[Any]) -> Any:
    from rosbags.rosbag2.metadata import dump_qos_v9
    return dump_qos_v9(list(profiles))


def _split_order(file: Path) -> tuple[int, str]:
    match = re.search(r'_(\d+)$', file.stem)
    return (int(match.group(1)) if match else -1, file.name)


def _metadata_is_readable(bag_dir: Path) -> bool:
    try:
        reader = Reader(bag_dir)
        reader.open()
    except Exception:
        return False
    reader.close()
    return True


def _recover_single_mcap(file: Path) -> list[RecoveredFile]:
    """Repair one unclosed ``.mcap`` file in place (the original kept as ``*.killed``)."""
    if file.suffix != '.mcap':
        raise SlungSimError(f'bag {str(file)!r}: only a bag directory or an .mcap file can '
                            'be recovered')
    if not unfinished_storage_files(file):
        return []
    staging = file.parent / file.stem
    if staging.exists():
        raise SlungSimError(f'recovery of {str(file)!r}: {str(staging)!r} exists and is '
                            'needed as a scratch directory; move it away')
    recorder = live_writer(file)
    if recorder is not None:
        raise SlungSimError(being_recorded_reason(file, recorder))
    backup = file.parent / (file.name + KILLED_SUFFIX)
    os.replace(file, backup)
    count, discarded = _rewrite_mcap_or_restore(backup, staging, file)
    promote_staged_file(file.parent, staging)
    return [RecoveredFile(backup, file, count, discarded)]


def _rewrite_mcap_or_restore(backup: Path, staging: Path, original: Path) -> tuple[int, int]:
    """:func:`_rewrite_mcap`; if that fails (a full disk), the staging folder is removed
    and the unclosed file put back where it was, so the bag is as before and recovery can
    be run again once the cause is gone."""
    try:
        return _rewrite_mcap(backup, staging)
    except BaseException as exc:
        shutil.rmtree(staging, ignore_errors=True)
        original.parent.mkdir(parents=True, exist_ok=True)
        os.replace(backup, original)
        if isinstance(exc, OSError):
            raise SlungSimError(
                f'recovery of {str(original)!r}: cannot write the recovered copy: '
                f'{exc.strerror or exc}; the bag is left as it was (free '
                f'{backup.stat().st_size if backup.exists() else original.stat().st_size} '
                'bytes beside it and run slung-bag-recover again)') from exc
        raise


def recover_bag(path: Path | str) -> list[RecoveredFile]:
    """Make the bag at ``path`` readable again after its recorder was killed.

    Parameters
    ----------
    path
        The bag directory the recorder was writing.

    Returns
    -------
    list of RecoveredFile
        One entry per unclosed file; empty when the bag was complete already (it is
        then left untouched).

    Raises
    ------
    SlungSimError
        When the path is missing, not a bag directory, or a file is beyond repair.
    """
    bag_dir = Path(path)
    if not bag_dir.exists():
        raise SlungSimError(f'bag {str(bag_dir)!r}: no such file or directory')
    if bag_dir.is_file():
        return _recover_single_mcap(bag_dir)
    recorder = live_writer(bag_dir)
    if recorder is not None:
        raise SlungSimError(being_recorded_reason(bag_dir, recorder))
    unfinished = unfinished_storage_files(bag_dir)
    if not unfinished and _metadata_is_readable(bag_dir):
        remove_lock(bag_dir)   # a recorder that died after closing its files
        return []
    results: list[RecoveredFile] = []
    for file in unfinished:
        target = bag_dir / file.name
        if file.suffix == '.mcap':
            backup = bag_dir / (file.name + KILLED_SUFFIX)
            os.replace(file, backup)
            staging = bag_dir / file.stem
            if staging.is_dir() and not any(staging.iterdir()):
                staging.rmdir()
            count, discarded = _rewrite_mcap_or_restore(backup, staging, file)
            promote_staged_file(bag_dir, staging)
            original = backup
        else:
            count = _rollback_sqlite(file)
            if file != target:
                os.replace(file, target)
                if file.parent != bag_dir and not any(file.parent.iterdir()):
                    file.parent.rmdir()
            discarded = 0
            original = file
        results.append(RecoveredFile(original, target, count, discarded))
    complete = sorted((p for p in bag_dir.iterdir() if p.suffix in ('.mcap', '.db3')),
                      key=_split_order)
    if not complete:
        raise SlungSimError(f'bag {str(bag_dir)!r}: holds no mcap or db3 file to recover')
    write_combined_metadata(bag_dir, [file_metadata(bag_dir, f) for f in complete])
    remove_lock(bag_dir)
    return results
