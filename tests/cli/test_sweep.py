"""`rtcli sweep` as a user runs it: the shipped sweep, the same bytes on every executor,
reports, gates, comparisons, heat maps, tables, and an interrupt that leaves nothing."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rtcli.cli.app import app

SMALL = "grid:\n  path: [skew-sine.yaml]\n  load: [0, 50]\n  adaptive: [false, true]\n"


def rtcli(*args: str | Path, cwd: Path | None = None) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of one command, in `cwd`."""
    before = Path.cwd()
    if cwd is not None:
        os.chdir(cwd)
    try:
        result = CliRunner().invoke(app, [str(a) for a in args])
    finally:
        os.chdir(before)
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result.exit_code, result.stdout, result.stderr


@pytest.fixture(scope="module")
def shipped(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The shipped 154-run sweep, run as a user would (every core)."""
    folder = tmp_path_factory.mktemp("shipped")
    code, out, err = rtcli("sweep", "load-model-error.yaml", "-o", "sweep.mcap", "-q", cwd=folder)
    assert code == 0, err
    assert out.startswith("sweep.mcap: 154 runs (154 ok) in ")
    return folder / "sweep.mcap"


def test_the_shipped_sweep_gives_the_same_bytes_on_a_dask_local_cluster(
    shipped: Path, tmp_path: Path
) -> None:
    pytest.importorskip("distributed")
    code, _, err = rtcli(
        "sweep", "load-model-error.yaml", "-o", "sweep.mcap", "-q", "--scheduler", "local",
        "--workers", "2", cwd=tmp_path,
    )  # fmt: skip
    assert code == 0, err
    assert (tmp_path / "sweep.mcap").read_bytes() == shipped.read_bytes()


def test_report_summarises_a_sweep_and_gates_on_its_worst_run(shipped: Path) -> None:
    code, out, _ = rtcli("report", shipped)
    assert code == 0
    assert "sweep · 154 runs · four-wave path" in out
    assert "outcomes: 154 ok, 0 diverged, 0 failed" in out
    assert "Runs, the worst first (20 of 154; --json has every row)" in out
    code, out, _ = rtcli("report", shipped, "--json")
    document = json.loads(out)
    assert document["schema"] == "rtcli.sweep-report/1" and len(document["rows"]) == 154
    assert set(document["varied"]) == {"model_error", "load", "adaptive"}
    worst = document["axes"]["turntable"]["worst"]
    assert worst["rms_turntable"] == max(r["rms_turntable"] for r in document["rows"])
    limit = worst["rms_turntable"]
    code, _, err = rtcli("report", shipped, "--max-rms", f"turntable={limit * 1.001}")
    assert code == 0 and f"(run {worst['index']}) within --max-rms" in err
    code, _, err = rtcli("report", shipped, "--max-rms", f"turntable={limit * 0.999}")
    assert code == 4
    assert err.splitlines()[-1] == "Error: 1 of 1 thresholds failed on the sweep"


def test_compare_sweeps_gates_a_regression(shipped: Path, tmp_path: Path) -> None:
    spec = tmp_path / "worse.yaml"
    spec.write_text(
        "grid:\n  path: [four-waves.yaml]\n  model_error: [-0.4, 0.0]\n  adaptive: [false]\n"
    )
    assert rtcli("sweep", spec, "-o", tmp_path / "worse.mcap", "-q")[0] == 0
    code, out, err = rtcli("compare", "sweeps", shipped, shipped, "--fail-if-worse", "0")
    assert code == 0 and "are better, 0 worse" in out
    code, out, err = rtcli(
        "compare", "sweeps", shipped, tmp_path / "worse.mcap", "--fail-if-worse", "5",
        "--axis", "turntable",
    )  # fmt: skip
    assert code == 4, err
    assert "worse.mcap: worst turntable RMS" in err and "exceeds --fail-if-worse 5 %" in err
    code, _, err = rtcli("compare", "runs", shipped, shipped)
    assert code == 1 and "Hint: compare sweeps with `rtcli compare sweeps`" in err


def test_the_heat_map_and_the_errors_of_a_sweep(shipped: Path, tmp_path: Path) -> None:
    code, _, _ = rtcli("plot", shipped, "--what", "heatmap", "-o", tmp_path / "map.png")
    assert code == 0 and (tmp_path / "map.png").read_bytes().startswith(b"\x89PNG")
    code, _, err = rtcli("plot", shipped, "-o", tmp_path / "errors.png")
    assert code == 1 and "Hint: plot a sweep's heat map with --what heatmap" in err


def test_tables_and_kept_runs(tmp_path: Path) -> None:
    spec = tmp_path / "small.yaml"
    spec.write_text(SMALL)
    (tmp_path / "runs").mkdir()
    code, _, err = rtcli(
        "sweep", spec, "-o", tmp_path / "a.mcap", "--table", tmp_path / "a.csv",
        "--keep-runs", tmp_path / "runs", "--workers", "1", "-q",
    )  # fmt: skip
    assert code == 0, err
    assert (tmp_path / "a.csv").read_text().count("\n") == 5
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == [
        f"run-{k:04d}.mcap" for k in range(4)
    ]
    code, _, _ = rtcli("sweep", spec, "-o", tmp_path / "b.mcap", "--workers", "2", "-q")
    assert code == 0
    # the executor is not recorded: the same sweep, the same bytes (but for its own name)
    a = (tmp_path / "a.mcap").read_bytes()
    b = (tmp_path / "b.mcap").read_bytes()
    assert len(a) == len(b)
    code, _, err = rtcli("sweep", spec, "-o", tmp_path / "c.mcap", "--table", tmp_path / "c.xls")
    assert code == 1 and err.splitlines()[0] == (
        f"Error: --table {tmp_path / 'c.xls'}: unknown table format '.xls'; expected one of "
        ".csv, .parquet"
    )
    code, _, err = rtcli("sweep", spec, "-o", tmp_path / "c.mcap", "--keep-runs", tmp_path / "no")
    assert (
        code == 1 and err.splitlines()[0] == f"Error: --keep-runs {tmp_path / 'no'}: no such folder"
    )
    code, _, err = rtcli("sweep", spec, "-o", tmp_path / "c.mcap", "--workers", "0")
    assert code == 1 and err.splitlines()[0] == "Error: --workers 0: expected an integer >= 1"
    code, _, err = rtcli("sweep", spec, "-o", tmp_path / "c.mcap", "--scheduler", "udp://x")
    assert code == 1 and "expected local or tcp://HOST:PORT" in err
    assert not (tmp_path / "c.mcap").exists()


def _processes_with(marker: str) -> list[int]:
    """PIDs whose command line names `marker` (a forked worker shares its parent's)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if marker in (entry / "cmdline").read_bytes().decode(errors="replace"):
                    found.append(int(entry.name))
            except OSError:
                continue
    return found


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc")
def test_ctrl_c_stops_the_workers_and_leaves_nothing_behind(tmp_path: Path) -> None:
    spec = tmp_path / "long.yaml"
    seeds = ", ".join(str(k) for k in range(200))
    spec.write_text(f"grid:\n  path: [four-waves.yaml]\n  adaptive: [true]\n  seed: [{seeds}]\n")
    (tmp_path / "runs").mkdir()
    marker = str(tmp_path / "long.mcap")
    command = [
        sys.executable, "-m", "rtcli", "sweep", str(spec), "-o", marker,
        "--keep-runs", str(tmp_path / "runs"), "--workers", "2", "-q",
    ]  # fmt: skip
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    staging = tmp_path / "runs"
    while time.monotonic() < deadline and not any(staging.iterdir()):
        time.sleep(0.05)  # until the workers are writing runs
    time.sleep(0.3)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert err.splitlines()[-1] == "Interrupted (SIGINT): no output was written."
    assert not Path(marker).exists() and list(staging.iterdir()) == []
    assert _processes_with(marker) == []


def test_a_series_of_replays_is_bounded_before_any_work(tmp_path: Path) -> None:
    code, _, err = rtcli("replay", "-o", tmp_path / "g.mcap", "--generations", "1001")
    assert code == 1 and err.splitlines()[0] == (
        "Error: --generations 1001: expected 1 to 1,000 successive replays (a fixed limit, "
        "rtcli/core/limits.py)"
    )
    assert list(tmp_path.iterdir()) == []


def test_outputs_that_are_one_file_are_refused_before_any_run(tmp_path: Path) -> None:
    spec = tmp_path / "small.yaml"
    spec.write_text(SMALL)
    (tmp_path / "out.csv").write_text("mine")
    code, _, err = rtcli("sweep", spec, "-o", "out.csv", "--table", "out.csv", "-f", cwd=tmp_path)
    assert code == 1 and err.splitlines() == [
        "Error: --table out.csv: is also -o out.csv; each output needs a file of its own",
        "Hint: choose another --table",
    ]
    assert (tmp_path / "out.csv").read_text() == "mine"
    kept = tmp_path / "kept"
    kept.mkdir()
    (kept / "run-0000.mcap").write_bytes(b"a kept run")
    for force, error in (
        (["-f"], "-o kept/run-0000.mcap: is also a run file that --keep-runs kept writes"),
        ([], "kept/run-0000.mcap: exists; use --force to overwrite"),
    ):
        code, _, err = rtcli(
            "sweep", spec, "-o", "kept/run-0000.mcap", "--keep-runs", "kept", *force, cwd=tmp_path
        )
        assert code == 1 and err.splitlines()[0] == f"Error: {error}"
        assert [p.name for p in kept.iterdir()] == ["run-0000.mcap"]
        assert (kept / "run-0000.mcap").read_bytes() == b"a kept run"
    code, _, err = rtcli("sweep", spec, "-o", "/dev/null", "-f")
    assert code == 1 and err.splitlines()[0] == (
        "Error: /dev/null: is a character device, not a regular file; rtcli writes regular "
        "files and replaces no other kind (--force included)"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept", "out.csv", "small.yaml"]


def test_a_large_sweep_needs_yes_where_no_terminal_can_answer(tmp_path: Path) -> None:
    spec = tmp_path / "large.yaml"
    seeds = ", ".join(str(k) for k in range(1_000))
    spec.write_text(
        f"grid:\n  path: [four-waves.yaml]\n  load: [0, 25, 50]\n  seed: [{seeds}]\n"
        "  generations: [1000]\n"
    )
    code, out, err = rtcli("sweep", spec, "-o", tmp_path / "l.mcap", "--workers", "2")
    assert code == 1 and out == ""
    assert err.splitlines()[0].startswith(
        "Error: 3,000,000 replays, 10,203,000,000 path samples: about "
    )
    assert err.splitlines()[1] == "Hint: add --yes to run it, or split the sweep"
    assert list(tmp_path.iterdir()) == [spec]
