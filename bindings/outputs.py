"""The files a command writes: checked before any work, and written whole or not at all.

    out = Output("results/r.json", "--json")   # made now: fails at once, naming --json and the path
    out.write(text)                              # to a temporary file beside the target
    out.commit()                                 # renamed over the target; discard() drops it instead

Output(path, option) makes the target's missing directories and a temporary file beside it at
once, so a path that cannot be written (a file where a directory should be, a directory that
cannot be made, a file system that refuses files) is one OutputError before a run starts:
`--json: cannot write out/r.json: out is not a directory`. Every write goes to the temporary file
and commit() renames it over the target, so a run that stops part-way or a disk that fills leaves
the old file (or none), never a part of one that looks whole. A target that exists and is not a
regular file (/dev/stdout, /dev/full, a FIFO) cannot be replaced: it is opened and written in
place. A write that fails is an OutputError naming the option and the path with the system's
reason (`No space left on device`). Output.temp is the path to hand a writer that opens files by
name (rerun's FileSink, matplotlib); it keeps the target's suffix.
"""

from __future__ import annotations

import errno
import io
import os
import stat
import tempfile
from pathlib import Path
from typing import IO, Any

from .errors import PscError


class OutputError(PscError):
    """An output path that cannot be written, or a write to it that failed (one line)."""


def _mode() -> int:
    """The mode a new file gets: 0666 less the umask (os.umask can only be read by setting it)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def reason(path: Path, e: OSError) -> str:
    """Why `path` cannot be written, as a person reads it: the component that is a file rather
    than the system's "Not a directory" (or mkdir's "File exists"), the directory that could not
    be made, else the system's words."""
    if e.errno in (errno.ENOTDIR, errno.EEXIST):
        for parent in reversed(path.parents):  # from the top down: the first file in the way
            if parent.exists() and not parent.is_dir():
                return f"{parent} is not a directory"
    name = Path(str(e.filename)) if e.filename else None
    where = f"{name}: " if name is not None and name != path.parent and name in path.parents else ""
    return f"{where}{e.strerror or e}"


def check_dir(path: str | os.PathLike[str], option: str | None = None) -> Path:
    """The directory `path`, made if missing, that files can be created in; OutputError (naming
    the option) if it cannot be."""
    where = Path(path)
    try:
        where.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=where, prefix=".psc-", suffix=".probe")
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        label = f"{option}: " if option else ""
        raise OutputError(f"{label}cannot write to {where}: {reason(where / 'file', e)}") from None
    return where


class Output:
    """One file a command writes (see the module's docstring). `option` names it in messages."""

    def __init__(self, path: str | os.PathLike[str], option: str | None = None) -> None:
        self.path = Path(path)
        self.label = f"{option}: " if option else ""
        self.file: IO[Any] | None = None
        self.done = False
        target = Path(os.path.realpath(self.path)) if self.path.is_symlink() else self.path
        self.target = target
        try:
            info = target.stat()
        except FileNotFoundError:
            info = None
        except OSError as e:
            raise self.error(e) from None
        if info is not None and stat.S_ISDIR(info.st_mode):
            raise OutputError(f"{self.label}cannot write {self.path}: Is a directory")
        self.in_place = info is not None and not stat.S_ISREG(info.st_mode)
        self.temp = target
        try:
            if not self.in_place:
                target.parent.mkdir(parents=True, exist_ok=True)
                fd, name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.stem}.",
                                            suffix=f".part{target.suffix}")
                os.close(fd)
                self.temp = Path(name)
        except OSError as e:
            if info is None or e.errno in (errno.ENOTDIR, errno.ENOSPC, errno.EDQUOT, errno.EROFS):
                raise self.error(e) from None
            self.in_place = True  # a file that may be written, in a folder that takes no new ones
        try:
            if self.in_place:  # a device, a FIFO, ...: opened now, to know that it can be
                self.file = open(target, "wb")
        except OSError as e:
            raise self.error(e) from None
        self.mode = stat.S_IMODE(info.st_mode) if info is not None and not self.in_place else _mode()

    def error(self, e: OSError) -> OutputError:
        """The one-line message for a failure to write this output."""
        return OutputError(f"{self.label}cannot write {self.path}: {reason(self.path, e)}")

    def open(self, text: bool = True) -> IO[Any]:
        """The file to write (the temporary one, or the target itself when written in place)."""
        try:
            if self.file is None or self.file.closed:
                self.file = open(self.temp, "wb")
            if text and not isinstance(self.file, io.TextIOBase):
                self.file = io.TextIOWrapper(self.file, encoding="utf-8", newline="")
        except OSError as e:
            raise self.error(e) from None
        return self.file

    def write(self, data: str | bytes) -> None:
        """Write text or bytes to the file; OutputError (naming the option) if that fails."""
        f = self.open(text=isinstance(data, str))
        try:
            f.write(data)
        except OSError as e:
            raise self.error(e) from None

    def commit(self) -> None:
        """Finish the output: flush it to disk and put it in the target's place. OutputError if
        that fails, and then nothing is left in its place."""
        if self.done:
            return
        try:
            if self.file is not None and not self.file.closed:
                self.file.flush()
                if not self.in_place:
                    os.fsync(self.file.fileno())
                self.file.close()
            if not self.in_place:
                os.chmod(self.temp, self.mode)
                os.replace(self.temp, self.target)
        except OSError as e:
            self.discard()
            raise self.error(e) from None
        self.done = True

    def discard(self) -> None:
        """Drop what was written (nothing happens to the target); quiet, and safe to repeat."""
        if self.done:
            return
        self.done = True
        if self.file is not None:
            try:
                self.file.close()
            except OSError:
                pass  # the bytes it could not flush are the ones being dropped
        if not self.in_place:
            try:
                os.unlink(self.temp)
            except OSError:
                pass

    def __enter__(self) -> Output:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.discard()  # after commit(), nothing to do
