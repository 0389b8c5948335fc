"""Every file this project writes goes through here, so that each output is found whole or not
at all, and behaves like any other program's output.

- A regular file is written to a temporary file beside it and renamed onto it, so a reader (or
  a second writer of the same file) never sees a torn file, and a failed write leaves the old
  file as it was. Temporary names are unique (``tempfile.mkstemp``).
- A special file (``/dev/null``, a FIFO, a terminal) is written in place: renaming onto it would
  replace the device with a regular file.
- A symbolic link is written through: its target is replaced, the link stays a link.
- A new file gets the mode ``0o666 & ~umask``, as ``open(path, "w")`` would give it; a replaced
  file keeps its mode.
- A temporary is named ``.NAME.PID-XXXXXXXX.tmpSUFFIX`` (the suffix kept for writers that go by
  it). Writing NAME removes the temporaries of NAME that killed writers left behind: those
  whose process is gone and that were idle for a minute, and any idle for a day.
- An OSError while writing becomes a one-line BatterError naming the file and the reason.

``check_output`` refuses, before any work is done, an output that could not be written.
"""

from __future__ import annotations

import errno
import json
import os
import re
import shutil
import signal
import stat
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, NoReturn

from batter.base import early
from batter.base.errors import OutputError

STALE_AFTER = 60.0
"""A temporary untouched this long whose creating process is gone is litter (s)."""
ABANDONED_AFTER = 86400.0
"""A temporary untouched this long is litter whoever made it: its pid may have been reused (s)."""
NAME_CHARS = 100
"""Characters of the target's name kept in a temporary's name, which must stay under the
file system's 255-byte limit with the pid and random part added."""
SUFFIX_CHARS = 16
"""Longest target suffix carried over to a temporary's name (characters)."""
VIDEO_WRITERS: dict[str, str | None] = {".gif": None, ".mp4": "ffmpeg"}
"""Video suffixes, each with the program that writes it (None: Pillow, in this process)."""

_umask_lock = threading.Lock()


def umask() -> int:
    """The process's umask, read without changing it where the kernel reports it."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    # Elsewhere reading the umask means setting it for a moment: to a strict stand-in, under a
    # lock so that two threads reading it at once never read each other's stand-in.
    with _umask_lock:
        old = os.umask(0o077)
        os.umask(old)
    return old


def new_file_mode() -> int:
    return 0o666 & ~umask()


def _affixes(target: Path) -> tuple[str, str]:
    """The prefix (up to the pid) and suffix of ``target``'s temporaries."""
    suffix = target.suffix if len(target.suffix) <= SUFFIX_CHARS else ""
    return f".{target.name[:NAME_CHARS]}.", f".tmp{suffix}"


def _temp_affixes(target: Path) -> tuple[str, str]:
    prefix, suffix = _affixes(target)
    return f"{prefix}{os.getpid()}-", suffix


def _litter_pattern(target: Path) -> re.Pattern[str]:
    prefix, suffix = _affixes(target)
    return re.compile(rf"{re.escape(prefix)}(\d+)-[a-z0-9_]{{8}}{re.escape(suffix)}")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return True  # someone else's process, or a number we cannot judge: leave it be
    return True


def clean_litter(target: Path) -> list[Path]:
    """Remove the stale temporaries of ``target`` that killed writers left; return them."""
    target = Path(target)
    pattern = _litter_pattern(target)
    removed = []
    now = time.time()
    try:
        entries = list(os.scandir(target.parent))
    except OSError:
        return []
    for entry in entries:
        m = pattern.fullmatch(entry.name)
        if m is None:
            continue
        try:
            st = entry.stat(follow_symlinks=False)
        except OSError:
            continue
        if not stat.S_ISREG(st.st_mode):
            continue
        idle = now - st.st_mtime
        pid = int(m.group(1))
        dead = pid != os.getpid() and not _alive(pid)
        if (dead and idle > STALE_AFTER) or idle > ABANDONED_AFTER:
            try:
                os.unlink(entry.path)
            except OSError:
                continue
            removed.append(Path(entry.path))
    return removed


