"""Radiance ambient files: the overture's parts merged into one cache.

An ambient file (rtrace -af) is a Radiance header (text lines, the rtrace command line
among them, ended by an empty line), a two-byte magic number (561, high byte first), then
the values' records one after another. rtrace appends records to such a file and loads
every record of one it is given, so the records of several files made with the same
options, one after another behind one header, are one cache holding all their values.

Contract: `split(path)` gives a file's header (through its empty line), its magic and its
records; `merge(out, parts, epoch)` writes parts[0]'s header and magic, then every part's
records in order, to `out` (through a temporary file, renamed: no partial output). rtrace
dates the header from its clock (CAPDATE=, GMT=); given an epoch (the workflow's
SOURCE_DATE_EPOCH, as hdrstack dates the pictures), both lines are that time instead, so
two clean runs give the same bytes. A part
that is not an ambient file, or whose rtrace command line differs from the first part's,
raises ValueError naming the file and what is wrong; a missing part FileNotFoundError.
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path

MAGIC = (561).to_bytes(2, "big")
FIRST_LINE = b"#?RADIANCE\n"


def split(path: str | os.PathLike[str]) -> tuple[bytes, bytes]:
    """(header through its ending empty line, records after the magic) of an ambient file."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"ambient file {p} is missing")
    data = p.read_bytes()
    if not data.startswith(FIRST_LINE):
        raise ValueError(f"ambient file {p}: does not start with {FIRST_LINE!r} "
                         f"(starts {data[:16]!r})")
    end = data.find(b"\n\n")
    if end < 0:
        raise ValueError(f"ambient file {p}: its header has no ending empty line")
    end += 2
    if b"FORMAT=Radiance_ambval" not in data[:end]:
        raise ValueError(f"ambient file {p}: its header has no FORMAT=Radiance_ambval")
    if data[end:end + 2] != MAGIC:
        raise ValueError(f"ambient file {p}: byte {end} should be the magic number 561, "
                         f"is {data[end:end + 2]!r}")
    return data[:end], data[end + 2:]


def command_line(header: bytes) -> bytes:
    """The program line of a header (the first line not a variable nor the format line)."""
    for line in header.splitlines()[1:]:
        if line and b"=" not in line.split(b" ", 1)[0]:
            return line
    return b""


def dated(header: bytes, epoch: int) -> bytes:
    """The header with its CAPDATE= and GMT= lines at `epoch` (UTC), as Radiance writes them."""
    stamp = time.strftime("%Y:%m:%d %H:%M:%S", time.gmtime(epoch)).encode()
    lines = header.split(b"\n")
    for i, line in enumerate(lines):
        for key in (b"CAPDATE=", b"GMT="):
            if line.startswith(key):
                lines[i] = key + b" " + stamp
    return b"\n".join(lines)


def merge(out: str | os.PathLike[str], parts: list[str | os.PathLike[str]],
          epoch: int | None = None) -> None:
    """One ambient file of every part's values (parts[0]'s header, dated at `epoch`)."""
    if not parts:
        raise ValueError(f"merging into {out}: no parts given")
    header, records = split(parts[0])
    if epoch is not None:
        header = dated(header, epoch)
    first = command_line(header)
    chunks = [records]
    for part in parts[1:]:
        h, r = split(part)
        if command_line(h) != first:
            raise ValueError(f"ambient file {part}: made by {command_line(h).decode()!r}, "
                             f"not {first.decode()!r} as {parts[0]} was")
        chunks.append(r)
    tmp = Path(f"{out}.merging")
    try:
        with open(tmp, "wb") as f:
            f.write(header + MAGIC)
            for c in chunks:
                f.write(c)
        tmp.replace(out)
    finally:
        tmp.unlink(missing_ok=True)


def main(argv: list[str]) -> int:
    if len(argv) < 2:
        print("usage: ambfile.py OUT PART...  (the parts' values in one ambient file)",
              file=sys.stderr)
        return 2
    given = os.environ.get("SOURCE_DATE_EPOCH", "")
    if given and not given.isdigit():
        print(f"ambfile: SOURCE_DATE_EPOCH={given!r} is not a whole number of seconds",
              file=sys.stderr)
        return 2
    try:
        merge(argv[0], argv[1:], int(given) if given else None)
    except (OSError, ValueError) as e:
        print(f"ambfile: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
