"""A sweep's processes under hostile conditions: its parent killed, a worker killed or
stopped, more workers asked for than there are runs or cores, a sweep too large to just
start. Each in a child process; what is left is checked from /proc.

Faults are injected in the child by a prelude (Python run before rtcli's main; a forked
worker inherits it), never by a test hook in rtcli.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

from tests.hostile.checks import assert_refused
from tests.hostile.corpus import gone_within, processes_naming, run_rtcli, start_rtcli

pytestmark = pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc")

SMALL = "grid:\n  path: [skew-sine.yaml]\n  load: [0, 50]\n  adaptive: [false, true]\n"
"""4 runs of the 7 s path."""


def _spec(folder: Path, text: str, name: str = "sweep.yaml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def _long(folder: Path, runs: int = 300) -> Path:
    seeds = ", ".join(str(k) for k in range(runs))
    return _spec(
        folder, f"grid:\n  path: [four-waves.yaml]\n  adaptive: [true]\n  seed: [{seeds}]\n"
    )


def test_a_killed_sweep_leaves_no_worker_and_no_staging(tmp_path: Path) -> None:
    """kill -9 of the parent: its workers die with it (5 s later none is alive), and the
    janitor removes the kept runs' staging folder."""
    spec, kept = _long(tmp_path), tmp_path / "kept"
    kept.mkdir()
    args = ["sweep", spec, "-o", "long.mcap", "--workers", "2", "--keep-runs", kept, "-q"]
    process = start_rtcli(args, tmp_path)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not any(p.iterdir() for p in kept.glob(".rtcli-*")):
        time.sleep(0.05)  # until the workers write runs
    time.sleep(0.3)
    assert len(processes_naming(str(tmp_path))) >= 4  # the parent, two workers, the janitor
    process.kill()
    process.wait(timeout=10)
    time.sleep(5)
    assert processes_naming(str(tmp_path)) == []
    assert list(kept.iterdir()) == []  # no kept/.rtcli-sweep-*
    assert not (tmp_path / "long.mcap").exists()
    process.communicate()


KILL_IN_A_WORKER = """
import os, signal
import rtcli.io.atomic as atomic
parent, real = os.getpid(), os.fsync
def fsync(fd):
    if os.getpid() != parent and not os.path.exists({marker!r}):
        open({marker!r}, "w").close()
        os.kill(os.getpid(), signal.SIGKILL)  # its temporary kept file half written
    real(fd)
atomic.os.fsync = fsync
"""


def test_a_worker_killed_while_writing_leaves_no_temporary_file(tmp_path: Path) -> None:
    kept = tmp_path / "kept"
    kept.mkdir()
    marker = tmp_path / "killed"
    outcome = run_rtcli(
        ["sweep", _spec(tmp_path, SMALL), "-o", "s.mcap", "--workers", "2", "--keep-runs",
         kept, "-q"],
        tmp_path, KILL_IN_A_WORKER.format(marker=str(marker)),
    )  # fmt: skip
    assert outcome.code == 0, outcome.stderr
    assert marker.exists() and "Traceback" not in outcome.stderr
    assert outcome.stdout.startswith("s.mcap: 4 runs (4 ok)")  # the killed one retried
    assert sorted(p.name for p in kept.iterdir()) == [f"run-{k:04d}.mcap" for k in range(4)]
    assert processes_naming(str(tmp_path)) == []


STOP_A_WORKER = """
import os, signal
import rtcli.api.local_workers as workers
workers.DEADLINE_FLOOR, workers.SLACK = 3.0, 1.0
real = workers.run_one
def run_one(context, run, between=None):
    if run.index == 2:
        os.kill(os.getpid(), signal.SIGSTOP)
    return real(context, run, between)
workers.run_one = run_one
"""