def _reason(e: OSError, *own: Path) -> str:
    why = e.strerror or str(e) or type(e).__name__
    names = {str(p) for p in own}
    for name in (e.filename, e.filename2):
        if name is not None and os.fsdecode(name) not in names:
            return f"{os.fsdecode(name)}: {why}"
    return why


def _stat(path: Path) -> os.stat_result | None:
    try:
        return os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        return None


class Replacement:
    """One output being written: ``tmp`` is where its bytes go until ``commit``.

    For a regular (or new) file ``tmp`` is a fresh temporary beside the target; for a special
    file it is the target itself, and commit has nothing to do.
    """

    def __init__(self, path: Path | str) -> None:
        self.path = self.target = Path(path)
        with self.errors():
            if self.path.is_symlink():
                self.target = Path(os.path.realpath(self.path))
            st = _stat(self.target)
            if st is not None and stat.S_ISDIR(st.st_mode):
                raise OutputError(f"cannot write {self.path}: it is a directory")
            self.direct = st is not None and not stat.S_ISREG(st.st_mode)
            self.mode = new_file_mode() if st is None else stat.S_IMODE(st.st_mode)
            if self.direct:
                self.tmp = self.target
                return
            try:
                self.target.parent.mkdir(parents=True, exist_ok=True)
            except FileExistsError as e:  # a file where a directory has to be
                why = os.strerror(errno.ENOTDIR)
                raise NotADirectoryError(errno.ENOTDIR, why, e.filename) from None
            clean_litter(self.target)
            prefix, suffix = _temp_affixes(self.target)
            fd, name = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=self.target.parent)
            os.close(fd)
            self.tmp = Path(name)

    @contextmanager
    def errors(self) -> Iterator[None]:
        """OSErrors inside become one-line BatterErrors naming the output."""
        try:
            yield
        except OSError as e:
            own = (self.path, self.target, getattr(self, "tmp", self.path))
            raise OutputError(f"cannot write {self.path}: {_reason(e, *own)}") from None

    def commit(self) -> None:
        if self.direct:
            return
        try:
            with self.errors():
                os.chmod(self.tmp, self.mode)
                fd = os.open(self.tmp, os.O_RDONLY)
                try:
                    # Without it a crash soon after the rename can leave an empty file where
                    # the old one was.
                    os.fsync(fd)
                finally:
                    os.close(fd)
                os.replace(self.tmp, self.target)
        except BaseException:
            self.abort()
            raise

    def abort(self) -> None:
        if self.direct:
            return
        with suppress(OSError):  # the error that brought us here is the one to report
            self.tmp.unlink(missing_ok=True)


@contextmanager
def replacing(path: Path | str) -> Iterator[Path]:
    """A path to write the new ``path`` to (a temporary with the same suffix, so writers that go
    by it still do); put in place when the block ends without an error, removed otherwise."""
    out = Replacement(path)
    try:
        with out.errors():
            yield out.tmp
    except BaseException:
        out.abort()
        raise
    out.commit()


