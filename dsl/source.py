"""Reading mission source files: a size bound, strict UTF-8 and no binary files.

The commands read a file before they parse it; this is the one place that decides what a
readable mission file is, so every command refuses the same files with the same sentence."""

from __future__ import annotations

from pathlib import Path

# About 250 times the largest example (a few KiB), so no real mission comes near it, and small
# enough that reading `/dev/zero` or a disk image stops at once instead of filling memory, and
# that parsing stays within seconds (the parser takes about 6 s per MiB of statements; 4 MiB
# took 25-110 s on the shared machine).
MAX_SOURCE_BYTES = 1024 * 1024


class SourceError(Exception):
    """A file that is not mission text; the message is one line, without the path."""


def decode_source(data: bytes) -> str:
    """Bytes -> text, or SourceError for a file that is too large, binary or not UTF-8."""
    if len(data) > MAX_SOURCE_BYTES:
        raise SourceError(f"larger than {MAX_SOURCE_BYTES // (1024 * 1024)} MiB")
    nul = data.find(b"\0")
    if nul >= 0:  # no text editor writes NUL: this is a binary file, not a typo to point at
        raise SourceError(f"a binary file (NUL byte at offset {nul})")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SourceError(
            f"not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})"
        ) from None


def read_source(path: Path) -> str:
    """The text of a mission file, reading at most one byte past the bound (a device or a huge
    file is refused without being read whole). The BOM, if any, is left for `dsl.parse`."""
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_SOURCE_BYTES + 1)
    except OSError as exc:
        raise SourceError(exc.strerror or str(exc)) from None
    return decode_source(data)
