"""The records inside an MCAP chunk, read with every length checked against the bytes.

A chunk is decompressed in bounded pieces (a damaged size field must not allocate what
it says) and checked against its CRC; its records are parsed from memory one by one, a
record that does not fit or parse named by its offset. machine/log/scan.py walks a file's
top-level records and hands its chunks here.
"""

from __future__ import annotations

import io
import struct
import zlib
from typing import Any

import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Message,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
)

HEAD = struct.Struct("<BQ")
_CHUNKHEAD = struct.Struct("<QQQII")  # start, end, uncompressed size, crc, compression length
PIECE = 1 << 20  # bytes decompressed at a time
# What parsing damaged bytes raises inside mcap's record classes.
PARSE_ERRORS = (McapError, ValueError, struct.error, EOFError, OverflowError, IndexError)
_PARSERS: dict[int, Any] = {
    Opcode.HEADER: Header.read, Opcode.FOOTER: Footer.read, Opcode.SCHEMA: Schema.read,
    Opcode.CHANNEL: Channel.read, Opcode.CHUNK: Chunk.read, Opcode.METADATA: Metadata.read,
    Opcode.ATTACHMENT: Attachment.read, Opcode.DATA_END: DataEnd.read,
    Opcode.STATISTICS: Statistics.read, Opcode.ATTACHMENT_INDEX: AttachmentIndex.read,
    Opcode.METADATA_INDEX: MetadataIndex.read,
}


def parse(opcode: int, body: bytes) -> McapRecord | None:
    """One record from its body; None for the index records nothing here needs."""
    if opcode == Opcode.MESSAGE:
        if len(body) < 22:
            raise ValueError(f"a message needs 22 bytes, it has {len(body)}")
        return Message.read(ReadDataStream(io.BytesIO(body)), len(body))
    parser = _PARSERS.get(opcode)
    return None if parser is None else parser(ReadDataStream(io.BytesIO(body)))


def _unzstd(data: bytes, size: int) -> bytes:
    """Decompress at most size + 1 bytes (a damaged size field must not allocate them)."""
    reader = zstandard.ZstdDecompressor().stream_reader(data)
    pieces, got = [], 0
    while got <= size:
        piece = reader.read(min(PIECE, size + 1 - got))
        if not piece:
            break
        pieces.append(piece)
        got += len(piece)
    return b"".join(pieces)


def chunk_data(chunk: Chunk) -> bytes:
    """A chunk's records, decompressed and checked; ValueError says what is wrong."""
    if chunk.compression == "zstd":
        try:
            data = _unzstd(chunk.data, chunk.uncompressed_size)
        except zstandard.ZstdError as exc:
            raise ValueError(f"its zstd data does not decompress ({exc})") from None
    elif chunk.compression == "":
        data = chunk.data
    else:
        raise ValueError(f"its compression {chunk.compression!r} is not one batrig reads "
                         "(zstd or none)")
    if len(data) != chunk.uncompressed_size:
        raise ValueError(f"it decompresses to {len(data)} bytes, not the "
                         f"{chunk.uncompressed_size} its header says")
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise ValueError(f"its CRC does not match (stored 0x{chunk.uncompressed_crc:08X}, "
                         f"computed 0x{zlib.crc32(data):08X})")
    return data


def chunk_records(data: bytes, partial: bool = False) -> list[McapRecord]:
    """Schemas, channels and messages of a chunk's data, in order.

    A record that does not fit or parse raises ValueError, unless `partial` (the data is
    the first part of a chunk): then the records before it are returned.
    """
    out: list[McapRecord] = []
    pos, end = 0, len(data)
    while pos < end:
        if end - pos < HEAD.size:
            if partial:
                break
            raise ValueError(f"its records end {end - pos} bytes short of a record header")
        opcode, length = HEAD.unpack_from(data, pos)
        start = pos + HEAD.size
        if length > end - start:
            if partial:
                break
            raise ValueError(f"its record at +{pos} is {length} bytes, {end - start} are left")
        if opcode in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE):
            try:
                record = parse(opcode, data[start:start + length])
            except PARSE_ERRORS as exc:
                if partial:
                    break
                raise ValueError(f"its record at +{pos} does not parse ({exc})") from None
            out.append(record)  # type: ignore[arg-type]
        pos = start + length
    return out


def partial_chunk(body: bytes) -> list[McapRecord]:
    """The complete records at the start of a chunk the file ends inside."""
    if len(body) < _CHUNKHEAD.size:
        return []
    _, _, size, _, n = _CHUNKHEAD.unpack_from(body, 0)
    at = _CHUNKHEAD.size + n + 8  # compression name, then the data's length
    if at > len(body):
        return []
    compression, data = body[_CHUNKHEAD.size:at - 8], body[at:]
    if compression == b"zstd":
        reader = zstandard.ZstdDecompressor().stream_reader(data)
        pieces: list[bytes] = []
        try:
            while sum(map(len, pieces)) <= size and (piece := reader.read(PIECE)):
                pieces.append(piece)
        except zstandard.ZstdError:
            pass  # keep what came out before the bytes stopped making sense
        data = b"".join(pieces)
    elif compression != b"":
        return []
    return chunk_records(data[:size], partial=True)


def message_offsets(data: bytes) -> dict[int, tuple[int, int]]:
    """Offset in a chunk's data -> (channel id, log time) of each message there."""
    out = {}
    pos, end = 0, len(data)
    while pos + HEAD.size <= end:
        opcode, length = HEAD.unpack_from(data, pos)
        if opcode == Opcode.MESSAGE and length >= 22 and pos + HEAD.size + length <= end:
            channel, _, t_ns = struct.unpack_from("<HIQ", data, pos + HEAD.size)
            out[pos] = (channel, t_ns)
        pos += HEAD.size + length
    return out
