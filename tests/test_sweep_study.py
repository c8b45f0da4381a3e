"""Sweeps (cache, resume, failures, tables, Dask) and the quick study's stated findings."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def write_sweep(tmp_path: Path, text: str) -> Path:
    (tmp_path / "base.yaml").write_text(
        "kind: onshore\nsimulation: {figure_eights: 4, transient_s: 200}\n"
    )
    p = tmp_path / "sweep.yaml"
    p.write_text(text)
    return p


SWEEP = """
base: base.yaml
grid:
  kite.tether_length_m: [600, 900]
cases:
  - {kite.tether_length_m: 1300, controller.steering_limit_m: 0.2}
"""


def test_sweep_runs_caches_resumes_and_records_failures(run_cli, tmp_path):
    sweep = write_sweep(tmp_path, SWEEP)
    out = tmp_path / "out"
    code, stdout, _ = run_cli("sweep", sweep, "--out", out, "--workers", "2", "--no-progress")
    assert code == 3  # one case fails (the kite crashes), the others complete
    assert "2 of 3 cases ok" in stdout
    rows = list(csv.DictReader(open(out / "table.csv")))
    assert [r["status"] for r in rows] == ["ok", "ok", "failed"]
    assert "crash" in rows[2]["error"]
    assert float(rows[0]["f_traj_hz"]) > float(rows[1]["f_traj_hz"])  # shorter is faster
    assert (out / "table.md").read_text().count("\n") == 5
    # resume: the two good cases come from the cache (unchanged files), the failed reruns
    dirs = {r["case"]: out / "cases" / r["case"] / "summary.json" for r in rows}
    stamps = {k: p.stat().st_mtime_ns for k, p in dirs.items()}
    code, stdout, _ = run_cli("sweep", sweep, "--out", out, "--no-progress")
    assert code == 3
    after = {k: p.stat().st_mtime_ns for k, p in dirs.items()}
    assert [after[r["case"]] == stamps[r["case"]] for r in rows] == [True, True, False]


def test_sweep_cache_key_is_the_resolved_scenario():
    from orchestrator.scenario.model import scenario_from_data
    from orchestrator.studies.sweep import case_key

    a = scenario_from_data({"kite": {"tether_length_m": 900.0}})
    b = scenario_from_data({})  # 900 m is the default: same resolved scenario
    c = scenario_from_data({"kite": {"tether_length_m": 901.0}})
    assert case_key(a) == case_key(b) != case_key(c)


def test_an_ignored_key_does_not_change_the_case(run_cli, tmp_path):
    """Two onshore cases that differ only in the (ignored) wave height are one run: one
    key, one case folder, the same numbers under both rows; each case's provenance lists
    the overrides that made it."""
    from orchestrator.scenario.model import scenario_from_data
    from orchestrator.studies.sweep import case_key

    a = scenario_from_data({"waves": {"significant_height_m": 1.0}})
    b = scenario_from_data({"waves": {"significant_height_m": 2.0}})
    c = scenario_from_data({"kind": "platform", "waves": {"significant_height_m": 2.0}})
    d = scenario_from_data({"kind": "platform", "waves": {"significant_height_m": 1.0}})
    assert case_key(a) == case_key(b)
    assert case_key(c) != case_key(d)  # a platform run uses the waves
    sweep = write_sweep(
        tmp_path,
        "base: base.yaml\ngrid:\n  waves.significant_height_m: [1.0, 2.0]\n"
        "  kite.tether_length_m: [600]\n",
    )
    out = tmp_path / "out"
    code, stdout, _ = run_cli("sweep", sweep, "--out", out, "--no-progress")
    assert code == 0, stdout
    rows = list(csv.DictReader(open(out / "table.csv")))
    assert len(rows) == 2 and rows[0]["case"] == rows[1]["case"]
    assert rows[0]["tether_force_mean_kN"] == rows[1]["tether_force_mean_kN"]
    assert len(list((out / "cases").iterdir())) == 1
    summary = json.loads(next((out / "cases").glob("*/summary.json")).read_text())
    assert "kite.tether_length_m=600" in summary["provenance"]["overrides"]


def test_sweep_errors_name_the_case_and_key(run_cli, tmp_path):
    sweep = write_sweep(tmp_path, "base: base.yaml\ngrid:\n  kite.tether_length_m: [600, -1]\n")
    code, _, err = run_cli("sweep", sweep, "--out", tmp_path / "o")
    assert code == 2
    assert "case 1 ({'kite.tether_length_m': -1}): kite.tether_length_m: got -1.0" in err
    sweep = write_sweep(tmp_path, "base: base.yaml\ngrids: {}\n")
    code, _, err = run_cli("sweep", sweep, "--out", tmp_path / "o")
    assert code == 2 and "grids: unknown key" in err
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "mine.txt").write_text("user data")
    sweep = write_sweep(tmp_path, SWEEP)
    code, _, err = run_cli("sweep", sweep, "--out", tmp_path / "other")
    assert code == 2 and "not an awe-cosim output directory" in err
    assert (tmp_path / "other" / "mine.txt").read_text() == "user data"


def test_sweep_on_a_dask_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    from orchestrator.studies.sweep import load_sweep, run_cases

    sweep = write_sweep(tmp_path, "base: base.yaml\ngrid:\n  kite.tether_length_m: [700, 800]\n")
    _, cases = load_sweep(sweep)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        summaries = run_cases(cases, tmp_path / "out", scheduler=cluster.scheduler_address)
    assert [s["status"] for s in summaries] == ["ok", "ok"]
    assert summaries[0]["tether_length_m"] == 700.0


def test_sigint_of_a_dask_sweep_stops_it(tmp_path):
    """SIGINT during a sweep on a Dask cluster (sent once the first case is done): the
    sweep returns promptly, the cases not started are reported interrupted ("not run")."""
    import os
    import signal
    import threading
    import time

    distributed = pytest.importorskip("distributed")
    from orchestrator.runs import interrupt
    from orchestrator.studies.sweep import load_sweep, run_cases

    sweep = write_sweep(
        tmp_path,
        "base: base.yaml\nset: {simulation.duration_s: 20000, output.plots: false}\n"
        "grid:\n  kite.tether_length_m: [700, 750, 800, 850, 900, 950]\n",
    )
    _, cases = load_sweep(sweep)
    out = tmp_path / "out"
    stop = threading.Event()

    def interrupt_after_the_first_case() -> None:
        while not stop.is_set() and not list(out.glob("cases/*/summary.json")):
            time.sleep(0.1)
        if not stop.is_set():
            os.kill(os.getpid(), signal.SIGINT)

    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        watcher = threading.Thread(target=interrupt_after_the_first_case, daemon=True)
        watcher.start()
        t0 = time.monotonic()
        try:
            summaries = run_cases(cases, out, scheduler=cluster.scheduler_address)
        finally:
            stop.set()
            watcher.join()
            interrupt._state["signum"] = None
        elapsed = time.monotonic() - t0
    statuses = [s["status"] for s in summaries]
    assert statuses.count("interrupted") >= len(cases) - 3, statuses
    assert "ok" in statuses
    assert elapsed < 120.0


@pytest.fixture(scope="module")
def quick_study(tmp_path_factory):
    from orchestrator.studies.reproduce import reproduce

    out = tmp_path_factory.mktemp("study")
    return out, reproduce(out, quick=True, workers=2)


def test_quick_study_writes_its_files(quick_study):
    out, r = quick_study
    assert not r["failed"]
    for f in (
        "tether_force_stats.csv",
        "eta_baseline.csv",
        "eta_frequency_targeting.csv",
        "resonances.json",
        "report.md",
        *r["figures"],
    ):
        assert (out / f).stat().st_size > 100, f
    assert len(r["figures"]) == 7
    header = open(out / "tether_force_stats.csv").readline().strip()
    assert header.split(",") == [
        "scenario",
        "tether_length_m",
        "tether_force_mean_kN",
        "tether_force_peaks_mean_kN",
        "tether_force_delta_kN",
        "tether_force_peaks_std_kN",
    ]
    header = open(out / "eta_baseline.csv").readline().strip()
    assert header == "tether_length_m,f_traj_hz,tether_force_y_peak_kN,sway_peak_m,eta_m_per_kN"
    res = json.loads((out / "resonances.json").read_text())
    assert res["sway_hz"] == pytest.approx(0.0185, rel=0.05)


def test_quick_study_findings(quick_study):
    _, r = quick_study
    stats = {(s["scenario"], s["tether_length_m"]): s for s in r["stats"]}
    for L in r["lengths"]:
        on = stats[("onshore", L)]["tether_force_mean_kN"]
        for wave in ("wave_a", "wave_b"):  # mean force practically unaffected by waves
            assert stats[(wave, L)]["tether_force_mean_kN"] == pytest.approx(on, rel=0.05)
        # peaks vary much more in wave B than in wave A
        assert (
            stats[("wave_b", L)]["tether_force_peaks_std_kN"]
            > 3 * stats[("wave_a", L)]["tether_force_peaks_std_kN"]
        )
    base = r["eta"]["wave_a_baseline"]
    eta = [row["eta_m_per_kN"] for row in base]
    assert eta[0] < eta[1] < eta[2]  # rising from 600 m towards the resonant length
    ft = {row["tether_length_m"]: row for row in r["eta"]["wave_a_frequency_targeting"]}
    for L, row in ft.items():
        if L >= 700:
            assert row["f_traj_hz"] == pytest.approx(0.0305, rel=0.05)
    b1100 = next(row for row in base if row["tether_length_m"] == 1100)
    assert ft[1100]["eta_m_per_kN"] < 0.6 * b1100["eta_m_per_kN"]