@contextmanager
def opened(path: Path | str, mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """``replacing``, with the temporary opened (``mode`` is "w", "wb", ...)."""
    with replacing(path) as tmp, open(tmp, mode, **kwargs) as f:
        yield f


def write_text(path: Path | str, text: str) -> None:
    with opened(path, "w", encoding="utf-8") as f:
        f.write(text)


def write_json(path: Path | str, data: object, *, strict: bool = True, indent: int = 2) -> None:
    """``data`` as JSON. Strict JSON has no NaN or Infinity; one in ``data`` is a BatterError
    before anything is written."""
    try:
        text = json.dumps(data, indent=indent, allow_nan=not strict) + "\n"
    except ValueError as e:
        raise OutputError(f"cannot write {path}: {e}") from None
    write_text(path, text)


def save_figure(fig: Any, path: Path | str, **kwargs: Any) -> None:
    """``fig.savefig`` to ``path``."""
    with replacing(path) as tmp:
        fig.savefig(tmp, **kwargs)


def save_npz(path: Path | str, **arrays: Any) -> None:
    """``numpy.savez_compressed`` to ``path``."""
    import io

    import numpy as np

    # Built in memory: given a name, numpy appends ".npz" to one without it, and a zip file
    # written straight to a device or a FIFO seeks where it cannot.
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    with opened(path, "wb") as f:
        f.write(buffer.getbuffer())


def check_output(
    path: Path | str,
    what: str,
    *,
    directory: bool = False,
    formats: Mapping[str, str | None] | None = None,
    inside: Mapping[str, bool] | None = None,
) -> None:
    """Raise BatterError unless ``path`` can be written: to be called before any work.

    A file output needs an existing, writable parent directory (or to be a writable special
    file). A directory output (``directory``) may be missing if it can be created; ``inside``
    names what the command will write in it, each relative path mapped to whether it is a
    directory, so that a file where a directory goes (or the reverse) is refused before the
    work, not after it. ``formats`` maps the suffixes allowed, each to the program that writes
    it, which must be on the PATH. ``what`` names the output in the message, e.g. ``"--trace"``.
    """
    path = Path(path)

    def refuse(why: str) -> NoReturn:
        raise OutputError(f"cannot write {what} {path}: {why}")

    if formats is not None:
        suffix = path.suffix.lower()
        if suffix not in formats:
            refuse(f"it must end in {' or '.join(formats)}")
        program = formats[suffix]
        if program is not None and shutil.which(program) is None:
            refuse(f"a {suffix} file needs {program} on the PATH, and there is none")
    target = Path(os.path.realpath(path))
    try:
        st = _stat(target)
    except OSError as e:
        refuse(_reason(e))
    if directory:
        if st is not None and not stat.S_ISDIR(st.st_mode):
            refuse("it exists and is not a directory")
        _check_dir(target if st is not None else _existing_ancestor(target, refuse), refuse)
        for name, is_dir in (inside or {}).items():
            try:
                inner = _stat(target / name)
            except OSError as e:
                refuse(_reason(e))
            if not is_dir and (target / name).is_symlink():
                # Written through the link: its target must take the file, not only the folder.
                check_output(target / name, what)
            if inner is None:
                continue
            if is_dir and not stat.S_ISDIR(inner.st_mode):
                refuse(f"{path / name} exists and is not a directory")
            if not is_dir and stat.S_ISDIR(inner.st_mode):
                refuse(f"{path / name} is a directory")
        return
    if st is not None and stat.S_ISDIR(st.st_mode):
        refuse("it is a directory")
    if st is not None and not stat.S_ISREG(st.st_mode):
        if not os.access(target, os.W_OK):
            refuse("it is not writable")
        return
    parent = _existing_ancestor(target, refuse)
    if parent != target.parent:
        refuse(f"directory {target.parent} does not exist")
    _check_dir(parent, refuse)


Inputs = Mapping[str, Path | str | None] | Iterable[tuple[str, Path | str | None]]
"""What a command reads, each path named by the option that gives it (a name may repeat)."""


def check_apart(
    out: Path | str,
    what: str,
    inputs: Inputs,
    writes: Iterable[str] | None = None,
    outputs: Inputs = (),
) -> None:
    """Raise BatterError if the output ``out`` (named ``what``) would replace or pollute what
    the command reads, ``inputs`` (each named by what gives it, e.g. ``"--strokes"``; None for
    one not given): a stroke directory with a report's JSON in it no longer loads.

    Without ``writes``, ``out`` is written whole: it may not be an input, lie inside an input
    folder, or be a folder holding an input file. With ``writes``, ``out`` is a folder the
    command writes only those entries of (names, a folder's written into): none of them may be
    an input, hold one (file or folder), or lie inside an input folder, and ``out`` may not lie
    inside one. ``outputs`` are the command's other outputs, checked alike. To be called
    before any work; paths are compared resolved, links followed."""
    o = _resolved(out, what)
    named = [] if writes is None else [(w, _resolved(o / w, what)) for w in writes]
    every = [
        (name, given, kind)
        for group, kind in ((inputs, "input"), (outputs, "output"))
        for name, given in (group.items() if isinstance(group, Mapping) else group)
    ]
    for name, given, kind in every:
        if given is None:
            continue
        i = _resolved(given, name)
        if o == i:
            raise OutputError(f"cannot write {what} {out}: it is the {name} {kind}")
        if i.is_dir() and i in o.parents:
            raise OutputError(f"cannot write {what} {out}: it is inside the {name} folder {given}")
        if writes is None:
            if o.is_dir() and not i.is_dir() and o in i.parents:
                raise OutputError(f"cannot write {what} {out}: it holds the {name} {kind} {given}")
            continue
        for w, t in named:
            if t == i or t in i.parents or (i.is_dir() and i in t.parents):
                raise OutputError(
                    f"cannot write {what} {out}: its {w} would overwrite the {name} {kind} {given}"
                )


def _resolved(path: Path | str, what: str) -> Path:
    """``path`` with every link followed; a loop of links is refused in one line."""
    try:
        return Path(path).resolve()
    except RuntimeError:  # a loop, before Python 3.13
        raise OutputError(f"cannot use {what} {path}: a loop of symbolic links") from None
    except OSError as e:
        raise OutputError(f"cannot use {what} {path}: {_reason(e, Path(path))}") from None


def _existing_ancestor(target: Path, refuse: Callable[[str], NoReturn]) -> Path:
    for p in target.parents:
        st = _stat(p)
        if st is None:
            continue
        if not stat.S_ISDIR(st.st_mode):
            refuse(f"{p} is a file, not a directory")
        return p
    refuse("no directory of it exists")


def _check_dir(d: Path, refuse: Callable[[str], NoReturn]) -> None:
    try:
        read_only = bool(os.statvfs(d).f_flag & os.ST_RDONLY)
    except OSError as e:
        refuse(f"{d}: {_reason(e, d)}")
    if read_only:
        refuse(f"{d} is on a read-only file system")
    if not os.access(d, os.W_OK | os.X_OK):
        refuse(f"directory {d} is not writable")
    # Permissions do not tell everything (/proc, /sys, quotas, root on NFS): try.
    prefix, suffix = _temp_affixes(d / "probe")
    try:
        fd, name = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=d)
    except OSError as e:
        refuse(f"cannot create files in {d}: {e.strerror or e}")
    os.close(fd)
    os.unlink(name)


