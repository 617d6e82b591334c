"""Atomic MCAP output: nothing left behind on an error, no overwrite without force."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from rtcli.core.errors import InvalidInputError
from rtcli.io.atomic import OutputExistsError
from rtcli.io.mcap import McapOutput, read_mcap
from rtcli.io.ros2_types import TRACKING_ERROR


def _write(out: McapOutput, value: float) -> None:
    out.write_flat("/tracking_error", TRACKING_ERROR, [0, 7_000_000], np.full((2, 6), value))


def test_exception_inside_the_block_leaves_nothing(tmp_path: Path) -> None:
    target = tmp_path / "run.mcap"
    for error in (RuntimeError("boom"), KeyboardInterrupt()):
        with pytest.raises(type(error)), McapOutput(target) as out:
            _write(out, 1.0)
            raise error
        assert list(tmp_path.iterdir()) == []


def test_exception_keeps_an_existing_target(tmp_path: Path) -> None:
    target = tmp_path / "run.mcap"
    with McapOutput(target) as out:
        _write(out, 1.0)
    before = target.read_bytes()
    with pytest.raises(KeyboardInterrupt), McapOutput(target, force=True) as out:
        _write(out, 2.0)
        raise KeyboardInterrupt
    assert target.read_bytes() == before
    assert list(tmp_path.iterdir()) == [target]


def test_interrupt_while_renaming_removes_the_temporary_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "run.mcap"

    def interrupted(src: object, dst: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", interrupted)  # the commit with --force
    monkeypatch.setattr(os, "link", interrupted)  # the commit without
    for force in (False, True):
        with pytest.raises(KeyboardInterrupt), McapOutput(target, force=force) as out:
            _write(out, 1.0)
        assert list(tmp_path.iterdir()) == []


def test_existing_target_is_refused_without_force(tmp_path: Path) -> None:
    target = tmp_path / "run.mcap"
    target.write_bytes(b"precious")
    with (
        pytest.raises(OutputExistsError, match="exists; use force=True") as info,
        McapOutput(target) as out,
    ):
        _write(out, 1.0)
    assert str(target) in info.value.message
    assert target.read_bytes() == b"precious"
    with McapOutput(target, force=True) as out:
        _write(out, 3.0)
    np.testing.assert_array_equal(read_mcap(target).flat("/tracking_error").matrix(), 3.0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap"]


def test_bad_targets(tmp_path: Path) -> None:
    with (
        pytest.raises(InvalidInputError, match="does not exist"),
        McapOutput(tmp_path / "a" / "b.mcap"),
    ):
        pass
    with pytest.raises(InvalidInputError, match="is a folder"), McapOutput(tmp_path, force=True):
        pass


def test_file_mode_follows_umask(tmp_path: Path) -> None:
    target = tmp_path / "run.mcap"
    with McapOutput(target) as out:
        _write(out, 1.0)
    mask = os.umask(0)
    os.umask(mask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~mask
