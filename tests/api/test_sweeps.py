"""Sweeps: the grid's runs in a fixed order, one row each whatever executes them, rows that
are what `rtcli report` says of the runs, and no run lost to a dying worker."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
from pathlib import Path

import numpy as np
import pytest

import rtcli
from rtcli.api import executors, local_workers
from rtcli.api.sweep_result import read_sweep
from rtcli.api.sweeps import plan, sweep
from rtcli.core.errors import InvalidInputError
from rtcli.core.limits import MAX_SWEEP_RUNS
from rtcli.core.study.sweep import (
    COLUMN_NAMES,
    COLUMNS,
    SETTINGS,
    Defaults,
    SweepSpec,
    SweepTable,
    expand,
)
from rtcli.io.strict_yaml import ProfileError
from rtcli.io.sweep_file import table_bytes

SMALL = """\
description: a small sweep
grid:
  path: [skew-sine.yaml]
  model_error: [-0.2, 0.0]
  load: [0, 50]
  adaptive: [false, true]
"""
DEFAULTS = Defaults(50.0, "payload", 1.0, 1)


def write(folder: Path, text: str, name: str = "sweep.yaml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write(tmp_path_factory.mktemp("sweeps"), SMALL)


@pytest.fixture(scope="module")
def in_process(small: Path) -> rtcli.api.sweep_result.Sweep:
    return sweep(small, workers=1)


def test_the_grid_expands_in_order_the_first_setting_slowest(small: Path) -> None:
    _, context, runs = plan(small)
    assert len(runs) == 8 and [r.index for r in runs] == list(range(8))
    assert [(r.model_error, r.load, r.adaptive) for r in runs[:4]] == [
        (-0.2, 0.0, False), (-0.2, 0.0, True), (-0.2, 50.0, False), (-0.2, 50.0, True),
    ]  # fmt: skip
    assert {r.structure for r in runs} == {"payload"}  # the profile's default filled in
    assert set(context.paths) == {"skew-sine.yaml"}


def test_random_samples_are_seeded_and_crossed_with_the_grid() -> None:
    from rtcli.core.study.sweep import RandomSamples, SweepGrid

    spec = SweepSpec(
        grid=SweepGrid(adaptive=(False, True)),
        random=RandomSamples(count=5, seed=3, load=(0.0, 50.0), model_error=(-0.3, 0.3)),
    )
    runs = expand(spec, DEFAULTS)
    again = expand(spec, DEFAULTS)
    assert runs == again and len(runs) == 10
    loads = [r.load for r in runs]
    assert loads[:5] == loads[5:]  # the points with fixed gains, then with adaptation
    assert len(set(loads)) == 5 and all(0.0 <= v <= 50.0 for v in loads)
    other = expand(SweepSpec(grid=spec.grid, random=RandomSamples(5, 4, load=(0.0, 50.0),
                                                                  model_error=(-0.3, 0.3))),
                   DEFAULTS)  # fmt: skip
    assert [r.load for r in other] != loads


def test_a_bad_spec_lists_every_problem_with_its_key_path(tmp_path: Path) -> None:
    text = """\
grid:
  load: [0, 60]
  model_error: [-1.5]
  plant: [real]
  generations: [0]
random:
  count: 3
  load: [0, 10]
