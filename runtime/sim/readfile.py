"""The one reader of the files a user gives fopid, with a size limit per kind of file.

Every file fopid reads on a user's behalf (a config, a sweep file, a model file, a URDF, an
excitation file, a CSV log, a derived folder's manifest) is opened here, so that every kind has
a stated limit and the same clear errors: a missing file, a folder, something that is not a
regular file (``/dev/zero``, a FIFO, a socket: refused from ``fstat`` before a byte is read, the
open itself non-blocking, so that a FIFO without a writer does not hang), a file past its
kind's limit (refused from its size, and again while reading, for a file that grows), text that
is not UTF-8. A UTF-8 byte-order mark at the start of a text file is dropped (editors on Windows
write one). Each error is one line naming the file and, for a size, the limit.

The limits (:data:`LIMITS`, bytes) are documented in docs/configs.md ("Limits"). The CSV limit
goes with the row limit of a log (``fopid.runtime.identify.data.MAX_ROWS``, 10^6 rows): a log of
t, u1..u12, y1..y12 at the row limit fits even with every cell the widest double fopid prints
(24 characters: about 626 bytes a row, 0.6 GiB), and so does a trajectory.csv of up to 8 joints.
The log is streamed (its doubles are kept, not its text), so the limit bounds time, not memory.
"""
from __future__ import annotations

import codecs
import os
import stat
from pathlib import Path
from typing import Iterator

from .bounds import echo

__all__ = ["MiB", "LIMITS", "NOUNS", "MAX_LINE_CHARS", "FileError", "limit_text", "numeric_csv", "read_bytes",
           "read_text", "text_lines"]

MiB = 1 << 20

#: Bytes of a file of each kind, at most.
LIMITS = {
    "config": 1 * MiB,        # an experiment (TOML)
    "sweep": 1 * MiB,         # a sweep file or a --robust file (TOML)
    "model": 1 * MiB,         # a model file (TOML)
    "excitation": 1 * MiB,    # an excitation.toml (fopid excite --run)
    "manifest": 1 * MiB,      # a derived folder's manifest.json
    "urdf": 16 * MiB,         # a URDF (XML; meshes are separate files, not read)
    "csv": 1024 * MiB,        # a CSV log (identify servo/model)
    "reference": 4 * MiB,     # a csv reference (t, r1..rn; at most 10 000 rows: 3.3 MB at 12 joints)
}
#: How an error names a file of each kind it allows.
NOUNS = {"config": "a config file", "sweep": "a sweep file", "model": "a model file", "excitation": "an excitation file",
         "manifest": "a manifest.json", "urdf": "a URDF", "csv": "a CSV log",
         "reference": "a csv reference"}
#: Characters of one line of a CSV log, at most (a row of 12 joints at full precision has ~ 490).
MAX_LINE_CHARS = 64 * 1024
#: Bytes read at once while streaming a log.
_CHUNK = 1 * MiB


class FileError(ValueError):
    """A file that cannot be read: the message names the file and what is allowed."""


def limit_text(kind: str) -> str:
    """``"1 MiB (1048576 bytes)"``: the limit of ``kind`` as the errors and docs print it."""
    n = LIMITS[kind]
    return f"{n // MiB} MiB ({n} bytes)"


def _open(path: Path, kind: str, what: str, error) -> tuple[int, str]:
    """A file descriptor of the regular file ``path`` of at most the kind's limit, and how it is shown."""
    shown = echo(str(path))
    try:
        # non-blocking: a FIFO without a writer would otherwise block the open
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise error(f"{what}: {shown} does not exist") from None
    except IsADirectoryError:
        raise error(f"{what}: {shown} is a directory, not a file") from None
    except PermissionError:
        raise error(f"{what}: {shown} is not readable (permission denied)") from None
    except OSError as exc:
        raise error(f"{what}: {shown} cannot be opened ({exc.strerror or type(exc).__name__})") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise error(f"{what}: {shown} is a directory, not a file")
        if not stat.S_ISREG(st.st_mode):
            raise error(f"{what}: {shown} is not a regular file (a device, FIFO or socket); allowed: {NOUNS[kind]} "
                        "on disk")
        if st.st_size > LIMITS[kind]:
            raise error(_too_large(shown, kind, what))
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
    except BaseException:
        os.close(fd)
        raise
    return fd, shown


def _too_long(shown: str, what: str, line_no: int) -> str:
    return (f"{what}: {shown} line {line_no} is longer than {MAX_LINE_CHARS} characters; allowed: lines of at "
            f"most {MAX_LINE_CHARS}")


def _too_large(shown: str, kind: str, what: str) -> str:
    return f"{what}: {shown} is larger than {LIMITS[kind]} bytes; allowed: {NOUNS[kind]} of at most {limit_text(kind)}"


