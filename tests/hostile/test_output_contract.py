"""The output contract under signals and races: a signal before the commit leaves nothing
(exit 128 + its number), one after it changes nothing (the exit code says the write
completed), two writers of one output cannot both succeed, links and over-long names are
refused before any work.

Faults are injected in the child process by a prelude that wraps an `os` function of
`rtcli.io.atomic` (no test hook in rtcli itself): a signal sent from inside `fsync` arrives
while the temporary file is written, one sent from inside `link` while the commit runs.
"""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from rtcli.io.atomic import OutputExistsError
from rtcli.io.mcap import McapOutput, read_mcap
from rtcli.io.ros2_types import TRACKING_ERROR
from tests.hostile.checks import FOUR_WAVES, OPERATOR, SKEW_SINE, cli, edited, refused
from tests.hostile.corpus import run_rtcli

SIGNAL_IN = """
import os, signal
import rtcli.io.atomic as atomic
real = getattr(os, {where!r})
def faulty(*args):
    {before}
    result = real(*args)
    {after}
    return result
setattr(atomic.os, {where!r}, faulty)
"""


def _prelude(where: str, signum: int, after: bool) -> str:
    kill = f"os.kill(os.getpid(), {int(signum)})"
    return SIGNAL_IN.format(
        where=where, before="pass" if after else kill, after=kill if after else "pass"
    )


def _skew_sine(folder: Path, *extra: str, prelude: str = "", name: str = "path.mcap") -> object:
    return run_rtcli(["trajectory", "skew-sine", SKEW_SINE, "-o", name, *extra], folder, prelude)


@pytest.mark.parametrize(
    ("signum", "code"),
    [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)],
    ids=["SIGINT", "SIGTERM", "SIGHUP"],
)
def test_a_signal_while_writing_leaves_nothing(tmp_path: Path, signum: int, code: int) -> None:
    outcome = run_rtcli(
        ["trajectory", "skew-sine", SKEW_SINE, "-o", "path.mcap"],
        tmp_path,
        _prelude("fsync", signum, after=False),
    )
    assert outcome.code == code, outcome.stderr
    name = signal.Signals(signum).name
    assert outcome.stderr == f"Interrupted ({name}): no output was written.\n"
    assert list(tmp_path.iterdir()) == []


def test_a_signal_while_replacing_keeps_the_old_file(tmp_path: Path) -> None:
    assert run_rtcli(["trajectory", "skew-sine", FOUR_WAVES, "-o", "path.mcap"], tmp_path).code == 0
    before = (tmp_path / "path.mcap").read_bytes()
    outcome = run_rtcli(
        ["trajectory", "skew-sine", SKEW_SINE, "-o", "path.mcap", "--force"],
        tmp_path,
        _prelude("fsync", signal.SIGTERM, after=False),
    )
    assert outcome.code == 143
    assert [p.name for p in tmp_path.iterdir()] == ["path.mcap"]
    assert (tmp_path / "path.mcap").read_bytes() == before


@pytest.mark.parametrize(
    ("where", "force"), [("link", False), ("replace", True)], ids=["link", "replace-force"]
)
def test_a_signal_during_the_commit_is_a_completed_write(
    tmp_path: Path, where: str, force: bool
) -> None:
    if force:
        (tmp_path / "path.mcap").write_bytes(b"old")
    extra = ["--force"] if force else []
    outcome = run_rtcli(
        ["trajectory", "skew-sine", SKEW_SINE, "-o", "path.mcap", *extra],
        tmp_path,
        _prelude(where, signal.SIGINT, after=True),
    )
    assert outcome.code == 0, outcome.stderr
    assert outcome.stdout.startswith("path.mcap: 1001 samples")
    assert [p.name for p in tmp_path.iterdir()] == ["path.mcap"]
    assert read_mcap(tmp_path / "path.mcap").has_topic("/trajectory")


def test_a_signal_after_the_commit_is_a_completed_write(tmp_path: Path) -> None:
    """The window between the rename and the exit (printing, interpreter shutdown)."""
    prelude = """
import os, signal
import rtcli.io.mcap.writer as mcap_file
real = mcap_file.write_atomically
def then_interrupted(*args):
    real(*args)
    os.kill(os.getpid(), signal.SIGINT)
mcap_file.write_atomically = then_interrupted
"""
    (tmp_path / "path.mcap").write_bytes(b"old")
    outcome = run_rtcli(
        ["trajectory", "skew-sine", SKEW_SINE, "-o", "path.mcap", "--force"], tmp_path, prelude
    )
    assert outcome.code == 0, outcome.stderr
    assert outcome.stderr == ""
    assert read_mcap(tmp_path / "path.mcap").has_topic("/trajectory")


def _write(target: Path, value: float, force: bool = False) -> None:
    with McapOutput(target, force=force) as out:
        out.write_flat("/e", TRACKING_ERROR, [0], np.full((1, 6), value))