"""
    with pytest.raises(ProfileError) as raised:
        plan(write(tmp_path, text))
    message = str(raised.value)
    for expected in (
        "grid.load[1]: 60.0: expected 0 to 50 kg",
        "grid.model_error[0]: -1.5: expected -0.9 to 1",
        "grid.plant[0]: 'real': expected one of simulation, extended",
        "grid.generations[0]: 0: expected an integer from 1 to 1,000",
        "random.load: also listed in grid.load",
    ):
        assert expected in message, message


def test_too_many_runs_are_refused_before_anything_is_allocated(tmp_path: Path) -> None:
    values = ", ".join(str(k) for k in range(1000))
    text = f"grid:\n  seed: [{values}]\n  load: [0, 10, 20, 30, 40, 50]\n"
    text += f"  model_error: [{', '.join(['0.0'] * 17)}]\n"
    with pytest.raises(ProfileError, match=f"102,000 runs: more than MAX_SWEEP_RUNS = "
                                           f"{MAX_SWEEP_RUNS:,}"):  # fmt: skip
        plan(write(tmp_path, text))


def test_rows_are_what_rtcli_report_says_of_each_run(in_process, small: Path, tmp_path: Path
                                                      ) -> None:  # fmt: skip
    keep = tmp_path / "runs"
    keep.mkdir()
    kept = sweep(small, workers=1, keep_runs=keep)
    assert kept.to_bytes() == in_process.to_bytes()
    names = sorted(p.name for p in keep.iterdir())
    assert names == [f"run-{k:04d}.mcap" for k in range(8)]  # no staging folder left
    for row in in_process.rows:
        report = rtcli.report(keep / f"run-{row['index']:04d}.mcap").document
        for axis in rtcli.AXES:
            assert row[f"rms_{axis}"] == report["axes"][axis]["rms"]
            assert row[f"max_abs_{axis}"] == report["axes"][axis]["max_abs"]
            assert row[f"last_wave_rms_{axis}"] == report["axes"][axis]["last_wave_rms"]
        assert row["effort_arm_motor"] == report["effort"]["arm_motor"]["rms"]
        assert row["outcome"] == "ok" and math.isnan(row["diverged_time"])
    # the adaptive runs move the payload towards the real one (within one 7 s wave), the
    # fixed ones keep the model's
    for row in in_process.rows:
        if not row["adaptive"]:
            assert row["payload"] == 0.0
        elif row["model_error"] == 0.0:
            assert (row["payload"] > 20.0) if row["load"] == 50.0 else (row["payload"] < 5.0)
    with pytest.raises(InvalidInputError, match=re.escape("run-0000.mcap: exists")):
        sweep(small, workers=1, keep_runs=keep)


def test_the_table_is_the_same_bytes_whatever_executes_it(in_process, small: Path) -> None:
    for workers in (2, 3):
        assert sweep(small, workers=workers).to_bytes() == in_process.to_bytes()


def test_a_real_dask_local_cluster_gives_the_same_table_bytes(in_process, small: Path) -> None:
    pytest.importorskip("distributed")
    on_dask = sweep(small, workers=2, scheduler="local")
    assert on_dask.to_bytes() == in_process.to_bytes()
    assert table_bytes(on_dask.table, "csv") == table_bytes(in_process.table, "csv")


def test_a_diverged_run_is_a_row_not_a_crash(tmp_path: Path) -> None:
    text = "grid:\n  path: [skew-sine.yaml]\n  adaptive: [true]\n  adaptation_scale: [1, 1000]\n"
    result = sweep(write(tmp_path, text), workers=1)
    ok, diverged = result.rows
    assert ok["outcome"] == "ok" and diverged["outcome"] == "diverged"
    assert diverged["reason"].startswith("arm: runaway adaptation")
    assert 0.0 < diverged["diverged_time"] < 7.0 and diverged["samples"] < ok["samples"]
    assert result.counts == {"ok": 1, "diverged": 1, "failed": 0, "drifted": 0}
    assert result.worst("turntable")["index"] == 0  # a diverged run is listed apart


def _dying(marker: Path, index: int, always: bool):  # type: ignore[no-untyped-def]
    """run_one, but the worker running run `index` dies (once, or every time)."""
    original = local_workers.run_one

    def run(context, run, between=None):  # type: ignore[no-untyped-def]
        if run.index == index and (always or not marker.exists()):
            marker.touch()
            os._exit(9)
        return original(context, run, between)

    return run


@pytest.mark.skipif(os.name != "posix", reason="the fork start method")
def test_a_run_whose_worker_dies_is_retried_once_then_reported(
    in_process, small: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(local_workers, "run_one", _dying(tmp_path / "died", 5, always=False))
    retried = sweep(small, workers=2)
    assert (tmp_path / "died").exists() and retried.to_bytes() == in_process.to_bytes()
    monkeypatch.setattr(local_workers, "run_one", _dying(tmp_path / "dies", 5, always=True))
    reported = sweep(small, workers=2)
    row = reported.rows[5]
    assert row["outcome"] == "failed"
    assert row["reason"] == "the worker running it died (exit code 9), 2 times"
    assert all(math.isnan(row[f"rms_{a}"]) for a in rtcli.AXES)
    others = [r for k, r in enumerate(reported.table.rows) if k != 5]
    expected = [r for k, r in enumerate(in_process.table.rows) if k != 5]
    assert table_bytes(SweepTable(tuple(others)), "csv") == table_bytes(
        SweepTable(tuple(expected)), "csv"
    )


def test_the_sweep_file_reads_back_and_its_csv_and_parquet_hold_the_table(
    in_process, tmp_path: Path
) -> None:
    path = in_process.to_mcap(tmp_path / "sweep.mcap")
    back = read_sweep(path)
    assert back.to_bytes() == in_process.to_bytes() and back.description == "a small sweep"
    rows = list(csv.reader(io.StringIO(table_bytes(back.table, "csv").decode())))
    assert tuple(rows[0]) == COLUMN_NAMES and len(rows) == 9
    kinds = {c.name: c.kind for c in COLUMNS}
    for text_row, row in zip(rows[1:], back.table.rows, strict=True):
        for name, text, value in zip(COLUMN_NAMES, text_row, row, strict=True):
            parsed = {"float64": float, "uint32": int, "uint64": int,
                      "bool": lambda t: t == "true", "string": str}[kinds[name]](text)  # fmt: skip
            assert parsed == value or (math.isnan(parsed) and math.isnan(value)), name
    pq = pytest.importorskip("pyarrow.parquet")
    table = pq.read_table(io.BytesIO(table_bytes(back.table, "parquet")))
    assert table.column_names == list(COLUMN_NAMES)
    np.testing.assert_array_equal(table.column("rms_arm").to_numpy(), back.table.column("rms_arm"))
    assert table.column("plant").to_pylist() == list(back.table.column("plant"))
    assert table.schema.field("load").metadata == {
        b"unit": b"kg",
        b"doc": b"the real payload at the arm's tip",
    }


def test_rosbags_reads_every_row_as_rtcli_does(in_process, tmp_path: Path) -> None:
    from rosbags.highlevel import AnyReader

    path = in_process.to_mcap(tmp_path / "sweep.mcap")
    with AnyReader([path]) as reader:
        runs = [c for c in reader.connections if c.topic == "/sweep/runs"]
        messages = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(runs)]
    assert len(messages) == 8
    for message, row in zip(messages, in_process.rows, strict=True):
        for name in (*SETTINGS, "outcome", "rms_turntable", "payload"):
            assert getattr(message, name) == row[name], name


def test_seeds_keep_their_width_in_every_table(tmp_path: Path) -> None:
    """Issue 20: /sweep/runs stored seeds as uint32, so 4294967301 read back as 5."""
    from rosbags.highlevel import AnyReader
    from typer.testing import CliRunner

    from rtcli.cli.app import app

    seeds = [5, 4294967301, 2**63 - 1]  # the largest a YAML integer may be
    text = f"grid:\n  path: [skew-sine.yaml]\n  seed: [{', '.join(map(str, seeds))}]\n"
    result = sweep(write(tmp_path, text), workers=1)
    assert [r["seed"] for r in result.rows] == seeds
    assert result.rows[0]["rms_turntable"] != result.rows[1]["rms_turntable"]  # other noise
    path = result.to_mcap(tmp_path / "seeds.mcap")
    assert [r["seed"] for r in read_sweep(path).rows] == seeds
    done = CliRunner().invoke(app, ["report", str(path), "--json"])
    assert [r["seed"] for r in json.loads(done.stdout)["rows"]] == seeds
    rows = list(csv.DictReader(io.StringIO(table_bytes(result.table, "csv").decode())))
    assert [int(r["seed"]) for r in rows] == seeds
    with AnyReader([path]) as reader:
        runs = [c for c in reader.connections if c.topic == "/sweep/runs"]
        decoded = [reader.deserialize(raw, c.msgtype).seed for c, _, raw in reader.messages(runs)]
    assert decoded == seeds
    pq = pytest.importorskip("pyarrow.parquet")
    assert (
        pq.read_table(io.BytesIO(table_bytes(result.table, "parquet"))).column("seed").to_pylist()
        == seeds
    )
    with pytest.raises(ProfileError, match=re.escape(
        "grid.seed[0]: -1: expected an integer from 0 to 18,446,744,073,709,551,615"
    )):  # fmt: skip
        plan(write(tmp_path, "grid:\n  seed: [-1]\n", "negative.yaml"))


def test_kept_run_names_are_known_without_listing_them() -> None:
    from rtcli.api.kept_runs import KeptNames

    names = KeptNames((1, 3, 1))
    assert [names.name(0, 1), names.name(1, 2)] == ["run-0000.mcap", "run-0001-2.mcap"]
    for name, index in (("run-0000.mcap", 0), ("run-0001-3.mcap", 1), ("run-0002.mcap", 2)):
        assert names.index_of(name) == index, name
    others = ("run-0001.mcap", "run-0001-4.mcap", "run-0000-1.mcap", "run-003.mcap",
              "run-0003.mcap", "run-0001-03.mcap", ".run-0000.mcap.x1.tmp", "a.mcap")  # fmt: skip
    for name in others:
        assert names.index_of(name) is None, name
    assert KeptNames((1,) * 12_345).name(12_344, 1) == "run-12344.mcap"


def test_workers_are_capped_by_the_runs_and_the_cores() -> None:
    cores = executors.available_cores()
    assert executors.worker_count(None, 1_000) == (cores, None)
    assert executors.worker_count(None, 1) == (1, None)  # asked for nothing: no note
    count, note = executors.worker_count(10_000, 40)
    assert count == min(40, 2 * cores) and note is not None
    assert note.startswith(f"--workers 10,000 capped at {count}: ")
    assert "MAX_WORKERS_PER_CORE" in note
    count, note = executors.worker_count(12, 4)
    assert count == min(4, 2 * cores) and note is not None and "the sweep has 4 runs" in note
    assert executors.worker_count(2, 4) == (2, None)  # within both


@pytest.mark.parametrize(
    ("address", "problem"),
    [
        ("tcp://host:abc", "port 'abc' is not a number"),
        ("tcp://host", "no port 1-65535 after the host"),
        ("tcp://host:0", "no port 1-65535 after the host"),
        ("tcp://host:99999", "Port out of range 0-65535"),
        ("tcp://:8786", "expected local or tcp://HOST:PORT"),
        ("http://host:8786", "expected local or tcp://HOST:PORT"),
        ("tcp://[::1:8786", "Invalid IPv6 URL"),
        ("tcp://host:8786/path", "no port 1-65535 after the host"),
    ],
)
def test_a_scheduler_address_that_does_not_parse_is_refused(address: str, problem: str) -> None:
    with pytest.raises(InvalidInputError, match=re.escape(problem)):
        executors.executor_for(None, address, 10)


def test_an_existing_cluster_is_checked_then_used(in_process, small: Path) -> None:
    distributed = pytest.importorskip("distributed")
    import logging

    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, dashboard_address=None, silence_logs=logging.ERROR
    ) as cluster:
        from rtcli.api.dask_cluster import probe

        probe(cluster.scheduler_address)  # a Dask scheduler greets as one
        on_it = sweep(small, scheduler=cluster.scheduler_address)
    assert on_it.to_bytes() == in_process.to_bytes()


def test_outputs_are_checked_against_the_kept_runs_before_any_run(
    small: Path, tmp_path: Path
) -> None:
    from rtcli.api.sweeps import prepare

    keep = tmp_path / "kept"
    keep.mkdir()
    with pytest.raises(InvalidInputError, match="is also a run file that --keep-runs"):
        prepare(small, keep_runs=keep, force=True, outputs={"-o": keep / "run-0007.mcap"})
    prepare(small, keep_runs=keep, outputs={"-o": keep / "run-0008.mcap"})  # not one of them
    (keep / "run-0003.mcap").mkdir()
    with pytest.raises(InvalidInputError, match=r"run-0003\.mcap: is a folder, not a file"):
        prepare(small, keep_runs=keep, force=True)


def test_a_write_that_fails_takes_the_kept_runs_back(small: Path, tmp_path: Path) -> None:
    from rtcli.api.sweeps import execute, prepare

    keep = tmp_path / "kept"
    keep.mkdir()
    (keep / "notes.txt").write_text("mine")
    prepared = prepare(small, workers=1, keep_runs=keep)

    def failing(result: object) -> None:
        assert len(list(keep.glob("run-*.mcap"))) == 8  # in place when the output is written
        raise InvalidInputError("out.mcap: cannot write: No space left on device")

    with pytest.raises(InvalidInputError, match="No space left"):
        execute(prepared, write=failing)
    assert [p.name for p in keep.iterdir()] == ["notes.txt"]


def test_a_staging_folder_whose_sweep_is_gone_is_removed_by_the_next(
    small: Path, tmp_path: Path
) -> None:
    from rtcli.api.kept_runs import LOCK_NAME

    keep = tmp_path / "kept"
    stale, live, old = (
        keep / ".rtcli-sweep-stale",
        keep / ".rtcli-sweep-live",
        keep / ".rtcli-sweep-old",
    )
    for folder in (stale, live, old):
        folder.mkdir(parents=True)
        (folder / "run-0000.mcap").write_bytes(b"half")
    (stale / LOCK_NAME).touch()  # its lock free: its sweep is gone
    import fcntl

    with open(live / LOCK_NAME, "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX)  # a sweep still running
        os.utime(old, (0, 0))  # an older rtcli's, without a lock, a day old
        sweep(small, workers=1, keep_runs=keep)
    assert sorted(p.name for p in keep.iterdir() if p.name.startswith(".")) == [live.name]


def test_the_size_of_a_sweep_is_known_before_it_runs(small: Path) -> None:
    from rtcli.api.sweeps import SECONDS_PER_SAMPLE, prepare

    prepared = prepare(small, workers=2)
    assert prepared.samples == 8 * 1001  # eight replays of the 7 s path
    assert prepared.estimated_seconds() == pytest.approx(8 * 1001 * SECONDS_PER_SAMPLE)
    assert prepared.estimated_seconds(compiled=False) == pytest.approx(
        100 * prepared.estimated_seconds()
    )


def test_a_run_whose_error_drifts_over_its_generations_is_a_row_of_its_own(
    tmp_path: Path,
) -> None:
    """Issue 20, rule 6: the adaptation 8× its speed at 50 kg on the Fig. 6 path: the
    turntable's RMS falls to 6.2e-5 rad by the third replay, then climbs to 27× that by the
    fifth (measured; the sixth diverges): the row says "drifted", and why, not "ok"."""
    text = ("grid:\n  path: [skew-sine.yaml]\n  load: [50]\n  adaptive: [true]\n"
            "  adaptation_scale: [8.0]\n  generations: [4, 5]\n")  # fmt: skip
    rows = sweep(write(tmp_path, text), workers=1).rows
    assert [r["outcome"] for r in rows] == ["ok", "drifted"]
    assert rows[1]["reason"].startswith("replay 5: the turntable's RMS ")
    assert rows[1]["reason"].endswith(": the adaptation drifts")
