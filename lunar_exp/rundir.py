"""One writer per run dir, no partial file left behind, no result overwritten.

`RunDirLock` holds an exclusive flock on RUN_DIR/.lock for the life of a run: a second
process refuses the dir in one line. The kernel releases the lock when its process dies, so a
crashed run never leaves a stale lock. Writes go to a temp file renamed into place
(`atomic_write`); one the filesystem refuses (full, read-only, a file-size limit) raises
`WriteError` naming the file and leaves the previous file as it was; a killed checkpoint write
leaves `NAME.pt.XXXX.tmp`, which `clean_partial` removes once no process holds the dir.
`new_path` / `write_new` pick name.1.ext, name.2.ext, ... rather than overwrite an earlier
result."""
from __future__ import annotations

import fcntl
import os
import secrets
from pathlib import Path

LOCK = ".lock"


class WriteError(OSError):
    """A file could not be written; str(): one line, the file and the system's reason."""

    def __init__(self, path, error: OSError):
        super().__init__(error.errno, error.strerror or str(error), str(path))

    def __str__(self):
        return f"{self.filename}: {self.strerror}"


class RunDirBusy(RuntimeError):
    pass


class RunDirLock:
    def __init__(self, run_dir):
        self.path = Path(run_dir) / LOCK
        self._fd = None

    def __enter__(self):
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.path, os.O_CREAT | os.O_RDWR, 0o644)
        except OSError as e:                   # the run dir cannot be made or written
            raise WriteError(e.filename or self.path, e) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 32).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise RunDirBusy(f"{self.path.parent}: another process (pid {holder}) is writing "
                             "this run dir") from None
        try:
            os.ftruncate(fd, 0)
            os.write(fd, str(os.getpid()).encode())
        except OSError as e:
            os.close(fd)
            raise WriteError(self.path, e) from None
        self._fd = fd
        return self

    def __exit__(self, *exc):
        # The file stays: deleting it would let a process that opened it before and one that
        # creates a new one both hold "the" lock.
        if self._fd is not None:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None


def clean_partial(checkpoints_dir) -> list[Path]:
    """Remove the temp files of checkpoint writes that were killed (atomic_save's
    `NAME.pt.XXXX.tmp`) from a run's checkpoints/ dir, holding the run's lock while doing so;
    nothing if another process holds it or the dir is not a checkpoints/ dir. Returns what was
    removed."""
    directory = Path(checkpoints_dir)
    if directory.name != "checkpoints" or not directory.is_dir():
        return []
    try:
        with RunDirLock(directory.parent):
            removed = sorted(directory.glob("*.pt.*.tmp"))
            for p in removed:
                p.unlink(missing_ok=True)
            return removed
    except RunDirBusy:
        return []


def atomic_write(path, data: bytes | str) -> Path:
    """data into path through a temp file beside it (NAME.XXXX.tmp, created with the mode
    every other output has: 0666 less the umask) that is renamed into place once whole: a
    failed write (WriteError) leaves the previous file intact and no temp file."""
    path = Path(path)
    data = data.encode() if isinstance(data, str) else data
    tmp = path.with_name(f"{path.name}.{secrets.token_hex(4)}.tmp")
    fd = None
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
        os.fsync(fd)
        os.close(fd)
        fd = None
        os.replace(tmp, path)
    except OSError as e:
        if fd is not None:
            os.close(fd)
        tmp.unlink(missing_ok=True)
        raise WriteError(path, e) from None
    return path


def new_path(path) -> Path:
    """path, or name.1.ext, name.2.ext, ... : the first that does not exist (an earlier result
    is never overwritten)."""
    path = Path(path)
    p, i = path, 0
    while p.exists():
        i += 1
        p = path.with_name(f"{path.stem}.{i}{path.suffix}")
    return p


def write_new(path, text: str) -> Path:
    """Write text to new_path(path) (atomic_write)."""
    return atomic_write(new_path(path), text)
