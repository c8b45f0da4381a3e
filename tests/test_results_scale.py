"""Results at scale: streamed blocks, the time-series writer, the digest, load_run.

The recorder hands its records to a sink in fixed-size blocks and the writer appends them
to the file; what is written and what the metrics see must not depend on the block size
(the same numbers as the whole run held in memory), a killed run leaves a readable file
up to its last block, and :func:`load_run` reads every kind of run.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from orchestrator.analysis.results import (
    TimeSeriesWriter,
    load_run,
    read_timeseries,
    timeseries_file,
)
from orchestrator.analysis.stream import ColumnStatistics, Envelope, envelope
from orchestrator.scenario.model import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"


# ------------------------------------------------------------------ the recorder's blocks
@pytest.mark.parametrize("compiled", [True, False])
def test_streamed_recorder_records_what_the_whole_run_recorder_does(compiled):
    """Blocks of 7 rows handed to a sink, in the compiled loop and in Python, hold the
    records of the recorder that keeps the whole run, bit for bit."""
    from orchestrator.runs.coupled import build_execution

    scenario = load_scenario(
        SCENARIOS / "wave_a_L900.yaml",
        ["simulation.duration_s=40", "coupling.backend=inprocess", "output.block_rows=7"],
    )
    n_steps = round(40 / 0.05)
    whole, _, _, _ = build_execution(scenario, 40.0, compiled=compiled)
    rec_whole = whole.observers[0]
    whole.run(n_steps)
    whole.terminate()
    blocks: list[np.ndarray] = []
    streamed, rec, _, _ = build_execution(
        scenario, 40.0, compiled=compiled, sink=lambda b: blocks.append(b.copy())
    )
    streamed.run(n_steps, progress=lambda n: None, progress_every=13)
    streamed.terminate()
    assert streamed.backend == ("compiled" if compiled else "python")
    assert all(len(b) <= 7 for b in blocks) and len(blocks) > 50
    assert rec.flushed == sum(map(len, blocks)) == n_steps // rec.every + 1
    assert np.array_equal(np.vstack(blocks), rec_whole.data())
    assert len(rec.data()) == 0  # everything went to the sink


# ------------------------------------------------------------------ the writer
def _table(n: int, n_cols: int = 4) -> np.ndarray:
    rng = np.random.default_rng(3)
    data = rng.normal(size=(n, n_cols)) * 10.0 ** rng.integers(-6, 6, size=n_cols)
    data[:, 0] = np.arange(n) * 0.1
    return data


def test_writer_appends_blocks_whatever_the_chunks(tmp_path):
    data = _table(103)
    cols = ["t_s", "a_m", "b_N", "c"]
    chunks = np.split(data, [1, 2, 30, 31, 77])  # uneven pieces, one empty at the end
    for fmt in ("parquet", "csv"):
        out = tmp_path / fmt
        out.mkdir()
        writer = TimeSeriesWriter(out, cols, {"t_s": "time"}, fmt=fmt, block_rows=10)
        for c in chunks:
            writer.append(c)
        path = writer.close()
        assert path == timeseries_file(out)
        back = read_timeseries(path)
        assert list(back) == cols
        if fmt == "parquet":
            parts = sorted(p.name for p in path.iterdir())
            assert parts == [f"part-{i:06d}.parquet" for i in range(11)]  # no temporary
            assert np.array_equal(np.column_stack(list(back.values())), data)
        else:
            # the streamed CSV is the file np.savetxt writes of the whole table
            whole = tmp_path / "whole.csv"
            np.savetxt(whole, data, delimiter=",", header=",".join(cols), comments="", fmt="%.8g")
            assert path.read_bytes() == whole.read_bytes()


def test_parquet_writer_thread_copies_the_block_and_raises_a_write_error(tmp_path, monkeypatch):
    """Row groups are written by a background thread: the caller may reuse its array at
    once (each row group is copied before it is handed on), and an error of the writing
    is raised by a later append or by close; the parts written before it stay readable."""
    data = _table(60)
    cols = ["t_s", "a_m", "b_N", "c"]
    out = tmp_path / "reuse"
    out.mkdir()
    writer = TimeSeriesWriter(out, cols, {}, block_rows=10)
    buffer = np.empty((10, 4))
    for i in range(6):  # the same array for every block, overwritten at once
        buffer[:] = data[10 * i : 10 * i + 10]
        writer.append(buffer)
    back = read_timeseries(writer.close())
    assert np.array_equal(np.column_stack(list(back.values())), data)

    calls = []
    write_group = TimeSeriesWriter._write_group

    def failing(self, index, cols_, end):
        calls.append(index)
        if index == 2:
            raise OSError(28, "No space left on device")
        return write_group(self, index, cols_, end)

    monkeypatch.setattr(TimeSeriesWriter, "_write_group", failing)
    out = tmp_path / "full"
    out.mkdir()
    writer = TimeSeriesWriter(out, cols, {}, block_rows=10)
    with pytest.raises(OSError, match="No space left"):
        for i in range(6):
            writer.append(data[10 * i : 10 * i + 10])
        writer.close()
    assert 3 not in calls  # nothing handed on after the failed row group
    writer.close(failed=True)  # (as a failed run closes it: nothing more is written)
    parts = sorted(p.name for p in (out / "timeseries.parquet").glob("part-*.parquet"))
    assert parts == ["part-000000.parquet", "part-000001.parquet"]
    back = read_timeseries(out / "timeseries.parquet")
    assert np.array_equal(back["t_s"], data[:20, 0])


def test_writer_none_keeps_a_failed_run_as_npz_and_writes_nothing_otherwise(tmp_path):
    cols = ["t_s", "x_m"]
    (tmp_path / "ok").mkdir()
    ok = TimeSeriesWriter(tmp_path / "ok", cols, {}, fmt="none")
    ok.append(_table(5, 2))
    assert ok.close() is None and timeseries_file(tmp_path / "ok") is None
    (tmp_path / "bad").mkdir()
    bad = TimeSeriesWriter(tmp_path / "bad", cols, {}, fmt="none")
    bad.append(_table(5, 2))
    path = bad.close(failed=True)
    np.testing.assert_allclose(read_timeseries(path)["t_s"], np.arange(5) * 0.1, rtol=1e-6)
    with pytest.raises(ValueError, match="format"):
        TimeSeriesWriter(tmp_path, cols, {}, fmt="hdf5")


def test_killed_run_leaves_a_readable_file_up_to_its_last_block(tmp_path):
    """SIGKILL during a long onshore run: the complete blocks are read back."""
    out = tmp_path / "killed"
    block = 2000
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    code = "import sys; from orchestrator.cli.main import main; sys.exit(main(sys.argv[1:]))"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-c",
            code,
            "run",
            str(SCENARIOS / "onshore_L900.yaml"),
            "--out",
            str(out),
            "--no-progress",
            "--set",
            "simulation.duration_s=2000000",
            "--set",
            f"output.block_rows={block}",
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 120
        while not (out / "timeseries.parquet" / "part-000002.parquet").exists():
            assert proc.poll() is None, "the run ended before it was killed"
            assert time.monotonic() < deadline, "no block written in 120 s"
            time.sleep(0.05)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    run = load_run(out)
    assert run.summary is None  # killed: no summary
    n = len(run.data)
    assert n >= 3 * block and n % block == 0
    t = run.data["t_s"].to_numpy()
    np.testing.assert_allclose(np.diff(t), 0.1, rtol=1e-9)
    assert t[0] == pytest.approx(0.1)  # (an onshore run records after each interval)
    assert np.all(np.isfinite(run.data.to_numpy()))
    assert run.units["tether_force_N"] == "N"


# ------------------------------------------------------------------ analysis of blocks
def test_digest_metrics_equal_the_metrics_of_the_whole_record():
    """The metrics from the digest of blocks (head, last sample, tail sign changes) are
    those of the whole record held in memory, value for value."""
    from kite_unit.unit import OUTPUT_COLUMNS
    from orchestrator.runs.onshore import (
        digest_metrics,
        kite_digest,
        kite_metrics,
        simulate_onshore,
    )

    scenario = load_scenario(
        SCENARIOS / "onshore_L900.yaml",
        ["simulation.figure_eights=3", "simulation.transient_s=150", "simulation.duration_s=900"],
    )
    data, _ = simulate_onshore(scenario)
    whole = kite_metrics(data, scenario)
    for rows in (997, 64):
        digest = kite_digest(OUTPUT_COLUMNS, scenario, 900.0)
        for i in range(0, len(data), rows):
            digest.add(data[i : i + rows])
        assert len(digest.head) < len(data)  # the tail was not kept
        assert digest_metrics(digest, scenario, len(OUTPUT_COLUMNS)) == whole


def test_digest_head_of_small_blocks_equals_that_of_the_blocks_it_names(tmp_path):
    """Blocks of a row group with ``head_block_rows``: the head ends where it ends with
    blocks of that size (the same samples, the same metrics); read back from the Parquet
    file by ``head_reader``, it is the same array and is not held during the run."""
    from kite_unit.unit import OUTPUT_COLUMNS, OUTPUT_DOCS
    from orchestrator.analysis.results import read_rows, stream_block_rows
    from orchestrator.runs.onshore import digest_metrics, kite_digest, simulate_onshore

    scenario = load_scenario(
        SCENARIOS / "onshore_L900.yaml",
        ["simulation.figure_eights=3", "simulation.transient_s=150", "simulation.duration_s=900"],
    )
    data, _ = simulate_onshore(scenario)
    big, small = 2048, 512
    assert stream_block_rows(65536) == 8192 and stream_block_rows(big) == big
    assert stream_block_rows(2000) == 2000  # no row-group divisor: the block itself
    ref = kite_digest(OUTPUT_COLUMNS, scenario, 900.0)
    for i in range(0, len(data), big):
        ref.add(data[i : i + big])
    writer = TimeSeriesWriter(tmp_path, OUTPUT_COLUMNS, OUTPUT_DOCS, block_rows=big)
    held = kite_digest(OUTPUT_COLUMNS, scenario, 900.0, head_block_rows=big)
    read = kite_digest(
        OUTPUT_COLUMNS,
        scenario,
        900.0,
        head_block_rows=big,
        head_reader=lambda rows: read_rows(writer.path, rows),
    )
    for i in range(0, len(data), small):
        for sink in (writer.append, held.add, read.add):
            sink(data[i : i + small])
    assert not read._head  # nothing of the head held during the run
    writer.close()
    assert big < len(ref.head) < len(data)  # the head ends in a later block than the first
    for digest in (held, read):
        assert np.array_equal(digest.head, ref.head)
        assert digest_metrics(digest, scenario, len(OUTPUT_COLUMNS)) == digest_metrics(
            ref, scenario, len(OUTPUT_COLUMNS)
        )
    assert np.array_equal(read_rows(writer.path, len(data) + 5), data)


def test_envelope_brackets_the_signal_per_bin_and_streams():
    t = np.arange(200_000) * 0.01
    rng = np.random.default_rng(0)
    x = np.sin(0.3 * t) + 0.1 * rng.normal(size=t.size)
    te, xe = envelope(t, x, bins=500)
    assert len(te) == 2 * 500
    assert xe.min() == x.min() and xe.max() == x.max()
    # every bin's minimum and maximum are those of its samples
    edges = np.linspace(t[0], t[-1], 501)
    i = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, 499)
    for b in (0, 137, 499):
        assert xe[2 * b] == x[i == b].min() and xe[2 * b + 1] == x[i == b].max()
    # streamed in blocks, with a span that has to double twice: the same extremes
    env = Envelope(0.0, t[-1] / 4, 1, bins=500)
    for k in range(0, t.size, 7777):
        env.add(t[k : k + 7777], x[k : k + 7777, None])
    ts, xs = env.series()
    assert xs.min() == x.min() and xs.max() == x.max()
    assert ts[-1] <= t[-1] and len(ts) >= 2 * 250
    # a short signal is drawn as it is
    assert np.array_equal(envelope(t[:100], x[:100])[1], x[:100])


def test_column_statistics_merge_blocks_like_numpy():
    rng = np.random.default_rng(5)
    x = rng.normal(size=(10_000, 4)) * [1.0, 10.0, 0.01, 1e3] + [5.0, -3.0, 100.0, 0.0]
    acc = ColumnStatistics()
    for k in range(0, len(x), 999):
        acc.add(x[k : k + 999])
    np.testing.assert_allclose(acc.mean, x.mean(axis=0), rtol=1e-13)
    np.testing.assert_allclose(acc.std, x.std(axis=0), rtol=1e-11)
    assert np.array_equal(acc.min, x.min(axis=0)) and np.array_equal(acc.max, x.max(axis=0))
    one = ColumnStatistics()
    one.add(x)  # a single block: numpy's own numbers
    assert np.array_equal(one.std, np.array([c.std() for c in x.T]))


# ------------------------------------------------------------------ load_run
SHORT = {
    "onshore": (
        SCENARIOS / "onshore_L900.yaml",
        ["simulation.figure_eights=3", "simulation.transient_s=150"],
    ),
    "platform": (
        SCENARIOS / "platform_wave_a.yaml",
        ["simulation.duration_s=60", "simulation.transient_s=10"],
    ),
    "coupled": (
        SCENARIOS / "wave_a_L900.yaml",
        [
            "coupling.backend=inprocess",
            "simulation.duration_s=500",
            "simulation.transient_s=200",
            "simulation.figure_eights=4",
        ],
    ),
    "system": (SCENARIOS / "examples" / "system_wave_a.yaml", ["simulation.duration_s=60"]),
}


@pytest.mark.parametrize("kind", list(SHORT))
@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_load_run_reads_every_kind_of_run(tmp_path, run_cli, kind, fmt):
    scenario, overrides = SHORT[kind]
    out = tmp_path / kind
    settings = [f"output.timeseries={fmt}", "output.block_rows=250"]
    if kind != "system":
        settings.append("output.plots=false")
    sets = [a for o in [*overrides, *settings] for a in ("--set", o)]
    code, _, err = run_cli("run", scenario, "--out", out, "--no-progress", *sets)
    assert code == 0, err
    run = load_run(out)
    columns = json.loads((out / "columns.json").read_text())
    assert list(run.data.columns) == list(columns)
    assert run.units == {c: m["unit"] for c, m in columns.items()}
    assert run.data.attrs["units"] == run.units
    assert run.summary["status"] == "ok" and run.summary["kind"] == kind
    t = run.data["t_s"].to_numpy()
    assert len(t) > 2 * 250 and np.all(np.diff(t) > 0)
    assert run.summary["sim_time_s"] == pytest.approx(t[-1])
    # only some columns
    second = next(c for c in columns if c != "t_s")
    part = load_run(out, columns=[second])
    assert list(part.data.columns) == ["t_s", second]
    assert np.array_equal(part.data[second].to_numpy(), run.data[second].to_numpy())
    ds = run.to_xarray()
    assert ds[second].attrs["units"] == columns[second]["unit"]
    assert ds.sizes["t_s"] == len(t)


def test_load_run_names_a_directory_without_a_time_series(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"no timeseries\.parquet"):
        load_run(tmp_path)


# ---------------------------------------------------------------- wave record length
def test_wave_record_is_fixed_whatever_the_run_and_set_by_the_user():
    """The record is the default length or the one the user sets, never the run's: the
    same record (sample for sample) for every duration, and a record the user sets to the
    default length is the default record itself."""
    from platform_helpers import default_db

    from platform_unit.parameters import WaveParameters
    from platform_unit.waves import DEFAULT_RECORD_S, realise, record_length

    waves = WaveParameters(**_wave_a())
    assert record_length(waves) == DEFAULT_RECORD_S
    assert record_length(WaveParameters(record_length_s=600.0)) == 600.0
    db = default_db()
    default = realise(waves, db, dt=0.05)
    assert default.duration_s == pytest.approx(DEFAULT_RECORD_S)
    own = realise(WaveParameters(**_wave_a(), record_length_s=DEFAULT_RECORD_S), db, dt=0.05)
    assert np.array_equal(default.elevation, own.elevation)
    assert np.array_equal(default.excitation, own.excitation)
    short = realise(WaveParameters(**_wave_a(), record_length_s=600.0), db, dt=0.05)
    assert short.duration_s == pytest.approx(600.0)


def test_platform_runs_of_several_durations_see_one_sea(tmp_path, run_cli):
    """A study over durations (as a convergence study would run it): platform runs of
    the same scenario and seed at 200, 450 and 900 s. Each run's time series is the start
    of the longest one, bit for bit (the record is fixed by the seed and the sea state,
    the unit is causal and deterministic: no tolerance, which would hide a sea that
    changed with the duration), and so each run's measured Hs is the one of the longest
    run's series cut at its duration: the study compares one sea, cut shorter or longer."""
    durations = (200.0, 450.0, 900.0)
    runs = {}
    for d in durations:
        out = tmp_path / f"d{d:g}"
        code, _, err = run_cli(
            "run", SCENARIOS / "platform_wave_a.yaml", "--out", out, "--no-progress",
            "--set", f"simulation.duration_s={d}", "--set", "simulation.transient_s=50",
            "--set", "output.plots=false",
        )  # fmt: skip
        assert code == 0, err
        runs[d] = load_run(out)
    longest = runs[durations[-1]]
    t_all = longest.data["t_s"].to_numpy()
    for d in durations:
        run = runs[d]
        n = len(run.data)
        assert run.summary["wave_record_length_s"] == pytest.approx(7200.0)
        assert run.data["t_s"].iloc[-1] == pytest.approx(d)
        for col in ("wave_elevation_m", "heave_m", "pitch_rad", "surge_m"):
            assert np.array_equal(run.data[col].to_numpy(), longest.data[col].to_numpy()[:n]), (
                d,
                col,
            )
        eta = longest.data["wave_elevation_m"].to_numpy()[t_all <= d + 1e-9]
        assert run.summary["wave_hs_measured_m"] == pytest.approx(4 * eta.std(), rel=1e-12)