STAGE_PREFIX = ".staging."
"""Start of a staging folder's name (``staged_folder``), followed by the writer's pid."""
_STAGE = re.compile(rf"{re.escape(STAGE_PREFIX)}(\d+)-[a-z0-9_]{{8}}")


@contextmanager
def staged_folder(out: Path | str) -> Iterator[Path]:
    """A hidden folder inside ``out`` to write a command's outputs into; when the block ends
    without an error each is moved into ``out`` (a page ``index.html`` last, so that it never
    links files not yet there), and otherwise none is. Each is renamed into place, so a failure
    while writing (a full disk, a stop) leaves ``out`` as it was; a file moved onto a link or a
    special file is written through it, and a replaced file keeps its mode, as for any single
    output. Staging folders that killed writers left are removed as their temporaries are."""
    out = Path(out)
    made = not os.path.lexists(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        _clean_stages(out)
        stage = Path(tempfile.mkdtemp(prefix=f"{STAGE_PREFIX}{os.getpid()}-", dir=out))
    except OSError as e:
        raise OutputError(f"cannot write {out}: {_reason(e, out)}") from None
    done = False
    try:
        yield stage
        moves: list[_Move] = []
        try:
            # First everything is put beside where it goes, on that file system (a copy where
            # it is another: a report/ linked to another disk), so that nothing can fail but
            # the renames; a full disk here leaves ``out`` as it was.
            for name in _page_last(stage):
                _prepare(stage / name, out / name, moves)
            with _stops_held():  # the renames take microseconds: a stop waits for them
                for move in moves:
                    move.commit()
        except BaseException:
            for move in reversed(moves):
                move.abort()
            raise
        done = True
    finally:
        shutil.rmtree(stage, ignore_errors=True)
        if made and not done:
            with suppress(OSError):  # a folder this run made for nothing; left if not empty
                out.rmdir()


@contextmanager
def _stops_held() -> Iterator[None]:
    """The stops of ``early.HELD`` held (in the main thread, where Python runs their
    handlers)."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(
        signal, "pthread_sigmask"
    ):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, early.HELD)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


@dataclass(frozen=True)
class _Move:
    """One staged entry's way into place. ``kind``: "rename" (``src``, the staged entry,
    renamed onto ``dest``), "copy" (``src`` a copy beside ``dest``, on its file system, renamed
    onto it), "through" (written through ``dest``, a special file) or "folder" (``dest`` a
    folder made for the entries after it, removed again if the move is called off)."""

    kind: str
    src: Path
    dest: Path

    def commit(self) -> None:
        try:
            if self.kind == "through":
                with opened(self.dest, "wb") as f:  # a device: as any output into one
                    f.write(self.src.read_bytes())
            elif self.kind != "folder":
                os.replace(self.src, self.dest)
        except OSError as e:
            raise OutputError(f"cannot write {self.dest}: {_reason(e, self.dest)}") from None

    def abort(self) -> None:
        with suppress(OSError):
            if self.kind == "copy":
                self.src.unlink(missing_ok=True)
            elif self.kind == "folder":
                self.dest.rmdir()


def _prepare(src: Path, dest: Path, moves: list[_Move]) -> None:
    """Plan the move of the staged ``src`` onto ``dest`` (a file, or a folder's entries),
    copying it beside ``dest`` where it cannot be renamed there."""
    try:
        if src.is_dir():
            if dest.exists() and not dest.is_dir():
                raise OutputError(f"cannot write {dest}: it is not a folder")
            if not os.path.lexists(dest):
                if _same_device(src, dest.parent):
                    moves.append(_Move("rename", src, dest))  # a new folder: renamed whole
                    return
                dest.mkdir()
                moves.append(_Move("folder", src, dest))
            # An existing folder (or a link to one) is written into, file by file, never
            # replaced: what else it holds is someone's, as it is for any single output.
            for name in _page_last(src):
                _prepare(src / name, dest / name, moves)
            return
        target = dest
        st = os.lstat(dest) if os.path.lexists(dest) else None
        if st is not None and stat.S_ISLNK(st.st_mode):
            target = Path(os.path.realpath(dest))  # a link is written through: into its file
            st = os.stat(target) if target.exists() else None
        if st is not None and not stat.S_ISREG(st.st_mode):
            if stat.S_ISDIR(st.st_mode):
                raise OutputError(f"cannot write {dest}: it is a directory")
            moves.append(_Move("through", src, target))
            return
        if st is not None:
            os.chmod(src, stat.S_IMODE(st.st_mode))  # a replaced file keeps its mode
        if _same_device(src, target.parent):
            moves.append(_Move("rename", src, target))
            return
        prefix, suffix = _temp_affixes(target)
        fd, name = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=target.parent)
        moves.append(_Move("copy", Path(name), target))
        with os.fdopen(fd, "wb") as f:
            f.write(src.read_bytes())
            f.flush()
            os.fsync(f.fileno())
        os.chmod(name, stat.S_IMODE(os.stat(src).st_mode))
    except OSError as e:
        raise OutputError(f"cannot write {dest}: {_reason(e, dest, src)}") from None


def _same_device(src: Path, folder: Path) -> bool:
    """Whether ``src`` can be renamed into ``folder``: the same file system."""
    return os.stat(src).st_dev == os.stat(folder).st_dev


def _page_last(folder: Path) -> list[str]:
    """A folder's entries in the order they are moved: a page ``index.html`` after the files
    it links, its subfolders' pages after theirs."""
    return sorted(os.listdir(folder), key=lambda n: (n == "index.html", n))


def _clean_stages(out: Path) -> None:
    now = time.time()
    for entry in os.scandir(out):
        m = _STAGE.fullmatch(entry.name)
        if m is None or not entry.is_dir(follow_symlinks=False):
            continue
        try:
            idle = now - entry.stat(follow_symlinks=False).st_mtime
        except OSError:
            continue
        pid = int(m.group(1))
        dead = pid != os.getpid() and not _alive(pid)
        if (dead and idle > STALE_AFTER) or idle > ABANDONED_AFTER:
            shutil.rmtree(entry.path, ignore_errors=True)
