"""A lean, crash-tolerant MCAP file writer and a record scanner for truncated files.

Why not ``mcap.writer.Writer`` for the messages: its ``add_message`` builds a ``Message``
dataclass and a per-record ``RecordBuilder`` round trip, measured at 7.5 us per message here;
this writer appends one ``struct``-packed header and the payload to the current chunk's
``bytearray`` (1.1-1.6 us, same machine and run), which is what lets one Python process record tens of thousands
of messages per second.  Everything that is not per message (header, schemas, channels,
metadata, chunk, indexes, statistics, summary, footer) is encoded with the ``mcap`` package's
own record classes, and every file is checked with ``mcap``'s and ``rosbags``' readers in the
tests.

Layout (what rosbag2's MCAP plugin writes, same record kinds)::

    magic  Header(profile ros2)
    Schema / Channel records          (outside chunks, written when registered)
    Metadata 'rosbag2' (initial)
    Chunk  MessageIndex...            (repeated; each chunk complete on disk once written)
    Metadata 'rosbag2' (final)
    DataEnd
    summary: Schemas, Channels, Statistics, ChunkIndexes, MetadataIndexes, SummaryOffsets
    Footer magic

Crash tolerance: the file is unbuffered at the Python level, so a chunk is in the operating
system's hands as soon as :meth:`McapFileWriter.flush` (or a full chunk) wrote it.  A process
killed with SIGKILL leaves a file whose complete chunks :func:`scan_records` recovers.
"""
from __future__ import annotations

import os
import struct
import zlib
from array import array
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import Iterator

from mcap.data_stream import ReadDataStream, RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Message, Metadata,
                          MetadataIndex, Schema, Statistics, SummaryOffset)

from .errors import BagError

MAGIC = b'\x89MCAP0\r\n'
PROFILE = 'ros2'
DEFAULT_CHUNK_SIZE = 768 * 1024
"""Uncompressed chunk size at which a chunk is closed (the mcap C++ writer's default)."""

COMPRESSIONS = ('none', 'zstd')

_MESSAGE_HEADER = struct.Struct('<BQHIQQ')     # opcode, record length, channel, seq, log, publish
_pack_message_header = _MESSAGE_HEADER.pack      # record length = 22 (fields) + payload
_MESSAGE_INDEX_HEADER = struct.Struct('<BQHI')  # opcode, record length, channel, array bytes
_RECORD_HEADER = struct.Struct('<BQ')
_LITTLE_ENDIAN = array('Q', [1]).tobytes()[0] == 1


def _zstd_compressor():
    try:
        import zstandard
    except ImportError:  # pragma: no cover - zstandard is installed with mcap
        raise BagError('compression zstd needs the Python package zstandard '
                       '(pip install zstandard)') from None
    return zstandard.ZstdCompressor(level=1)


def _encode(record) -> bytes:
    builder = RecordBuilder()
    record.write(builder)
    return builder.end()


@dataclass
class FileStatistics:
    """Counts and times of one MCAP file, kept while writing."""

    message_count: int = 0
    start_time: int = 0           # min log_time (ns), 0 if no message
    end_time: int = 0             # max log_time (ns)
    channel_counts: dict[int, int] = field(default_factory=dict)
    chunk_count: int = 0