def _wave_a() -> dict:
    return dict(significant_height_m=0.5, peak_period_s=3.7, gamma=3.1)


def test_size_check_counts_the_default_record_and_a_raised_one():
    """The size estimate of validation holds the default record for any run and the
    record the user asks for (``waves.record_length_s``), named by its YAML path."""
    from orchestrator.runs.checks import size_problems, wave_samples
    from platform_unit.waves import DEFAULT_RECORD_S

    sc = load_scenario(SCENARIOS / "platform_wave_a.yaml")
    dt = sc.platform.internal_step_s
    assert wave_samples(sc) == round(DEFAULT_RECORD_S / dt)
    raised = load_scenario(SCENARIOS / "platform_wave_a.yaml", ["waves.record_length_s=1.0e+9"])
    assert wave_samples(raised) == round(1.0e9 / dt)
    problems = size_problems(
        raised, duration_s=100.0, duration_key="simulation.duration_s", columns=20, waves=True
    )
    assert [p.path for p in problems] == ["waves.record_length_s"]


def test_coupled_run_longer_than_its_record_repeats_the_sea_and_says_so(
    tmp_path, run_cli, monkeypatch, caplog
):
    """A run longer than the (here lowered) default record: the recorded wave elevation repeats
    with the record's period, the summary gives the record length and a warning."""
    import platform_unit.waves as waves

    monkeypatch.setattr(waves, "DEFAULT_RECORD_S", 200.0)
    out = tmp_path / "run"
    sets = [
        "coupling.backend=inprocess",
        "simulation.duration_s=500",
        "simulation.transient_s=200",
        "simulation.figure_eights=4",
        "output.plots=false",
    ]
    code, out_text, err = run_cli(
        "run", SCENARIOS / "wave_a_L900.yaml", "--out", out, "--no-progress",
        *(a for o in sets for a in ("--set", o)),
    )  # fmt: skip
    assert code == 0, err
    run = load_run(out, columns=["wave_elevation_m"])
    assert run.summary["wave_record_length_s"] == 200.0
    warning = [w for w in run.summary["validity_warnings"] if "wave record" in w]
    assert len(warning) == 1 and "repeats every 200 s" in warning[0]
    # a logged warning (shown once on the console: tests/test_cli_ux.py), only counted by
    # the summary table
    logged = [r for r in caplog.records if "repeats every 200 s" in r.getMessage()]
    assert logged and all(r.levelname == "WARNING" for r in logged)
    assert "repeats every 200 s" not in out_text
    t = run.data["t_s"].to_numpy()
    eta = run.data["wave_elevation_m"].to_numpy()
    shift = round(200.0 / (t[1] - t[0]))
    assert np.std(eta) > 0.05
    np.testing.assert_allclose(eta[shift:], eta[:-shift], rtol=0, atol=1e-12)
    # a run within its record has no such warning
    code, _, err = run_cli(
        "run", SCENARIOS / "wave_a_L900.yaml", "--out", tmp_path / "within", "--no-progress",
        *(a for o in sets for a in ("--set", o)), "--set", "waves.record_length_s=500",
    )  # fmt: skip
    assert code == 0, err
    summary = load_run(tmp_path / "within", columns=["t_s"]).summary
    assert summary["wave_record_length_s"] == 500.0
    assert not any("wave record" in w for w in summary["validity_warnings"])


def test_a_coupled_run_with_its_files_and_figures_never_imports_pandas(tmp_path):
    """pandas is for the user's notebook (load_run), not the run: writing the Parquet time
    series and spectra, the metrics and the figures of a coupled run leave it unimported
    (it would add about 30 MB of resident memory to every long run)."""
    out = tmp_path / "run"
    _, overrides = SHORT["coupled"]
    script = (
        "import sys\n"
        "from orchestrator.cli.main import main\n"
        "code = main(sys.argv[1:])\n"
        "print('PANDAS' if 'pandas' in sys.modules else 'NO-PANDAS')\n"
        "sys.exit(code)\n"
    )
    sets = [a for o in overrides for a in ("--set", o)]
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            script,
            "run",
            str(SHORT["coupled"][0]),
            "--out",
            str(out),
            "--no-progress",
            *sets,
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={**os.environ, "MPLBACKEND": "Agg"},
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    assert (out / "tether_force_spectrum.parquet").exists() and (out / "kite_path.png").exists()
    assert proc.stdout.strip().splitlines()[-1] == "NO-PANDAS"
