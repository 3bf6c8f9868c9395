"""File helpers shared by every stage: bounded reads of untrusted input, atomic writes, and the
output folder a run writes into.

Reading: :func:`input_file` admits only an existing regular file within a size limit (never
``/dev/zero``, a pipe or a folder), :func:`read_bytes` / :func:`read_text` read it, and
:func:`load_npz` reads an ``.npz`` after checking the sizes its zip directory and every array
header state, never unpickling anything. Writing: :func:`atomic_write` writes a temp file
beside the target and renames it into place (mode ``0666 & ~umask``, like ``open``), so a
reader never sees a half-written file; a full or read-only disk is an InputError naming the
file. :func:`prepare_out_dir` checks an output folder before a run starts and locks it
against a second run. Limits: :mod:`humotion.limits`.
"""

from __future__ import annotations

import atexit
import errno
import fcntl
import json
import os
import shutil
import stat
import tempfile
import zipfile
import zlib
from pathlib import Path

import numpy as np

from humotion import limits
from humotion.errors import InputError

# Errors of the place written to (not of the data): reported as bad output locations.
_WRITE_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EACCES, errno.EPERM, errno.EIO}
LOCK_NAME = ".humotion.lock"


# -- reading ------------------------------------------------------------------------------

def input_file(path, *, max_bytes: int, field: str | None = None) -> Path:
    """``path`` when it names an existing regular file of at most ``max_bytes``.

    Raises:
        InputError naming the file (and ``field``): missing, a folder, a device / pipe /
        socket, unreadable, or too large.
    """
    path = Path(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        raise InputError("no such file", path=path, field=field) from None
    except OSError as e:
        raise InputError(f"cannot read ({e.strerror})", path=path, field=field) from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError("is a folder, not a file", path=path, field=field)
    if not stat.S_ISREG(st.st_mode):
        raise InputError("is not a regular file (a device, pipe or socket); humotion reads only regular files",
                         path=path, field=field)
    if st.st_size > max_bytes:
        raise InputError(f"is {st.st_size} bytes, more than the {max_bytes} humotion reads", path=path, field=field)
    return path


def read_bytes(path, *, max_bytes: int, field: str | None = None) -> bytes:
    """The content of a regular file of at most ``max_bytes`` (see :func:`input_file`)."""
    path = input_file(path, max_bytes=max_bytes, field=field)
    try:
        with open(path, "rb") as f:
            data = f.read(max_bytes + 1)  # a file that grew since the check still ends here
    except OSError as e:
        raise InputError(f"cannot read ({e.strerror})", path=path, field=field) from None
    if len(data) > max_bytes:
        raise InputError(f"is more than the {max_bytes} bytes humotion reads", path=path, field=field)
    return data


def read_text(path, *, max_bytes: int | None = None, field: str | None = None) -> str:
    """A UTF-8 text file of at most ``max_bytes`` (default ``limits.MAX_YAML_BYTES``; a leading
    byte-order mark is dropped); InputError naming the line of the first byte that is not UTF-8."""
    data = read_bytes(path, max_bytes=limits.MAX_YAML_BYTES if max_bytes is None else max_bytes, field=field)
    return decode_text(data, path=path, field=field)


def decode_text(data: bytes, *, path=None, field: str | None = None, first_line: int = 1) -> str:
    """``data`` decoded as UTF-8 without a byte-order mark; InputError naming the bad line."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = first_line + data.count(b"\n", 0, e.start)
        raise InputError("is not UTF-8 text", path=path, line=line, field=field) from None


def load_npz(path, *, max_bytes: int | None = None, field: str | None = None,
             unpickle=None) -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` file, read without trusting it.

    Before anything is decompressed, the uncompressed sizes the zip directory states must sum
    to at most ``max_bytes``, and each array's header must state exactly the bytes its member
    holds (so a header cannot ask for a huge allocation). Arrays of Python objects are refused
    (a pickle can run code) unless ``unpickle(fileobj) -> ndarray`` is given to read them.

    Args:
        max_bytes: the limit (default ``limits.MAX_NPZ_BYTES``).
    Returns:
        {name: array} for every ``.npy`` member.
    Raises:
        InputError naming the file: missing, not a zip, truncated, too large, not arrays.
    """
    max_bytes = limits.MAX_NPZ_BYTES if max_bytes is None else max_bytes
    path = input_file(path, max_bytes=max_bytes, field=field)
    try:
        with zipfile.ZipFile(path) as zf:
            members = [i for i in zf.infolist() if i.filename.endswith(".npy")]
            total = sum(i.file_size for i in members)
            if total > max_bytes:
                raise InputError(f"its zip directory states {total} bytes of arrays, more than the {max_bytes} "
                                 "humotion reads", path=path, field=field)
            out = {}
            for info in members:
                with zf.open(info) as f:
                    out[info.filename[:-4]] = _read_npy(f, info, unpickle, path, field)
            return out
    except InputError:
        raise
    except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, zlib.error, ValueError, OSError,
            NotImplementedError, RuntimeError) as e:
        raise InputError(f"not a readable .npz ({type(e).__name__}: {e})", path=path, field=field) from None


