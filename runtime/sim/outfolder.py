"""The one rule for the folders that fopid writes (docs/output-folders.md).

- The folder is resolved before any work; ``/``, the home folder, ``""``, the current folder and its
  ancestors are refused as the output of a command that writes several files (:func:`resolve`).
- fopid leaves a marker (:data:`MARKER`, JSON: the command, whether the run completed, the files it
  wrote) in every folder it writes; ``--force`` replaces only a folder with that marker, never through a
  link, never the current folder or its ancestors (:meth:`OutFolder.clear`).
- Every file is written to a temporary name in its folder (opened ``O_EXCL | O_NOFOLLOW``) and renamed
  into place: a symlink planted at the file's name is replaced, not written through, and a reader never
  sees half a file (:func:`write_text`, :func:`write_bytes`, :func:`open_atomic`, :func:`savefig`).
- One command at a time per folder: a non-blocking ``flock`` on :data:`LOCK` inside it.
- A run that fails before it wrote anything leaves no folder behind (the folders it created are removed);
  one that fails after leaves its marker saying ``"complete": false``.
"""
from __future__ import annotations

import contextlib
import json
import os
import stat
import sys
from pathlib import Path

from .bounds import echo

__all__ = ["MARKER", "LOCK", "OWN", "OutFolderError", "resolve", "check_new_or_forced",
           "read_json_nofollow", "read_marker", "open_atomic", "write_bytes", "write_text",
           "atomic_path", "savefig", "OutFolder", "remove_listed", "command_scope", "claim"]

#: fopid's marker in every folder it writes (JSON).
MARKER = ".fopid-output"
#: The lock file of a folder (flock'ed while a command writes there; kept, empty, afterwards).
LOCK = ".fopid-lock"
#: Files of the rule itself, not outputs (never listed as written, never cleared).
OWN = (MARKER, LOCK)


class OutFolderError(ValueError):
    """A refused output folder (one line naming the option and what is allowed)."""


def _is_ancestor_or_same(a: Path, b: Path) -> bool:
    return a == b or a in b.parents


def resolve(out, option: str = "--out", several: bool = True) -> Path:
    """``out`` as an absolute path (links not followed), checked before any work.

    ``several``: the command writes several files into the folder; then ``/``, the home folder, the
    current folder and its ancestors are refused (the same after following links)."""
    text = os.fspath(out)
    if not str(text).strip():
        raise OutFolderError(f"{option}: an empty path is not an output folder; name a new or fopid-written folder")
    path = Path(os.path.abspath(text))
    try:
        _refuse(path, text, option, several)
    except OSError as exc:  # also a path too long for the system
        raise OutFolderError(f"{option}: {echo(str(text))} is not a writable folder ({exc.strerror})") from None
    return path


def _refuse(path: Path, text, option: str, several: bool) -> None:
    if several:
        cwd, home = Path.cwd().resolve(), Path(os.path.expanduser("~")).resolve()
        for p in {path, path.resolve()}:
            what = ("the filesystem root" if p == Path(p.anchor) else "your home folder" if p == home
                    else "the current folder" if p == cwd else "an ancestor of the current folder"
                    if _is_ancestor_or_same(p, cwd) else None)
            if what:
                raise OutFolderError(f"{option}: {echo(str(text))} is {what}; fopid writes several files there, so "
                                     "name a new folder or one that fopid wrote (e.g. out/run1)")
    if os.path.lexists(path) and not path.is_dir():
        raise OutFolderError(f"{option}: {echo(str(text))} exists and is not a folder")


def check_new_or_forced(out, force: bool, option: str = "--out") -> Path:
    """For a command whose output must be a new or empty folder, or one it replaces with ``--force``
    (export): :func:`resolve`, then refuse a non-empty folder without ``force``, and with it a link or a
    folder without fopid's marker. Before any work; returns the resolved path."""
    path = resolve(out, option)
    if not path.exists() or not any(p.name not in OWN for p in path.iterdir()):
        return path
    if not force:
        raise OutFolderError(f"{option}: {echo(str(out))} exists and is not empty; give --force to replace the files "
                             "of fopid's previous run there, or use a new folder")
    if path.is_symlink():
        raise OutFolderError(f"{option}: {echo(str(out))} is a link; --force replaces only a real folder "
                             "(give the folder it points to)")
    if read_marker(path) is None:
        raise OutFolderError(f"{option}: {echo(str(out))} was not written by fopid (no {MARKER} in it); --force "
                             "replaces only a folder that fopid wrote: empty it yourself or use a new folder")
    return path


