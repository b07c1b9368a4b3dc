"""Fixtures of the fault-injection suite: read-only folders and a small disk."""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
from pathlib import Path

import pytest


@pytest.fixture
def make_readonly():
    """``make_readonly(path)``: no process of this user may write ``path`` any more (mode bits;
    for root, which ignores them, the immutable attribute). Skips where neither works; undone
    at teardown."""
    undo: list = []

    def make(path: Path) -> None:
        path = Path(path)
        if os.geteuid() != 0:
            mode = path.stat().st_mode
            path.chmod(0o555 if path.is_dir() else 0o444)
            undo.append(lambda: path.chmod(mode))
            return
        chattr = shutil.which("chattr")
        if chattr is None or subprocess.run([chattr, "+i", str(path)],
                                            capture_output=True).returncode != 0:
            pytest.skip("cannot make a file read-only for root here (no chattr +i)")
        undo.append(lambda: subprocess.run([chattr, "-i", str(path)], capture_output=True))

    yield make
    for u in reversed(undo):
        u()


@pytest.fixture
def small_disk(tmp_path):
    """A folder on a 1 MB tmpfs (a full disk at once); skips where mounting is not allowed."""
    mnt = tmp_path / "disk"
    mnt.mkdir()
    mount = shutil.which("mount")
    if mount is None or subprocess.run([mount, "-t", "tmpfs", "-o", "size=1m", "tmpfs",
                                        str(mnt)], capture_output=True).returncode != 0:
        pytest.skip("cannot mount a small tmpfs here")
    try:
        yield mnt
    finally:
        with contextlib.suppress(Exception):
            subprocess.run(["umount", str(mnt)], capture_output=True)