def test_a_stopped_worker_is_noticed_retried_once_then_a_failed_row(tmp_path: Path) -> None:
    started = time.monotonic()
    outcome = run_rtcli(
        ["sweep", _spec(tmp_path, SMALL), "-o", "s.mcap", "--workers", "2"],
        tmp_path, STOP_A_WORKER, timeout=60,
    )  # fmt: skip
    assert outcome.code == 0, outcome.stderr
    assert time.monotonic() - started < 40
    assert outcome.stdout.startswith("s.mcap: 4 runs (3 ok, 1 failed)"), outcome.stdout
    assert "Warning: 1 run(s) failed; their rows say why" in outcome.stderr
    assert processes_naming(str(tmp_path)) == []  # the stopped ones were killed
    report = run_rtcli(["report", "s.mcap", "--json"], tmp_path)
    import json

    row = json.loads(report.stdout)["rows"][2]
    assert row["outcome"] == "failed"
    assert row["reason"].startswith("the worker running it stopped answering (silent for ")
    assert row["reason"].endswith(" s), 2 times")


COUNT_WORKERS = """
import atexit, multiprocessing.process
started = []
real = multiprocessing.process.BaseProcess.start
def start(self):
    started.append(1)
    real(self)
multiprocessing.process.BaseProcess.start = start
atexit.register(lambda: open({out!r}, "w").write(str(len(started))))
"""


def test_workers_beyond_the_cores_or_the_runs_are_capped(tmp_path: Path) -> None:
    seeds = ", ".join(str(k) for k in range(40))
    spec = _spec(tmp_path, f"grid:\n  path: [skew-sine.yaml]\n  seed: [{seeds}]\n")
    count = tmp_path / "count"
    outcome = run_rtcli(
        ["sweep", spec, "-o", "s.mcap", "--workers", "10000", "-q"], tmp_path,
        COUNT_WORKERS.format(out=str(count)),
    )  # fmt: skip
    assert outcome.code == 0, outcome.stderr
    cores = len(os.sched_getaffinity(0))
    cap = min(2 * cores, 40)
    assert outcome.stderr.splitlines()[0] == (
        f"Note: --workers 10,000 capped at {cap}: at most 2 per core on {cores} core"
        f"{'s' if cores != 1 else ''} (MAX_WORKERS_PER_CORE, rtcli/core/limits.py)"
    )
    assert int(count.read_text()) == cap  # processes started: no more
    assert outcome.peak_mb <= 300
    assert outcome.stdout.startswith("s.mcap: 40 runs (40 ok)")


COUNT_DASK_WORKERS = """
import atexit, distributed
asked = []
real = distributed.LocalCluster.__init__
def init(self, *args, **kwargs):
    asked.append(kwargs["n_workers"])
    real(self, *args, **kwargs)
distributed.LocalCluster.__init__ = init
atexit.register(lambda: open({out!r}, "w").write(str(asked)))
"""