def read_json_nofollow(path: Path, limit: int = 1 << 22):
    """The JSON in ``path`` (at most ``limit`` bytes), not through a link; None when absent or not JSON."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
        with os.fdopen(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):  # a FIFO or device is no JSON file
                return None
            return json.loads(fh.read(limit))
    except (OSError, ValueError):
        return None


def read_marker(folder: Path) -> dict | None:
    """The marker of ``folder`` (None: none, or not fopid's)."""
    data = read_json_nofollow(Path(folder) / MARKER)
    return data if isinstance(data, dict) and data.get("generator") == "fopid" else None


# --- atomic files ----------------------------------------------------------------------------------

_ACTIVE: list["OutFolder"] = []  # the folders being written (innermost last): writes are noted there


def _folders_of(path: Path) -> list["OutFolder"]:
    """The active folders that hold ``path``, innermost first (a tune compare holds one per family)."""
    return [f for f in reversed(_ACTIVE) if f.path in path.parents]


def _note(path: Path) -> None:
    if path.name not in OWN:
        for f in _folders_of(path):
            f.written.add(path.relative_to(f.path).as_posix())


def _tmp_name(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.{os.urandom(4).hex()}.tmp")


def _parent(path: Path) -> None:
    """Create ``path``'s folder; inside an active folder, a link at a subfolder's name is replaced and
    the folder's marker says incomplete from the first output file on."""
    folders = _folders_of(path)
    if not folders:
        path.parent.mkdir(parents=True, exist_ok=True)
        return
    for f in reversed(folders):
        f._create()
        if path.name not in OWN:
            f._mark(False)
    f = folders[0]
    sub = f.path
    for part in path.relative_to(f.path).parts[:-1]:
        sub = sub / part
        if sub.is_symlink():
            sub.unlink()
        if not sub.is_dir():
            sub.mkdir()


@contextlib.contextmanager
def _into_place(tmp: Path, path: Path):
    """Rename ``tmp`` to ``path`` when the block ends without an error; remove ``tmp`` otherwise."""
    try:
        yield
        try:
            os.replace(tmp, path)
        except IsADirectoryError:  # a folder at the file's name: keep what was computed beside it
            kept = path.with_name(path.name + ".fopid-new")
            if not os.path.lexists(kept):
                os.replace(tmp, kept)
                _note(kept)
            raise OutFolderError(f"{path} is a folder, and fopid writes a file of that name: remove or rename "
                                 f"the folder" + (f" (this run's file is kept as {kept.name})" if
                                                  os.path.lexists(kept) else "")) from None
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _note(path)


@contextlib.contextmanager
def open_atomic(path, mode: str = "w", **kw):
    """A file object for streaming writers (csv): written under a temporary name, renamed into place
    when the block ends without an error (removed otherwise)."""
    path = Path(os.path.abspath(path))
    _parent(path)
    tmp = _tmp_name(path)
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o666)
    with _into_place(tmp, path), os.fdopen(fd, mode, **kw) as fh:
        yield fh


def write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (never through a link at ``path``)."""
    with open_atomic(path, "wb") as fh:
        fh.write(data)
    return Path(path)


def write_text(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (never through a link at ``path``)."""
    return write_bytes(path, text.encode())


@contextlib.contextmanager
def atomic_path(path):
    """A temporary path in ``path``'s folder for a writer that takes a file name (matplotlib's
    savefig): renamed to ``path`` when the block ends without an error."""
    path = Path(os.path.abspath(path))
    _parent(path)
    tmp = _tmp_name(path)
    tmp = tmp.with_name(tmp.name[:-4] + path.suffix)  # the writer may choose its format by the suffix
    os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o666))  # the name is ours
    with _into_place(tmp, path):
        yield tmp
        if tmp.is_symlink():
            raise OSError(f"{tmp} became a link while being written")


