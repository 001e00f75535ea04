"""Atomic output: a failed or killed writer never leaves a partial file (CONTRACT.md)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

from hwtool.atomic import atomic_write, write_bytes
from hwtool.errors import HwIOError


def test_success_replaces_the_target_and_leaves_no_temp(tmp_path):
    target = tmp_path / "out.hwb"
    target.write_bytes(b"old")
    write_bytes(target, b"new contents")
    assert target.read_bytes() == b"new contents"
    assert os.listdir(tmp_path) == ["out.hwb"]


def test_failure_keeps_the_old_target_and_removes_the_temp(tmp_path):
    target = tmp_path / "out.hwb"
    target.write_bytes(b"precious")
    with pytest.raises(RuntimeError):
        with atomic_write(target) as handle:
            handle.write(b"half a fi")
            raise RuntimeError("writer failed")
    assert target.read_bytes() == b"precious"
    assert os.listdir(tmp_path) == ["out.hwb"]


def test_unwritable_directory_is_an_io_error(tmp_path):
    with pytest.raises(HwIOError) as info:
        write_bytes(tmp_path / "no" / "such" / "dir" / "x.hwb", b"x")
    assert info.value.code == "HW-E-IO-WRITE"


def test_new_file_gets_normal_permissions(tmp_path):
    target = tmp_path / "fresh.hwt"
    write_bytes(target, b"x")
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask


def test_killed_writer_leaves_the_target_untouched(tmp_path):
    target = tmp_path / "out.hwb"
    target.write_bytes(b"precious")
    script = (
        "import sys, time\n"
        "from hwtool.atomic import atomic_write\n"
        f"with atomic_write({str(target)!r}) as h:\n"
        "    h.write(b'x' * 1_000_000); h.flush()\n"
        "    print('writing', flush=True)\n"
        "    time.sleep(60)\n"
    )
    child = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE)
    assert child.stdout.readline().strip() == b"writing"
    child.send_signal(signal.SIGKILL)
    child.wait(timeout=30)
    assert target.read_bytes() == b"precious"
    leftovers = [p for p in os.listdir(tmp_path) if p != "out.hwb"]
    assert all(p.startswith(".out.hwb.") and p.endswith(".tmp") for p in leftovers)
