"""A finished MCAP file's summary, trusted only when every CRC of the file holds.

mcap's seeking reader follows the footer's offsets wherever they point; here the summary
is read only after its CRC and the data section's CRC (one pass over the file) hold, and
every record is bounded by the bytes it may span (machine/log/scan.py parses them). Any
doubt gives None: the caller then reads the file record by record and finds the damage.
"""

from __future__ import annotations

import io
import os
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (
    AttachmentIndex,
    Channel,
    Footer,
    Header,
    McapRecord,
    Metadata,
    MetadataIndex,
    Statistics,
)

from .scan import HEAD, MAGIC, PARSE_ERRORS, PIECE, TAIL, check_file, parse


@dataclass
class Summary:
    """A finished file's summary, read only when every CRC of the file holds."""

    header: Header
    channels: dict[int, Channel]
    statistics: Statistics | None
    attachments: list[AttachmentIndex]
    metadata: list[Metadata]


def has_footer(path: Path) -> bool:
    """True when the file ends with a footer record and the MCAP magic."""
    try:
        with open(path, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            if size < len(MAGIC) + TAIL:
                return False
            f.seek(size - TAIL)
            tail = f.read(TAIL)
    except OSError:
        return False
    return tail[-len(MAGIC):] == MAGIC and HEAD.unpack_from(tail) == (Opcode.FOOTER, 20)


def read_summary(path: Path) -> Summary | None:
    """The summary of a finished file, None when there is none or any CRC fails.

    Checks the summary's CRC and the data section's (the whole file is read once), so a
    file it returns a summary for holds what the summary says.
    """
    size = check_file(path)
    if not has_footer(path):
        return None
    try:
        with open(path, "rb") as f:
            return _summary(f, size)
    except (*PARSE_ERRORS, OSError):
        return None


def _summary(f: BinaryIO, size: int) -> Summary | None:
    footer_at = size - TAIL
    f.seek(footer_at + HEAD.size)
    footer = Footer.read(ReadDataStream(io.BytesIO(f.read(20))))
    start = footer.summary_start
    data_end = start - HEAD.size - 4
    if not start or not len(MAGIC) <= data_end <= footer_at:
        return None
    f.seek(start)
    summary = f.read(footer_at - start)
    if footer.summary_crc and footer.summary_crc != zlib.crc32(
            HEAD.pack(Opcode.FOOTER, 20) + struct.pack("<QQ", start,
                                                        footer.summary_offset_start),
            zlib.crc32(summary)):
        return None
    f.seek(data_end)
    if HEAD.unpack(f.read(HEAD.size)) != (Opcode.DATA_END, 4):
        return None
    stored = struct.unpack("<I", f.read(4))[0]
    if stored:
        f.seek(0)
        crc, left = 0, data_end
        while left > 0:
            piece = f.read(min(PIECE * 16, left))
            if not piece:
                return None
            crc, left = zlib.crc32(piece, crc), left - len(piece)
        if crc != stored:
            return None
    out = Summary(Header("", ""), {}, None, [], [])
    meta_at: list[tuple[int, int]] = []
    pos = 0
    while pos < len(summary):
        opcode, length = HEAD.unpack_from(summary, pos)
        body = summary[pos + HEAD.size:pos + HEAD.size + length]
        if len(body) < length:
            return None
        record = parse(opcode, body)
        if isinstance(record, Channel):
            out.channels[record.id] = record
        elif isinstance(record, Statistics):
            out.statistics = record
        elif isinstance(record, AttachmentIndex):
            out.attachments.append(record)
        elif isinstance(record, MetadataIndex):
            meta_at.append((record.offset, record.length))
        pos += HEAD.size + length
    header = _record_at(f, len(MAGIC), data_end)
    if isinstance(header, Header):
        out.header = header
    for offset, length in meta_at:
        record = _record_at(f, offset, data_end)
        if not isinstance(record, Metadata) or length != HEAD.size + _body_length(f, offset):
            return None
        out.metadata.append(record)
    return out


def _body_length(f: BinaryIO, offset: int) -> int:
    f.seek(offset)
    return int(HEAD.unpack(f.read(HEAD.size))[1])


def _record_at(f: BinaryIO, offset: int, end: int) -> McapRecord | None:
    """The record at a byte offset, if it lies whole before `end`."""
    if not len(MAGIC) <= offset <= end - HEAD.size:
        return None
    f.seek(offset)
    opcode, length = HEAD.unpack(f.read(HEAD.size))
    if length > end - offset - HEAD.size:
        return None
    return parse(opcode, f.read(length))
