"""Files and names at the boundary, for every layer: atomic writes, safe names, output paths
that are not input paths, a lock on a working directory.

* :func:`atomic_write_text`, :func:`atomic_write_bytes`, :func:`atomic_open` (a file object)
  and :func:`atomic_path` (a temporary path, for writers that take a file name): the data go
  to a temporary file beside the target, which replaces the target only when the writer
  finished without an error -- a reader never sees half a file, and a failed run leaves the
  old file as it was. ``OSError`` becomes a :class:`ConfigError` naming the file.
* :func:`check_name`: a name that becomes file names, module and class names and comments of
  generated code (a design's ``name``, a ``k_pass`` pass name) must be identifier-like.
* :func:`comment_text`: any text made safe for one line of a C or Verilog comment.
* :func:`check_outputs`: an output path equal to an input path is an error;
  :func:`check_writable`: an output that could not be written is an error before the work.
* :func:`exclusive_lock`: one process at a time in a directory (``fcntl``), a clear error
  for the second.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import re
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any

from .errors import ConfigError

NAME_MAX = 64
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
NAME_RULE = (f"a letter, then letters, digits or '_', at most {NAME_MAX} characters "
             "(it names files, modules and classes of the generated code)")

_UMASK = os.umask(0)
os.umask(_UMASK)
_FILE_MODE = 0o666 & ~_UMASK  # what open() would have given a new file


def is_name(value: object) -> bool:
    """True for an identifier-like name: ``[A-Za-z][A-Za-z0-9_]*``, at most NAME_MAX long."""
    return (isinstance(value, str) and len(value) <= NAME_MAX
            and _NAME.fullmatch(value) is not None)


def check_name(value: object, where: str) -> str:
    """``value`` if it is a safe name (:func:`is_name`), else a ConfigError naming ``where``."""
    if not is_name(value):
        raise ConfigError(f"'{where}' = {value!r} is not a valid name; allowed: {NAME_RULE}")
    return value  # type: ignore[return-value]


def comment_text(text: str) -> str:
    """``text`` safe inside one line of a ``/* */`` or ``//`` comment: control and other
    unprintable characters (newlines included) become ``?`` and comment delimiters are
    broken up."""
    clean = "".join(c if c.isprintable() else "?" for c in str(text))
    return clean.replace("*/", "*_/").replace("/*", "/_*")


def _mkparent(p: Path) -> None:
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ConfigError(f"cannot write {p}: cannot create {p.parent}: "
                          f"{err.strerror or err}") from None
    if p.is_dir():
        raise ConfigError(f"cannot write {p}: it is a directory")


def check_writable(path: str | Path, what: str = "the output") -> None:
    """A ConfigError now, before long work, if ``path`` could not be written later: it is a
    directory, or its nearest existing ancestor is not a writable directory."""
    p = Path(path)
    if p.is_dir():
        raise ConfigError(f"{what} {p} is a directory; give a file name")
    parent = p.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise ConfigError(f"cannot write {p}: {parent} is not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(f"cannot write {p}: {parent} is not writable")


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` (same suffix, so writers that go by the extension
    work); it replaces ``path`` when the block ends without an exception, else it is
    removed and ``path`` is untouched."""
    p = Path(path)
    _mkparent(p)
    try:
        fd, name = tempfile.mkstemp(prefix=f".{p.stem}.", suffix=f".tmp{p.suffix}",
                                    dir=p.parent)
    except OSError as err:
        raise ConfigError(f"cannot write {p}: {err.strerror or err}") from None
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, _FILE_MODE)
        os.replace(tmp, p)
    except OSError as err:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise ConfigError(f"cannot write {p}: {err.strerror or err}") from None
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w", encoding: str | None = "utf-8"
                ) -> Iterator[IO[Any]]:
    """``open(path, mode)`` for writing, atomically (see :func:`atomic_path`)."""
    binary = "b" in mode
    with atomic_path(path) as tmp:
        try:
            f = open(tmp, mode, encoding=None if binary else encoding)
        except OSError as err:
            raise ConfigError(f"cannot write {path}: {err.strerror or err}") from None
        with f:
            yield f
            f.flush()
            os.fsync(f.fileno())


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    with atomic_open(path, "wb") as f:
        f.write(data)
    return Path(path)


def atomic_write_text(path: str | Path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` (newlines as given, never translated) atomically."""
    return atomic_write_bytes(path, text.encode(encoding))


def same_file(a: str | Path, b: str | Path) -> bool:
    """True when two paths name the same file (or the same not-yet-existing path)."""
    pa, pb = Path(a), Path(b)
    try:
        if pa.exists() and pb.exists():
            return os.path.samefile(pa, pb)
        return pa.resolve() == pb.resolve()
    except OSError:
        return False


def check_outputs(outputs: Iterable[tuple[str, str | Path]],
                  inputs: Iterable[tuple[str, str | Path]]) -> None:
    """A ConfigError when an output (``(what, path)``) is one of the inputs, or two outputs
    are the same file."""
    ins = [(w, Path(p)) for w, p in inputs]
    outs = [(w, Path(p)) for w, p in outputs]
    for what, out in outs:
        for in_what, inp in ins:
            if same_file(out, inp):
                raise ConfigError(f"{what} {out} is the same file as {in_what} {inp}; "
                                  "writing it would destroy the input; choose another path")
    for i, (what, out) in enumerate(outs):
        for other_what, other in outs[i + 1:]:
            if same_file(out, other):
                raise ConfigError(f"{what} {out} and {other_what} {other} are the same file; "
                                  "choose different paths")


def _open_locked(p: Path, what: str) -> IO[str]:
    """``p`` opened (created if missing) and locked; the lock is on the file that is at ``p``
    (not on one another process removed meanwhile)."""
    while True:
        try:
            fh = open(p, "a+", encoding="utf-8")
        except OSError as err:
            raise ConfigError(f"cannot lock {what} ({p}): {err.strerror or err}") from None
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.seek(0)
            holder = fh.read().strip()
            fh.close()
            by = f" (process {holder})" if holder.isdigit() else ""
            raise ConfigError(f"{what} is in use by another process{by}; wait for it to "
                              f"finish or stop it first (lock file {p})") from None
        try:
            same = os.stat(p).st_ino == os.fstat(fh.fileno()).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return fh
        fh.close()  # the holder removed the file as we opened it: lock the new one


@contextlib.contextmanager
def exclusive_lock(lock_file: str | Path, what: str) -> Iterator[None]:
    """Hold an exclusive ``fcntl`` lock on ``lock_file`` for the block; a second process gets
    a ConfigError saying ``what`` is in use, and by which process id. The lock file holds the
    holder's process id while the block runs and is removed after it; the lock goes with the
    process, so a killed process never leaves a lock that blocks anyone (only, at worst, an
    empty lock file)."""
    p = Path(lock_file)
    fh = _open_locked(p, what)
    try:
        fh.seek(0)
        fh.truncate()
        fh.write(f"{os.getpid()}\n")
        fh.flush()
        yield
    finally:
        with contextlib.suppress(OSError):
            p.unlink()  # before the unlock: a waiting process then locks a new file
        fcntl.flock(fh, fcntl.LOCK_UN)
        fh.close()