def test_a_local_cluster_beyond_the_runs_is_capped(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    count = tmp_path / "count"
    outcome = run_rtcli(
        ["sweep", _spec(tmp_path, SMALL), "-o", "s.mcap", "--scheduler", "local",
         "--workers", "12", "-q"],
        tmp_path, COUNT_DASK_WORKERS.format(out=str(count)),
    )  # fmt: skip
    assert outcome.code == 0, outcome.stderr
    assert outcome.stderr.startswith("Note: --workers 12 capped at 4: the sweep has 4 runs")
    assert count.read_text() == "[4]"
    assert gone_within(str(tmp_path), 5) == []


def test_a_sweep_of_a_hundred_million_replays_does_not_just_start(tmp_path: Path) -> None:
    seeds = ", ".join(str(k) for k in range(10_000))
    spec = _spec(
        tmp_path,
        f"grid:\n  path: [four-waves.yaml]\n  load: [0, 5, 10, 15, 20, 25, 30, 35, 40, 50]\n"
        f"  seed: [{seeds}]\n  generations: [1000]\n",
    )
    started = time.monotonic()
    outcome = run_rtcli(["sweep", spec, "-o", "big.mcap", "--workers", "2"], tmp_path)
    assert time.monotonic() - started < 30
    text = assert_refused(
        outcome, 1, "100,000,000 replays, 340,100,000,000 path samples: about ",
        "more than MAX_SWEEP_SAMPLES = 5,000,000,000", "and no terminal to ask",
    )  # fmt: skip
    assert text.splitlines()[-1] == "Hint: add --yes to run it, or split the sweep"
    assert not (tmp_path / "big.mcap").exists()


def test_a_long_sweep_says_how_long_before_it_starts(tmp_path: Path) -> None:
    """A sweep estimated at ten seconds or more says so (here stopped by the first row)."""
    prelude = """
import os, signal
import rtcli.api.sweeps as sweeps
real = sweeps.run_all
def run_all(*args):
    os.kill(os.getpid(), signal.SIGINT)
    return real(*args)
sweeps.run_all = run_all
"""
    outcome = run_rtcli(
        ["sweep", _long(tmp_path, 5000), "-o", "s.mcap", "--workers", "1"], tmp_path, prelude
    )
    assert outcome.code == 130, outcome.stderr
    first = outcome.stderr.splitlines()[0]
    assert first.startswith("Note: 5,000 replays, 17,005,000 path samples: about "), first
    assert first.endswith(" s on 1 worker"), first
    assert outcome.stderr.splitlines()[-1] == "Interrupted (SIGINT): no output was written."


def test_ctrl_c_of_a_dask_sweep_prints_no_worker_traceback(tmp_path: Path) -> None:
    """SIGINT to the whole process group, as a terminal's Ctrl-C sends it."""
    pytest.importorskip("distributed")
    spec = _spec(
        tmp_path,
        "grid:\n  path: [four-waves.yaml]\n  adaptive: [true]\n  seed: ["
        + ", ".join(str(k) for k in range(20))
        + "]\n  generations: [200]\n",
    )
    args = ["sweep", spec, "-o", "d.mcap", "--scheduler", "local", "--workers", "2", "-q"]
    process = start_rtcli(args, tmp_path, start_new_session=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(_descendants(process.pid)) < 2:
        time.sleep(0.1)  # until the cluster's workers run
    time.sleep(2.0)
    os.killpg(process.pid, signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert err == "Interrupted (SIGINT): no output was written.\n"
    assert not (tmp_path / "d.mcap").exists()
    deadline = time.monotonic() + 5
    while _descendants(process.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _descendants(process.pid) == []


def _descendants(pid: int) -> list[int]:
    """Processes of `pid`'s group (the cluster's workers are spawned into it)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and int(entry.name) != pid:
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except (OSError, IndexError):
                continue
            if int(fields[2]) == pid and fields[0] != "Z":
                found.append(int(entry.name))
    return found


CTRL_Z = """
import os, time
import rtcli.api.local_workers as workers
workers.DEADLINE_FLOOR, workers.SLACK = 3.0, 1.0
real = workers.run_one
def run_one(context, run, between=None):
    with open({starts!r}, "a") as starts:
        starts.write(f"{{run.index}}\\n")
    while not os.path.exists({go!r}):  # a long replay, as long as the test wants
        time.sleep(0.01)
    return real(context, run, between)
workers.run_one = run_one
"""


def test_a_ctrl_z_of_the_whole_sweep_is_no_silence(tmp_path: Path) -> None:
    """The sweep and its workers stopped together mid-run (SIGSTOP to the group, as Ctrl-Z
    sends SIGTSTP) for longer than a worker may be silent (3 s here), then continued: no
    worker is taken as stopped, no run is tried again."""
    spec = _spec(tmp_path, "grid:\n  path: [skew-sine.yaml]\n  seed: [0, 1]\n")
    starts, go = tmp_path / "starts", tmp_path / "go"
    args = ["sweep", spec, "-o", "s.mcap", "--workers", "2", "-q"]
    prelude = CTRL_Z.format(starts=str(starts), go=str(go))
    process = start_rtcli(args, tmp_path, prelude, start_new_session=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (
        starts.exists() and starts.read_text().count("\n") == 2
    ):
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGSTOP)
    time.sleep(5.0)
    os.killpg(process.pid, signal.SIGCONT)
    time.sleep(1.5)  # the parent awake, its workers still busy: not silent for 3 s yet
    go.touch()
    out, err = process.communicate(timeout=120)
    assert process.returncode == 0, err
    assert out.startswith("s.mcap: 2 runs (2 ok)"), out + err
    assert sorted(_lines(starts)) == ["0", "1"]  # each run started once
    assert gone_within(str(tmp_path), 5) == []


def _lines(path: Path) -> list[str]:
    return path.read_text().split() if path.exists() else []
