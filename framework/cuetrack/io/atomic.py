"""Outputs that are never half-written and never clobbered by a second run.

Every file or folder cuetrack writes goes through this module:

* it is written beside its target under a temporary name ``<name>.partial-XXXXXXXX`` (created by
  :func:`tempfile.mkstemp` / :func:`tempfile.mkdtemp`: an unpredictable name, created
  exclusively, so no symbolic link planted there is followed), and renamed into place
  (``os.replace``) only when it is complete. A run that is killed leaves the earlier output as it
  was, and what it wrote so far under the ``.partial-`` name;
* a folder is swapped: exchanged with the old one in one step where Linux offers it
  (``renameat2(RENAME_EXCHANGE)``), else the old one moved aside and the new one renamed into
  place; then the old one is deleted (:func:`replace_folder`);
* :func:`output_lock` holds an ``fcntl.flock`` lock beside the output for the whole run, so a
  second run on the same output refuses with one line. A lock dies with its process: a killed
  run never blocks the next one;
* :func:`refuse_input_overlap` refuses an output that is, or lies inside, an input.

Functions for other writers (``cuetrack.evaluation``): :func:`atomic_write_text`,
:func:`atomic_write_bytes`, :func:`atomic_path` (a temporary path for a library that writes by
file name: OpenCV, matplotlib) and :func:`atomic_folder`.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

from cuetrack.errors import DataError

#: Infix of the temporary name of an output being written (``tracks.csv.partial-k3j2h1a9``).
PARTIAL = ".partial-"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


# mkstemp creates files 0600; an output should get the permissions any other new file gets.
_FILE_MODE = 0o666 & ~_umask()
_FOLDER_MODE = 0o777 & ~_umask()


def write_error(exc: OSError, path: str | os.PathLike[str]) -> DataError:
    """A one-line DataError for a failed write: disk full, read-only, permission, a folder."""
    reasons = {
        errno.ENOSPC: "disk full (no space left on device)",
        errno.EDQUOT: "disk quota exceeded",
        errno.EROFS: "read-only file system",
        errno.EACCES: "permission denied",
        errno.EPERM: "permission denied",
        errno.EISDIR: "is a folder, not a file",
        errno.ENOTDIR: "a parent is not a folder",
        errno.ENOENT: "its folder does not exist",
    }
    reason = reasons.get(exc.errno or 0, exc.strerror or str(exc))
    return DataError(f"cannot be written: {reason}", path=path)


def partial_file(target: str | os.PathLike[str], suffix: str = "") -> Path:
    """Create an empty temporary file beside ``target``: ``<name>.partial-XXXXXXXX<suffix>``.

    ``suffix`` keeps an extension for libraries that choose the format by it (``.mp4``, ``.yml``).
    """
    target = Path(target)
    try:
        fd, name = tempfile.mkstemp(
            prefix=f"{target.name}{PARTIAL}", suffix=suffix, dir=target.parent
        )
    except OSError as exc:
        raise write_error(exc, target) from None
    os.fchmod(fd, _FILE_MODE)
    os.close(fd)
    return Path(name)


def commit(
    partial: str | os.PathLike[str], target: str | os.PathLike[str], *, overwrite: bool = True
) -> Path:
    """Rename the complete file ``partial`` to ``target``.

    With ``overwrite=False`` an existing ``target`` (one that appeared since the caller checked)
    is kept: DataError, and ``partial`` is left for the caller to remove.
    """
    partial, target = Path(partial), Path(target)
    try:
        if overwrite:
            os.replace(partial, target)
        else:
            os.link(partial, target)  # fails if target exists: never replaces it
            os.unlink(partial)
    except FileExistsError:
        raise DataError("exists; not overwritten", path=target) from None
    except OSError as exc:
        raise write_error(exc, target) from None
    return target


def discard(path: str | os.PathLike[str] | None) -> None:
    """Remove a temporary file or folder if it is still there."""
    if path is None:
        return
    path = Path(path)
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()


@contextlib.contextmanager
def atomic_path(
    target: str | os.PathLike[str], *, overwrite: bool = True, suffix: str | None = None
) -> Iterator[Path]:
    """A temporary path beside ``target`` to write; renamed to ``target`` when the block ends.

    If the block raises, the temporary file is removed and ``target`` is untouched. ``suffix``
    defaults to the target's extension (OpenCV and matplotlib pick the format by it).
    """
    target = Path(target)
    partial = partial_file(target, target.suffix if suffix is None else suffix)
    try:
        yield partial
        commit(partial, target, overwrite=overwrite)
    except OSError as exc:
        raise write_error(exc, target) from None
    finally:
        discard(partial)


def atomic_write_bytes(
    target: str | os.PathLike[str], data: bytes, *, overwrite: bool = True
) -> Path:
    """Write ``data`` to ``target`` through a temporary file, fsync and a rename."""
    target = Path(target)
    with atomic_path(target, overwrite=overwrite, suffix="") as partial:
        with partial.open("wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
    return target


def atomic_write_text(target: str | os.PathLike[str], text: str, *, overwrite: bool = True) -> Path:
    """Write ``text`` (UTF-8, newlines as given) to ``target``: never half-written."""
    return atomic_write_bytes(target, text.encode("utf-8"), overwrite=overwrite)


def partial_folder(target: str | os.PathLike[str]) -> Path:
    """Create an empty temporary folder beside ``target``: ``<name>.partial-XXXXXXXX``."""
    target = Path(target)
    try:
        name = tempfile.mkdtemp(prefix=f"{target.name}{PARTIAL}", dir=target.parent)
        os.chmod(name, _FOLDER_MODE)
    except OSError as exc:
        raise write_error(exc, target) from None
    return Path(name)


_AT_FDCWD = -100
_RENAME_EXCHANGE = 2  # linux/fs.h


def _exchange(a: Path, b: Path) -> bool:
    """Swap the paths ``a`` and ``b`` in one step (Linux ``renameat2(RENAME_EXCHANGE)``).

    False where the C library or the file system does not offer it (the caller falls back to
    two renames); any other failure raises OSError.
    """
    import ctypes

    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):  # not glibc >= 2.28, not Linux
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p]
    renameat2.argtypes += [ctypes.c_uint]
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP, errno.ENOTSUP):
        return False  # this file system cannot exchange
    raise OSError(code, os.strerror(code), str(b))


def replace_folder(partial: str | os.PathLike[str], target: str | os.PathLike[str]) -> Path:
    """Put the complete folder ``partial`` at ``target`` and delete the old ``target`` (if any).

    Where Linux offers it the two folders are exchanged in one step (``renameat2`` with
    ``RENAME_EXCHANGE``): at every moment a complete folder is at ``target``, and a run killed
    after the exchange leaves (what is left of) the old one under ``partial``'s name.
    Elsewhere the old one is moved aside and ``partial`` renamed into place: a run killed in the
    instant between the two renames leaves the old one as ``<name>.old-XXXXXXXX/<name>``.
    """
    partial, target = Path(partial), Path(target)
    aside = None
    try:
        if target.is_dir() and not target.is_symlink() and _exchange(partial, target):
            shutil.rmtree(partial, ignore_errors=True)  # the old folder, now at partial's name
            return target
        if target.exists() or target.is_symlink():
            aside = Path(tempfile.mkdtemp(prefix=f"{target.name}.old-", dir=target.parent))
            os.rename(target, aside / target.name)
        os.rename(partial, target)
    except OSError as exc:
        if aside is not None and (aside / target.name).exists() and not target.exists():
            os.rename(aside / target.name, target)  # put the old one back
        raise write_error(exc, target) from None
    finally:
        if aside is not None:
            shutil.rmtree(aside, ignore_errors=True)
    return target


@contextlib.contextmanager
def atomic_folder(target: str | os.PathLike[str]) -> Iterator[Path]:
    """A temporary folder beside ``target`` to fill; swapped in when the block ends.

    If the block raises, the partial folder is left under its ``.partial-`` name (what was
    written so far) and ``target`` is untouched.
    """
    partial = partial_folder(target)
    yield partial
    replace_folder(partial, target)


# ----------------------------------------------------------------------------------------------
# one run per output


class _Lock:
    def __init__(self, path: Path, fd: int) -> None:
        self.path = path
        self.fd = fd


def _lock_file(target: Path) -> Path:
    return target.parent / f".{target.name}.lock"


@contextlib.contextmanager
def output_lock(target: str | os.PathLike[str]) -> Iterator[Path]:
    """Hold an exclusive lock on ``target`` (a file or folder) for the block.

    The lock is ``fcntl.flock`` on ``.<name>.lock`` beside the target; a second run on the same
    output gets a one-line DataError at once. The lock file is removed on release; a lock of a
    killed process is released by the kernel, so it never blocks a later run.
    """
    target = Path(target)
    lock_path = _lock_file(target)
    while True:
        try:
            fd = os.open(lock_path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
        except OSError as exc:
            raise write_error(exc, target) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise DataError(
                f"another cuetrack run is writing this output (lock {lock_path.name}); wait for "
                f"it to finish or choose another output",
                path=target,
            ) from None
        # The holder before us may have removed the file between our open and our lock: then
        # we hold a lock on a deleted file; start again on the file now at that name.
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(lock_path, follow_symlinks=False))
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        yield lock_path
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(lock_path)
        os.close(fd)  # releases the lock


# ----------------------------------------------------------------------------------------------
# inputs are never outputs


def _inside(path: Path, folder: Path) -> bool:
    return path == folder or folder in path.parents


def refuse_input_overlap(
    output: str | os.PathLike[str], inputs: Iterable[str | os.PathLike[str] | None], key: str
) -> None:
    """DataError if ``output`` is an input, lies inside an input folder, or holds an input.

    Paths are compared after resolving symbolic links (``record=link-to-SEQ`` is SEQ).

    Parameters
    ----------
    output : path-like
        The file or folder about to be written.
    inputs : iterable of path-like or None
        Files and folders the run reads (None entries are skipped).
    key : str
        The argument that named ``output`` (``output=``, ``record=``, ``--out``), for the message.
    """
    out = Path(os.path.realpath(output))
    for given in inputs:
        if given is None:
            continue
        source = Path(os.path.realpath(given))
        if _inside(out, source) or (out.is_dir() and _inside(source, out)):
            what = "is" if out == source else ("lies inside" if _inside(out, source) else "holds")
            raise DataError(
                f"{key} {what} the input {given}; an output never replaces an input: choose "
                f"another {key}",
                path=output,
            )


def check_output_folder(folder: str | os.PathLike[str], key: str) -> Path:
    """The folder ``folder`` (created with its parents if missing), or DataError when it is a
    file, cannot be created or is not writable (a read-only folder)."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise DataError(f"{key} is a file, not a folder; give a folder", path=folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise DataError(f"{key}: a parent is a file, not a folder", path=folder) from None
    except OSError as exc:
        raise write_error(exc, folder) from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise DataError(f"{key} is not writable (read-only folder?)", path=folder)
    return folder