def _read_npy(f, info: zipfile.ZipInfo, unpickle, path, field) -> np.ndarray:
    """One ``.npy`` member, its header checked against the member's stated size."""
    version = np.lib.format.read_magic(f)
    if version == (1, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
    elif version == (2, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
    else:
        raise InputError(f"array {info.filename!r} has an unsupported .npy version {version}", path=path, field=field)
    if dtype.hasobject:
        if unpickle is None:
            raise InputError(f"array {info.filename!r} holds pickled Python objects, which humotion does not load",
                             path=path, field=field)
        return unpickle(f)
    nbytes = int(np.prod(shape, dtype=object)) * dtype.itemsize
    if f.tell() + nbytes != info.file_size:
        raise InputError(f"array {info.filename!r} states shape {shape} ({nbytes} bytes) but holds "
                         f"{info.file_size - f.tell()}", path=path, field=field)
    buf = bytearray(nbytes)
    view, got = memoryview(buf), 0
    while got < nbytes:
        n = f.readinto(view[got:])
        if not n:
            raise InputError(f"array {info.filename!r} is truncated", path=path, field=field)
        got += n
    if nbytes == 0:
        return np.empty(shape, dtype)
    return np.frombuffer(buf, dtype).reshape(shape, order="F" if fortran else "C")


# -- writing ------------------------------------------------------------------------------

def _umask() -> int:
    """The process umask, read without changing it (Linux); the set-and-restore fallback."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _write_error(e: OSError, path) -> InputError:
    return InputError(f"cannot write ({e.strerror or os.strerror(e.errno)}); nothing was written", path=path)


def atomic_write(path, write, mode: str = "wb") -> None:
    """Call ``write(fileobj)`` on a temp file beside ``path``, then rename it into place, so a
    reader never sees a half-written file. The file gets mode ``0666 & ~umask``.

    Raises:
        InputError naming ``path`` when the disk is full or the place is not writable (the
        temp file is removed, an existing ``path`` is left as it was).
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as e:
        raise _write_error(e, path) from None
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes 0600: a report must open for others
        with os.fdopen(fd, mode) as f:
            write(f)
        os.replace(tmp, path)
    except BaseException as e:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(e, OSError) and e.errno in _WRITE_ERRNOS:
            raise _write_error(e, path) from None
        raise


def write_json(path, obj) -> Path:
    """Write ``obj`` as indented JSON atomically."""
    path = Path(path)
    atomic_write(path, lambda f: f.write(json.dumps(obj, indent=2, default=json_default) + "\n"), mode="w")
    return path


def write_text(path, text: str) -> Path:
    path = Path(path)
    atomic_write(path, lambda f: f.write(text), mode="w")
    return path


def json_default(o):
    """``json.dumps(default=...)`` for numpy scalars and arrays, paths and objects with to_dict()."""
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    if hasattr(o, "to_dict"):
        return o.to_dict()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


# -- output locations ---------------------------------------------------------------------

def _check_free_space(folder: Path, shown, field) -> None:
    free = shutil.disk_usage(folder).free
    if free < limits.OUT_MIN_FREE_BYTES:
        raise InputError(f"the disk is full ({free / limits.MiB:.1f} MiB free; a run needs at least "
                         f"{limits.OUT_MIN_FREE_BYTES / limits.MiB:.0f} MiB)", path=shown, field=field)


def check_writable_file(path, *, field: str | None = None) -> Path:
    """``path`` when a file can be written there: not a folder, its folder creatable and
    writable (tried with a probe file), the disk not full. Call it before a run, so that a
    report or log is not lost at the end."""
    path = Path(path)
    if path.is_dir():
        raise InputError("is a folder; give a file name", path=path, field=field)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path.parent):
            pass
    except OSError as e:
        raise InputError(f"cannot write here ({e.strerror})", path=path, field=field) from None
    _check_free_space(path.parent, path, field)
    return path


class OutDirLock:
    """An output folder checked for writing and locked against a second run (``flock`` on
    ``.humotion.lock``; the OS drops it when the process ends, however it ends)."""

    def __init__(self, path: Path, fd: int):
        self.path, self._fd = path, fd

    def release(self) -> None:
        if self._fd is None:
            return
        try:
            os.unlink(self.path / LOCK_NAME)
        except OSError:
            pass
        os.close(self._fd)
        self._fd = None
        _HELD.pop(self.path.resolve(), None)

    def __enter__(self) -> "OutDirLock":
        return self

    def __exit__(self, *exc) -> None:
        self.release()


_HELD: dict[Path, OutDirLock] = {}
atexit.register(lambda: [lock.release() for lock in list(_HELD.values())])


def prepare_out_dir(path, *, field: str | None = "--out") -> OutDirLock:
    """Check and lock an output folder before a run: it must not be an existing file, must be
    creatable and writable, have free space, and no other run may be writing into it.

    The lock is held until ``release()`` (or the ``with`` block, or the process) ends; asking
    again in the same process returns the same lock.

    Raises:
        InputError naming the folder and ``field``.
    """
    path = Path(path)
    held = _HELD.get(path.resolve())
    if held is not None:
        return held
    if path.exists() and not path.is_dir():
        raise InputError("names an existing file; the output is a folder", path=path, field=field)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"cannot create the output folder ({e.strerror})", path=path, field=field) from None
    lock = OutDirLock(path, _take_lock(path, field))
    try:
        _check_free_space(path, path, field)
    except InputError:
        lock.release()
        raise
    _HELD[path.resolve()] = lock
    return lock


def _take_lock(folder: Path, field) -> int:
    lock_path = folder / LOCK_NAME
    while True:
        try:
            fd = os.open(lock_path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except OSError as e:
            raise InputError(f"cannot write into the output folder ({e.strerror})", path=folder, field=field) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            other = os.read(fd, 32).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise InputError(f"another humotion run (pid {other}) is writing into this folder; wait for it to "
                             "finish or choose another folder", path=folder, field=field) from None
        try:
            same = os.fstat(fd).st_ino == os.stat(lock_path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # the previous holder removed the file as we opened it: lock the new one
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
    except OSError as e:
        os.close(fd)
        raise InputError(f"cannot write into the output folder ({e.strerror})", path=folder, field=field) from None
    return fd
