"""Output files: written whole or not at all, and checked before any work starts.

Every figure, animation, JSON, CSV, Parquet and GIS file is written to a temporary file beside
its target (same folder, same suffix, so writers that pick a format from the name still do)
and renamed onto the target when complete: a full disk, a file-size limit, an interruption or
an error leaves the previous file, or none, never half of one.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import tempfile
from collections.abc import Iterator
from pathlib import Path

from hmapsearch.errors import HmapsearchError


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
    tmp = path.with_name(f".{path.stem}.{secrets.token_hex(4)}.tmp{path.suffix}")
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
    if path.is_dir():
        raise HmapsearchError(f"{flag} {str(path)!r} is a folder, not a file: name a file")
    _probe_dir(_nearest_existing(path.parent), flag, path)


def check_output_dir(path: str | Path, flag: str) -> None:
    """Before any work: ``path`` is (or can be made) a folder that takes new files. Creates
    nothing.

    Raises:
        HmapsearchError: naming the flag and the path.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise HmapsearchError(f"{flag} {str(path)!r} is a file, not a folder: name a folder")
    _probe_dir(_nearest_existing(path), flag, path)