class McapFileWriter:
    """Writes one MCAP file of profile ``ros2``: chunked, indexed, with a summary.

    ``compression`` is 'none' or 'zstd' (chunk compression, level 1).  Channel ids are
    assigned 1, 2, ... in registration order; schema ids likewise.
    """

    def __init__(self, path: str | os.PathLike, *, compression: str = 'none',
                 chunk_size: int = DEFAULT_CHUNK_SIZE, library: str = 'passive_swimmer_ros',
                 compression_ratio: float = 1.0):
        if compression not in COMPRESSIONS:
            raise BagError(f'compression must be one of {", ".join(COMPRESSIONS)} (got {compression!r})')
        if chunk_size < 1024:
            raise BagError(f'chunk_size must be at least 1024 bytes (got {chunk_size})')
        self.path = Path(path)
        self._compressor = _zstd_compressor() if compression == 'zstd' else None
        self._compression_name = 'zstd' if self._compressor else ''
        self._chunk_size = int(chunk_size)
        try:
            self._file = open(self.path, 'xb', buffering=0)   # never clobber an existing file
        except FileExistsError:
            raise BagError(f'{self.path} already exists; refusing to overwrite it') from None
        except OSError as exc:
            raise BagError(f'cannot create {self.path}: {exc.strerror}') from None
        self._position = 0
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._chunk = bytearray()
        # compressed / raw size of the last chunk (a previous file's ratio is a good first guess)
        self._compression_ratio = float(compression_ratio) if self._compressor else 1.0
        self._index: list[list[int]] = [[]]   # per channel id: [log_time, offset, log_time, ...]
        self.stats = FileStatistics()
        self._closed = False
        self._write(MAGIC + _encode(Header(profile=PROFILE, library=library)))

    # ------------------------------------------------------------------ registration
    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas.append(schema)
        self._write(_encode(schema))
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict[str, str]) -> int:
        channel = Channel(id=len(self._channels) + 1, topic=topic, message_encoding=message_encoding,
                          schema_id=schema_id, metadata=dict(metadata))
        self._channels.append(channel)
        self._index.append([])
        self.stats.channel_counts[channel.id] = 0
        self._write(_encode(channel))
        return channel.id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A Metadata record (outside chunks), indexed in the summary."""
        record = _encode(Metadata(name=name, metadata=dict(data)))
        self._metadata_indexes.append(MetadataIndex(offset=self._position, length=len(record), name=name))
        self._write(record)

    # ------------------------------------------------------------------ messages (hot path)
    def add_message(self, channel_id: int, log_time: int, publish_time: int, data: bytes,
                    sequence: int = 0) -> None:
        """Append one message to the current chunk (closed and written once it is full)."""
        chunk = self._chunk
        offset = len(chunk)
        chunk += _pack_message_header(5, 22 + len(data), channel_id, sequence, log_time, publish_time)
        chunk += data
        self._index[channel_id] += (log_time, offset)
        if offset >= self._chunk_size:
            self._write_chunk()

    @property
    def size(self) -> int:
        """File size estimate: bytes written plus the open chunk as it will be compressed."""
        return self._position + int(len(self._chunk) * self._compression_ratio)

    @property
    def compression_ratio(self) -> float:
        """Compressed / raw size of the last chunk written (1.0 without compression)."""
        return self._compression_ratio

    @property
    def pending_message_count(self) -> int:
        """Messages in the open chunk (not yet on disk)."""
        return sum(len(lst) for lst in self._index) // 2

    # ------------------------------------------------------------------ chunks
    def _write_chunk(self) -> None:
        if not self._chunk:
            return
        raw = bytes(self._chunk)
        self._chunk = bytearray()
        index, self._index = self._index, [[] for _ in self._index]
        start = min(min(lst[0::2]) for lst in index if lst)
        end = max(max(lst[0::2]) for lst in index if lst)
        data = self._compressor.compress(raw) if self._compressor else raw
        self._compression_ratio = len(data) / len(raw)
        chunk_record = _encode(Chunk(compression=self._compression_name, data=data,
                                     message_start_time=start, message_end_time=end,
                                     uncompressed_crc=zlib.crc32(raw), uncompressed_size=len(raw)))
        chunk_offset = self._position
        index_offset = chunk_offset + len(chunk_record)
        offsets: dict[int, int] = {}
        index_records = []
        stats = self.stats
        for channel_id, lst in enumerate(index):
            if not lst:
                continue
            offsets[channel_id] = index_offset + sum(len(r) for r in index_records)
            index_records.append(_message_index(channel_id, lst))
            stats.channel_counts[channel_id] += len(lst) // 2
            stats.message_count += len(lst) // 2
        index_bytes = b''.join(index_records)
        if stats.chunk_count == 0:
            stats.start_time = start
        stats.start_time = min(stats.start_time, start)
        stats.end_time = max(stats.end_time, end)
        stats.chunk_count += 1
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=start, message_end_time=end, chunk_start_offset=chunk_offset,
            chunk_length=len(chunk_record), message_index_offsets=offsets,
            message_index_length=len(index_bytes), compression=self._compression_name,
            compressed_size=len(data), uncompressed_size=len(raw)))
        self._write(chunk_record + index_bytes)

    def flush(self) -> None:
        """Close the open chunk and hand it to the operating system (survives SIGKILL)."""
        self._write_chunk()

    def _write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            written = self._file.write(view)
            view = view[written:]
        self._position += len(data)

    # ------------------------------------------------------------------ finish
    def close(self, fsync: bool = True) -> FileStatistics:
        """Write the last chunk, the summary and the footer; the file is then complete."""
        if self._closed:
            return self.stats
        self._write_chunk()
        self._write(_encode(DataEnd(data_section_crc=0)))
        summary_start = self._position
        groups: list[tuple[int, bytes]] = [
            (Opcode.SCHEMA, b''.join(_encode(s) for s in self._schemas)),
            (Opcode.CHANNEL, b''.join(_encode(c) for c in self._channels)),
            (Opcode.STATISTICS, _encode(self._statistics())),
            (Opcode.CHUNK_INDEX, b''.join(_encode(c) for c in self._chunk_indexes)),
            (Opcode.METADATA_INDEX, b''.join(_encode(m) for m in self._metadata_indexes)),
        ]
        summary = bytearray()
        offsets = []
        for opcode, data in groups:
            if data:
                offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + len(summary),
                                             group_length=len(data)))
                summary += data
        summary_offset_start = summary_start + len(summary)
        for offset in offsets:
            summary += _encode(offset)
        footer_fields = struct.pack('<BQQQ', Opcode.FOOTER, 8 + 8 + 4, summary_start, summary_offset_start)
        crc = zlib.crc32(footer_fields, zlib.crc32(summary))
        footer = _encode(Footer(summary_start=summary_start, summary_offset_start=summary_offset_start,
                                summary_crc=crc))
        self._write(bytes(summary) + footer + MAGIC)
        if fsync:
            try:
                os.fsync(self._file.fileno())
            except OSError:
                pass
        self._file.close()
        self._closed = True
        return self.stats

    def abort(self) -> None:
        """Close the file without a summary (only used when the caller is failing anyway)."""
        if not self._closed:
            self._closed = True
            self._file.close()

    def _statistics(self) -> Statistics:
        s = self.stats
        return Statistics(message_count=s.message_count, schema_count=len(self._schemas),
                          channel_count=len(self._channels), attachment_count=0,
                          metadata_count=len(self._metadata_indexes), chunk_count=s.chunk_count,
                          message_start_time=s.start_time, message_end_time=s.end_time,
                          channel_message_counts={k: v for k, v in s.channel_counts.items()})


def _message_index(channel_id: int, flat: list[int]) -> bytes:
    entries = array('Q', flat)
    if not _LITTLE_ENDIAN:  # pragma: no cover - MCAP is little endian
        entries.byteswap()
    body = entries.tobytes()
    return _MESSAGE_INDEX_HEADER.pack(Opcode.MESSAGE_INDEX, 2 + 4 + len(body), channel_id, len(body)) + body


# ---------------------------------------------------------------------------------- scanning
class RecordScanner:
    """Reads the intact records of an MCAP file from the start, stopping at the first damage.

    Iterating yields ``Header``, ``Schema``, ``Channel``, ``Metadata`` and ``Message`` records
    in file order (chunks are opened, their CRC checked).  A record or chunk that is cut off,
    fails its CRC or does not decode ends the scan; everything before it has been yielded.
    Works on files without a summary or footer (a recording killed with SIGKILL).  The file is
    memory-mapped, so large files are scanned one chunk at a time.  After iteration:
    ``complete`` (the DataEnd record was reached), ``problem`` (why the scan stopped early),
    ``valid_bytes``, ``file_size``, ``complete_chunks``.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.complete = False
        self.problem = ''
        self.valid_bytes = 0
        self.file_size = 0
        self.complete_chunks = 0

    def __iter__(self) -> Iterator[object]:
        import mmap
        with open(self.path, 'rb') as f:
            self.file_size = os.fstat(f.fileno()).st_size
            if self.file_size < len(MAGIC):
                self.problem = 'file is shorter than the MCAP magic'
                return
            with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as data:
                yield from self._records(data)

    def _records(self, data) -> Iterator[object]:
        if data[:len(MAGIC)] != MAGIC:
            self.problem = 'not an MCAP file (bad magic)'
            return
        size = len(data)
        pos = self.valid_bytes = len(MAGIC)
        while True:
            if pos + _RECORD_HEADER.size > size:
                self.problem = (f'file ends inside a record header at byte {pos}' if pos < size
                                else f'file ends at byte {pos} before the DataEnd record')
                return
            opcode, length = _RECORD_HEADER.unpack_from(data, pos)
            body_start = pos + _RECORD_HEADER.size
            if body_start + length > size:
                self.problem = f'record at byte {pos} (opcode 0x{opcode:02x}) is cut off'
                return
            try:
                records = self._decode(opcode, data[body_start:body_start + length], length)
            except Exception as exc:  # noqa: BLE001 - any decoding failure means damage here
                self.problem = f'record at byte {pos} (opcode 0x{opcode:02x}) is damaged: {exc}'
                return
            if opcode == Opcode.CHUNK:
                self.complete_chunks += 1
            yield from records
            pos = body_start + length
            self.valid_bytes = pos
            if opcode == Opcode.DATA_END:
                self.complete = True
                return

    @staticmethod
    def _decode(opcode: int, body: bytes, length: int) -> list[object]:
        stream = ReadDataStream(BytesIO(body))
        if opcode == Opcode.HEADER:
            return [Header.read(stream)]
        if opcode == Opcode.SCHEMA:
            return [Schema.read(stream)]
        if opcode == Opcode.CHANNEL:
            return [Channel.read(stream)]
        if opcode == Opcode.METADATA:
            return [Metadata.read(stream)]
        if opcode == Opcode.MESSAGE:
            return [Message.read(stream, length)]
        if opcode == Opcode.CHUNK:
            from mcap.stream_reader import breakup_chunk
            return breakup_chunk(Chunk.read(stream), validate_crc=True)
        return []