def read_bytes(path, kind: str, error=FileError, what: str | None = None) -> bytes:
    """The contents of ``path``, a file of ``kind`` (a key of :data:`LIMITS`); ``error(message)``
    naming the file as ``what`` (default: the kind) when it cannot be read or is too large."""
    what = what or kind
    fd, shown = _open(Path(path), kind, what, error)
    limit = LIMITS[kind]
    parts, size = [], 0
    try:
        while size <= limit:  # the size from fstat may be stale (a growing file): count what is read
            try:
                b = os.read(fd, min(_CHUNK, limit + 1 - size))
            except OSError as exc:
                raise error(f"{what}: {shown} cannot be read ({exc.strerror or type(exc).__name__})") from None
            if not b:
                break
            parts.append(b)
            size += len(b)
    finally:
        os.close(fd)
    if size > limit:
        raise error(_too_large(shown, kind, what))
    return b"".join(parts)


def _utf8(data: bytes, shown: str, what: str, error) -> str:
    try:
        return data.decode("utf-8-sig")  # a leading byte-order mark is dropped
    except UnicodeDecodeError as exc:
        raise error(f"{what}: {shown} is not valid UTF-8 text ({exc.reason} at byte {exc.start})") from None


def read_text(path, kind: str, error=FileError, what: str | None = None) -> str:
    """The UTF-8 text of ``path`` (see :func:`read_bytes`), without a leading byte-order mark."""
    what = what or kind
    return _utf8(read_bytes(path, kind, error, what), echo(str(path)), what, error)


def text_lines(path, kind: str, error=FileError, what: str | None = None) -> Iterator[str]:
    """The lines of the UTF-8 text file ``path``, streamed (with their line ends, as
    :func:`csv.reader` wants them), each at most :data:`MAX_LINE_CHARS` characters, the whole
    at most the kind's limit; a leading byte-order mark is dropped."""
    what = what or kind
    fd, shown = _open(Path(path), kind, what, error)
    limit = LIMITS[kind]
    decoder = codecs.getincrementaldecoder("utf-8-sig")()
    size, line_no, offset = 0, 1, 0
    pending = ""
    try:
        while True:
            try:
                b = os.read(fd, _CHUNK)
            except OSError as exc:
                raise error(f"{what}: {shown} cannot be read ({exc.strerror or type(exc).__name__})") from None
            size += len(b)
            if size > limit:
                raise error(_too_large(shown, kind, what))
            try:
                pending += decoder.decode(b, final=not b)
            except UnicodeDecodeError as exc:
                at = line_no + b[:exc.start].count(b"\n")
                raise error(f"{what}: {shown} is not valid UTF-8 text ({exc.reason} at byte {offset + exc.start}, "
                            f"line {at})") from None
            offset += len(b)
            # split at \n only (csv.reader sees \r\n and a lone \r itself)
            *lines, pending = pending.split("\n")
            for line in lines:
                if len(line) > MAX_LINE_CHARS:
                    raise error(_too_long(shown, what, line_no))
                line_no += 1
                yield line + "\n"
            if len(pending) > MAX_LINE_CHARS:
                raise error(_too_long(shown, what, line_no))
            if not b:
                if pending:
                    yield pending
                return
    finally:
        os.close(fd)


def numeric_csv(path, kind: str, error, what: str, where: str, header_text: str, columns, max_rows: int,
                skip_blank: bool = False):
    """The numbers of a CSV table: a header row, then rows of numbers, read with :func:`text_lines`.

    Parameters
    ----------
    path : str or Path
        The file.
    kind, what : str
        Its kind in :data:`LIMITS` and the name its errors start with (a config key, ``data``).
    error : callable
        ``error(message)`` is the exception raised.
    where : str
        How the file is named in messages (``"data: log.csv"``).
    header_text : str
        The header expected, for the message of an empty file.
    columns : callable
        ``columns(header)`` (the stripped header cells) -> (names, index): the names of the columns
        read and their positions in a row; it raises ``error`` for a header it refuses.
    max_rows : int
        The most data rows accepted.
    skip_blank : bool
        Blank rows are passed over (else a blank row has the wrong number of cells).

    Returns
    -------
    header, names, table
        The header, the names of the columns read and a (rows x len(names)) float array (not yet
        checked for finiteness: the caller names its own rule).
    """
    import csv
    from array import array

    import numpy as np

    lines = text_lines(path, kind, error, what)
    values, rows = array("d"), 0
    try:
        reader = csv.reader(lines)
        header = next(reader, None)
        if header is None:
            raise error(f"{where} is empty; expected a header {header_text}")
        header = [h.strip() for h in header]
        names, index = columns(header)
        for row in reader:
            if skip_blank and not row:
                continue
            if rows >= max_rows:
                raise error(f"{where} has more than {max_rows} rows; allowed: at most {max_rows}")
            rows += 1
            if len(row) != len(header):
                raise error(f"{where}: row {rows} has {len(row)} cells; the header has {len(header)}")
            for c, i in enumerate(index):
                try:
                    values.append(float(row[i]))
                except ValueError:
                    raise error(f"{where}: row {rows}, column {names[c]}: {echo(row[i].strip())} is not a "
                                "number") from None
    except csv.Error as exc:
        raise error(f"{where} is not a CSV file ({exc})") from None
    finally:
        lines.close()
    return header, list(names), np.frombuffer(values, dtype=float).reshape(rows, len(names))