def test_an_output_created_meanwhile_is_not_overwritten(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """While writer A syncs its temporary file (its checks passed), writer B writes the
    output; A's commit then fails and B's file stays."""
    from rtcli.io import atomic

    target = tmp_path / "run.mcap"
    real = atomic.os.fsync
    calls = []

    def competing(fd: int) -> None:
        calls.append(fd)
        if len(calls) == 1:
            _write(target, 2.0)  # B, from start to end
        real(fd)

    monkeypatch.setattr(atomic.os, "fsync", competing)
    with (
        pytest.raises(OutputExistsError, match="created by another program while rtcli worked"),
        McapOutput(target) as slow,
    ):
        slow.write_flat("/e", TRACKING_ERROR, [0], np.full((1, 6), 1.0))
    assert read_mcap(target).flat("/e").matrix()[0, 0] == 2.0
    assert [p.name for p in tmp_path.iterdir()] == ["run.mcap"]


def test_two_processes_writing_one_output_cannot_both_succeed(tmp_path: Path) -> None:
    """Both pass the early check and write their temporary files, held at `fsync` until
    a go file appears; then both commit at once: exactly one wins."""
    go = tmp_path / "go"
    prelude = f"""
import os, time
import rtcli.io.atomic as atomic
real = os.fsync
def held(fd):
    while not os.path.exists({str(go)!r}):
        time.sleep(0.01)
    real(fd)
atomic.os.fsync = held
"""
    work = tmp_path / "work"
    work.mkdir()
    code = f"{prelude}\nfrom rtcli.cli.app import main\nmain()"
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", code, "trajectory", "skew-sine", str(spec), "-o", "out.mcap"],
            cwd=work,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for spec in (SKEW_SINE, FOUR_WAVES)
    ]
    deadline = time.monotonic() + 60
    while len(list(work.glob(".out.mcap.*.tmp"))) < 2 and time.monotonic() < deadline:
        time.sleep(0.02)
    go.touch()
    results = [(p.wait(), *p.communicate()) for p in procs]
    codes = sorted(r[0] for r in results)
    assert codes == [0, 1], results
    loser = next(r for r in results if r[0] == 1)
    assert "was created by another program while rtcli worked" in loser[2]
    winner = next(i for i, r in enumerate(results) if r[0] == 0)
    samples = read_mcap(work / "out.mcap").joint_trajectory("/trajectory").positions.shape[0]
    assert samples == (1001, 3401)[winner]
    assert [p.name for p in work.iterdir()] == ["out.mcap"]


def test_links_as_outputs_are_refused(tmp_path: Path) -> None:
    folder = tmp_path / "work"
    folder.mkdir()
    dangling = folder / "dangling.mcap"
    dangling.symlink_to(folder / "nowhere.mcap")
    kept = folder / "kept.mcap"
    kept.write_bytes(b"precious")
    linked = folder / "linked.mcap"
    linked.symlink_to(kept)
    for link, extra in ((dangling, []), (linked, ["--force"])):
        refused(
            ["trajectory", "skew-sine", SKEW_SINE, "-o", link, *extra],
            folder,
            1,
            f"{link}: is a symbolic link; rtcli writes regular files",
        )
    assert dangling.is_symlink() and linked.is_symlink()
    assert kept.read_bytes() == b"precious"


def test_a_name_too_long_is_refused_before_any_work(tmp_path: Path) -> None:
    folder = tmp_path / "work"
    folder.mkdir()
    spec = tmp_path / "too-long-a-path.yaml"
    spec.write_text(edited(FOUR_WAVES.read_text(), r"^rest_after: .*$", "rest_after: 1.0e6"))
    name = folder / ("n" * 300 + ".mcap")
    for command in (["replay", spec, "-q"], ["trajectory", "skew-sine", spec]):
        refused(
            [*command, "-o", name], folder, 1, "a file name of 305 bytes; the folder allows 255"
        )


def test_a_long_name_within_the_limit_is_written(tmp_path: Path) -> None:
    name = "a" * 250 + ".mcap"
    outcome = cli(["trajectory", "skew-sine", SKEW_SINE, "-o", tmp_path / name])
    assert outcome.code == 0, outcome.stderr
    assert [p.name for p in tmp_path.iterdir()] == [name]


@pytest.mark.parametrize(
    "command",
    [
        ["trajectory", "skew-sine", SKEW_SINE],
        ["feedforward", FOUR_WAVES],
        ["replay", SKEW_SINE, "-q"],
        ["teach", OPERATOR],
        ["sweep", "load-model-error.yaml", "-q"],
        ["plot", "PLACEHOLDER"],
    ],
    ids=["trajectory", "feedforward", "replay", "teach", "sweep", "plot"],
)
def test_force_replaces_no_device_for_any_command(tmp_path: Path, command: list[object]) -> None:
    """Issue 20: `-o /dev/null -f` replaced the device with a regular file (as root)."""
    target, kind = Path("/dev/null"), "a character device"
    if command[0] == "plot":  # a figure's name says its format: a FIFO of that name
        run, target, kind = tmp_path / "path.mcap", tmp_path / "fig.png", "a FIFO (named pipe)"
        assert cli(["trajectory", "skew-sine", SKEW_SINE, "-o", run]).code == 0
        os.mkfifo(target)
        command = ["plot", run]
    refused([*command, "-o", target, "-f"], tmp_path, 1, f"{target}: is {kind}, not a regular file")
    assert target.is_char_device() or target.is_fifo()


def test_force_over_a_fifo_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "out.mcap"
    os.mkfifo(fifo)
    refused(
        ["trajectory", "skew-sine", SKEW_SINE, "-o", fifo, "-f"], tmp_path, 1,
        f"{fifo}: is a FIFO (named pipe), not a regular file",
    )  # fmt: skip
    assert stat.S_ISFIFO(fifo.lstat().st_mode)