def savefig(fig, path, **kw) -> Path:
    """``fig.savefig`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, **kw)
    return Path(path)


# --- the folder -----------------------------------------------------------------------------------

class OutFolder:
    """An output folder for one command run: ``with OutFolder(out, "simulate") as out: ...``.

    Resolved and checked when made (before the work); created, locked and probed on ``with``; marked
    complete when the block ends normally; a run that wrote nothing leaves the folder as it was (and
    removes the folders it made). ``force``: the folder may hold another run's files, which
    :meth:`clear` removes (only in a folder with fopid's marker). Without ``force`` any folder is
    written into (files of the same names replaced), as the commands always did."""

    def __init__(self, out, command: str, option: str = "--out", several: bool = True, force: bool = False):
        self.given, self.command, self.option, self.force = out, command, option, force
        self.path = resolve(out, option, several)
        self.written: set[str] = set()
        self.created: list[Path] = []  # the folders this run made, outermost first
        self._fh = None
        self._marked = None
        self._previous = None

    def _text(self) -> str:
        return echo(str(self.given))

    # creation and the lock
    def _create(self) -> None:
        if self._fh is not None:
            return
        try:
            missing = [p for p in [self.path, *self.path.parents] if not os.path.lexists(p)]
            for p in reversed(missing):
                try:
                    p.mkdir()
                    self.created.append(p)
                except FileExistsError:  # made by another process meanwhile: not this run's to remove
                    if not p.is_dir():
                        raise
            for own in (LOCK, MARKER):  # fopid's own files: a folder or a link there is not fopid's
                p = self.path / own
                if os.path.lexists(p) and (p.is_symlink() or not p.is_file()):
                    kind = "a link" if p.is_symlink() else "a folder" if p.is_dir() else "not a regular file"
                    raise OutFolderError(f"{self.option}: {echo(str(Path(self.given) / own))} is {kind}; fopid keeps its own "
                                         f"{'lock' if own == LOCK else 'marker'} file there: remove it, or use "
                                         "another folder")
            fd = os.open(self.path / LOCK, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o666)
        except OutFolderError:
            self._remove_created()
            raise
        except OSError as exc:  # also a path too long for the system
            self._remove_created()
            raise OutFolderError(f"{self.option}: {self._text()} is not a writable folder ({exc.strerror})") from None
        import fcntl

        self._fh = os.fdopen(fd, "r+")
        try:
            fcntl.flock(self._fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            pid, _, command = self._fh.read(200).strip().partition(" ")
            self._fh.close()
            self._fh = None
            who = f"fopid {command} (pid {pid})" if pid.isdigit() and command else "fopid command"
            raise OutFolderError(f"{self.option}: {self._text()} is being written by another {who}; wait for it to "
                                 "finish or use another folder") from None
        self._fh.seek(0)
        self._fh.truncate()
        self._fh.write(f"{os.getpid()} {self.command}\n")  # the holder, named to a second command
        self._fh.flush()
        self._previous = read_marker(self.path)

    def _release(self) -> None:
        if self._fh is not None:
            with contextlib.suppress(OSError):
                self._fh.seek(0)
                self._fh.truncate()  # empty while no command holds it (kept: a removed lock file races)
            self._fh.close()
            self._fh = None

    def _remove_created(self) -> None:
        for p in reversed(self.created):
            with contextlib.suppress(OSError):
                (p / LOCK).unlink(missing_ok=True)
                p.rmdir()
        self.created = []

    def _mark(self, complete: bool) -> None:
        if self._marked is complete:
            return
        self._marked = complete
        # the files of a previous run that are still there stay listed (a later --force removes them)
        listed = (self._previous or {}).get("files")
        before = {n for n in (listed if isinstance(listed, list) else []) if _inside(n) and (self.path / n).is_file()}
        files = sorted(self.written | before)
        doc = {"generator": "fopid", "command": self.command, "complete": complete, "files": files}
        write_bytes(self.path / MARKER, (json.dumps(doc, indent=2) + "\n").encode())

    # the context
    def __enter__(self) -> Path:
        _ACTIVE.append(self)
        try:
            self._create()
            if self.force:
                self.clear()
        except BaseException:
            self.__exit__(*sys.exc_info())
            raise
        return self.path

    def __exit__(self, kind, exc, tb) -> None:
        _ACTIVE.remove(self)
        try:
            if not self.written:  # nothing written (a refused run): the folder as it was, none that this run made
                if self._marked is not None:
                    if self._previous is not None:
                        write_bytes(self.path / MARKER, (json.dumps(self._previous, indent=2) + "\n").encode())
                    else:
                        (self.path / MARKER).unlink(missing_ok=True)
                self._remove_created()
            elif kind is None:
                self._mark(True)
            else:  # the marker says "complete": false, with the files written so far (for a later --force)
                self._marked = None
                self._mark(False)
        finally:
            self._release()

    def clear(self) -> None:
        """Remove the previous run's files (``--force``): only in a folder that fopid marked, not a link,
        not the current folder or its ancestors (:func:`resolve`). Files the marker does not list are kept."""
        check_new_or_forced(self.given, True, self.option)
        listed = (self._previous or {}).get("files")
        remove_listed(self.path, listed if isinstance(listed, list) else [])


def _inside(name) -> bool:
    """A marker's entry that names a file inside its folder (a hand-edited marker may list others)."""
    if not isinstance(name, str) or not name or "\0" in name:
        return False
    rel = Path(name)
    return not rel.is_absolute() and ".." not in rel.parts and bool(rel.parts) and rel.name not in OWN


def remove_listed(folder: Path, names) -> list[str]:
    """Remove the files ``names`` (relative to ``folder``) and the subfolders they leave empty; never
    outside ``folder`` and never through a link (a link is removed itself). Returns the names removed."""
    folder = Path(folder)
    removed = []
    for name in names:
        if not _inside(name):
            continue
        rel = Path(name)
        # no link on the way: a listed name under a linked subfolder is not fopid's to remove
        if any((folder / Path(*rel.parts[:i])).is_symlink() for i in range(1, len(rel.parts))):
            continue
        p = folder / rel
        if p.is_symlink() or p.is_file():  # fopid lists files only: a folder of that name is the user's
            p.unlink()
            removed.append(rel.as_posix())
        for parent in list(rel.parents)[:-1]:
            with contextlib.suppress(OSError):
                (folder / parent).rmdir()  # only when empty
    return removed


# --- one command's folders -------------------------------------------------------------------------

_SCOPES: list[tuple[str, contextlib.ExitStack, list]] = []


@contextlib.contextmanager
def command_scope(command: str):
    """The run of one command (``fopid``'s main holds it): the folders :func:`claim`\\ ed during it are
    locked until it ends, then marked complete, or (on an error or Ctrl-C) removed when this run made them
    and wrote nothing, else left marked incomplete."""
    claimed: list[OutFolder] = []
    with contextlib.ExitStack() as stack:
        _SCOPES.append((command, stack, claimed))
        try:
            yield claimed
        finally:
            _SCOPES.remove((command, stack, claimed))


def claim(out, option: str = "--out", several: bool = True, force: bool = False) -> Path:
    """The checked output folder ``out`` of the running command, created and locked (before the work:
    a bad folder loses no computed result). Outside :func:`command_scope` (a library call) the folder is
    checked and created only. Returns ``out`` as a Path, as given."""
    path = resolve(out, option, several)
    if not _SCOPES:
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutFolderError(f"{option}: {echo(str(out))} is not a writable folder ({exc.strerror})") from None
        return Path(out)
    command, stack, claimed = _SCOPES[-1]
    if not any(f.path == path for f in claimed):  # once per command (a capability and its caller may both ask)
        folder = OutFolder(out, command, option, several, force)
        stack.enter_context(folder)
        claimed.append(folder)
    return Path(out)  # as given: the command prints its paths as the user wrote them
