"""Output files: written whole or not at all, and checked before any work starts.

Every figure, animation, JSON, CSV, Parquet and GIS file is written to a temporary file beside
its target (same folder, same suffix, so writers that pick a format from the name still do)
and renamed onto the target when complete: a full disk, a file-size limit, an interruption or
an error leaves the previous file, or none, never half of one. A set of files that belong
together (a field plan) is written into a temporary folder beside its own and moved in when
all of it is complete (:func:`atomic_folder`). A library that reports a failed write without
its cause (HDF5's "HDF error", or "Permission denied" on a full disk) has the cause found by
writing as much with plain I/O (:func:`write_failure`).
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import signal
import tempfile
import threading
from collections.abc import Iterable, Iterator
from pathlib import Path

from hmapsearch.errors import HmapsearchError

#: Characters of the target's name kept in a temporary file's or folder's name (the whole
#: name must stay within the file system's 255 bytes).
TMP_STEM = 60


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path``, renamed onto it when the block ends without error.

    The folder is created when missing. On an error (or an interruption) the temporary file is
    removed and ``path`` is left as it was. The file gets the usual permissions (``0o666``
    less the umask).

    Example::

        with atomic_path("fig.png") as tmp:
            fig.savefig(tmp)
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem[:TMP_STEM]}.{secrets.token_hex(4)}.tmp"
                         f"{path.suffix[:TMP_STEM]}")
    try:
        os.close(os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666))
    except OSError as exc:  # say which file, not the temporary one
        raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if isinstance(exc, OSError) and not exc.filename:  # a full disk: say which file
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
        raise


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically."""
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return path


def write_failure(path: str | Path, tmp: Path, nbytes: int, exc: BaseException,
                  what: str) -> OSError | HmapsearchError:
    """The real cause of a library's failed write of ``tmp`` (the temporary file of ``path``):
    ``nbytes`` (and a margin) are written there with plain I/O, which reports what the library
    hid (a full disk, a file-size limit, a quota). Returns the exception to raise: that
    ``OSError``, naming ``path``; or, when plain I/O succeeds, a :class:`HmapsearchError`
    naming ``path``, ``what`` (the library) and its message."""
    chunk = bytes(1 << 20)
    left = int(nbytes) + len(chunk)
    try:
        with open(tmp, "wb") as fh:
            while left > 0:
                fh.write(chunk[:left])
                left -= len(chunk)
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as probe:
        return OSError(probe.errno, probe.strerror or str(probe), str(path))
    return HmapsearchError(f"{path}: {what} could not write the file: {exc}")


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT, SIGTERM and SIGHUP wait (delivered at the end of the block): a few renames
    that belong together are not cut in the middle."""
    if (threading.current_thread() is not threading.main_thread()
            or not hasattr(signal, "pthread_sigmask")):
        yield
        return
    sigs = {signal.SIGINT, signal.SIGTERM} | ({signal.SIGHUP} if hasattr(signal, "SIGHUP")
                                              else set())
    old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _move_in(tmp: Path, path: Path, stale: Iterable[str]) -> None:
    from hmapsearch.common.names import plain_file_name

    with _signals_held():
        with contextlib.suppress(OSError):  # no folder, or an empty one: one rename
            os.replace(tmp, path)
            return
        new = set()
        for f in sorted(tmp.iterdir()):
            os.replace(f, path / f.name)
            new.add(f.name)
        for name in stale:  # what the earlier set had and the new one has not
            old = path / name if plain_file_name(name) and name not in new else None
            if old is not None and old.is_file() and not old.is_symlink():
                old.unlink()
        tmp.rmdir()


@contextlib.contextmanager
def atomic_folder(path: str | Path, *, stale: Iterable[str] = ()) -> Iterator[Path]:
    """A temporary folder beside ``path`` whose files, when the block ends without error, are
    moved into ``path``; on an error (or an interruption) it is removed and ``path`` is left
    as it was.

    ``path`` missing (or empty) becomes the temporary folder by one rename; otherwise each
    file is renamed in (other files there stay), interruptions held until all are, and then
    the names in ``stale`` (the earlier set's files, plain names only) that the new set does
    not have are removed. Where the folder beside takes no new files (``--out .`` in a home
    folder), the temporary folder is made inside ``path``.

    Example::

        with atomic_folder("out/plan") as tmp:
            write_text(tmp / "plan.json", text)
    """
    path = Path(path)
    target = Path(os.path.abspath(path))  # "." and ".." have no name to put beside
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.parent / f".{(target.name or 'out')[:TMP_STEM]}.{secrets.token_hex(4)}.tmp"
    try:
        tmp.mkdir()
    except OSError as exc:
        if not target.is_dir():  # say which folder, not the temporary one
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
        tmp = target / tmp.name  # a folder whose parent takes no new files: inside it
        try:
            tmp.mkdir()
        except OSError as exc2:
            raise OSError(exc2.errno, exc2.strerror or str(exc2), str(path)) from None
    try:
        yield tmp
        _move_in(tmp, target, stale)
    except OSError as exc:  # say which file of ``path``, not of the temporary folder
        shutil.rmtree(tmp, ignore_errors=True)
        if not isinstance(exc.filename, (str, os.PathLike)):
            raise
        raise OSError(exc.errno, exc.strerror or str(exc),
                      str(exc.filename).replace(str(tmp), str(path))) from None
    except HmapsearchError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise HmapsearchError(str(exc).replace(str(tmp), str(path))) from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _nearest_existing(path: Path) -> Path:
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _probe_dir(folder: Path, flag: str, target: Path) -> None:
    """Check that a file can be created in ``folder`` (permissions, read-only mounts,
    immutable folders, a full disk's inodes) by creating and removing one."""
    if not folder.is_dir():
        raise HmapsearchError(f"{flag} {str(target)!r}: {str(folder)!r} is not a folder")
    try:
        with tempfile.TemporaryFile(dir=folder, prefix=".hmapsearch-probe-"):
            pass
    except OSError as exc:
        raise HmapsearchError(f"{flag} {str(target)!r}: cannot write in {str(folder)!r}: "
                              f"{exc.strerror}") from None


def check_output_file(path: str | Path, flag: str) -> None:
    """Before any work: ``path`` can be written as a file (it is not a folder, and its folder,
    or the nearest one that exists, takes new files). Creates nothing.

    Raises:
        HmapsearchError: naming the flag and the path.
    """
    path = Path(path)
    try:
        if path.is_dir():
            raise HmapsearchError(f"{flag} {str(path)!r} is a folder, not a file: name a file")
        _probe_dir(_nearest_existing(path.parent), flag, path)
    except OSError as exc:  # a name too long for the file system, a loop of links
        raise HmapsearchError(f"{flag} {str(path)!r}: {exc.strerror or exc}") from None


def check_output_dir(path: str | Path, flag: str) -> None:
    """Before any work: ``path`` is (or can be made) a folder that takes new files. Creates
    nothing.

    Raises:
        HmapsearchError: naming the flag and the path.
    """
    path = Path(path)
    try:
        if path.exists() and not path.is_dir():
            raise HmapsearchError(f"{flag} {str(path)!r} is a file, not a folder: name a "
                                  "folder")
        _probe_dir(_nearest_existing(path), flag, path)
    except OSError as exc:  # a name too long for the file system, a loop of links
        raise HmapsearchError(f"{flag} {str(path)!r}: {exc.strerror or exc}") from None
