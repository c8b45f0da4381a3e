"""Sweeps as a user meets them: the shipped sweep files validate, the quick one runs; the
index maps every case folder to its overrides; ``--columns`` chooses the table's columns
(nested summary keys dotted); ``metrics.png`` plots each metric against the swept value."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from figure_checks import check_figure

ROOT = Path(__file__).resolve().parents[1]
SWEEPS = sorted((ROOT / "scenarios" / "sweeps").glob("*.yaml"))


@pytest.mark.parametrize("path", SWEEPS, ids=[p.stem for p in SWEEPS])
def test_shipped_sweep_files_validate(path):
    from orchestrator.studies.sweep import load_sweep

    spec, cases = load_sweep(path)
    assert spec.get("description") and len(cases) >= 2
    assert len({c.key for c in cases}) == len(cases)  # no two cases compute the same run


def test_quick_sweep_index_columns_and_metric_plot(run_cli, tmp_path):
    sweep = ROOT / "scenarios" / "sweeps" / "onshore_quick.yaml"
    out = tmp_path / "quick"
    band = "spectra.band_variance.tether_force_spectrum.tether_force_N.trajectory"
    columns = f"tether_force_mean_kN,{band}"
    code, _, err = run_cli(
        "sweep", sweep, "--out", out, "--workers", "1", "--no-progress", "--columns", columns
    )
    assert code == 0, err
    rows = list(csv.DictReader(open(out / "table.csv")))
    assert list(rows[0]) == [
        "case",
        "kite.tether_length_m",
        "planner.name",
        "tether_force_mean_kN",
        band,
    ]
    index = json.loads((out / "index.json").read_text())
    folders = {p.name for p in (out / "cases").iterdir()}
    assert set(index) == folders == {r["case"] for r in rows}
    for key, entry in index.items():
        summary = json.loads((out / "cases" / key / "summary.json").read_text())
        assert summary["overrides"] == entry["overrides"]
        assert (
            summary["scenario"]["kite"]["tether_length_m"]
            == entry["overrides"]["kite.tether_length_m"]
        )
    labels = {r["label"] for r in csv.DictReader(open(out / "index.csv"))}
    assert "kite.tether_length_m=800, planner.name=frequency_targeting" in labels
    # a longer tether flies slower figure-eights with a lower mean force (baseline cases)
    base = sorted(
        (float(r["kite.tether_length_m"]), float(r["tether_force_mean_kN"]))
        for r in rows
        if not r["planner.name"]
    )
    assert [f for _, f in base] == sorted((f for _, f in base), reverse=True)
    assert (out / "metrics.png").is_file()
    # the metric figure: one panel per column, laid out cleanly
    from orchestrator.analysis.compare import unit_of_key
    from orchestrator.analysis.plots import plot_sweep

    parsed = [
        {k: (float(v) if k != "planner.name" and k != "case" else v) for k, v in r.items()}
        for r in rows
    ]
    fig = plot_sweep(
        tmp_path / "m.png",
        parsed,
        ["kite.tether_length_m", "planner.name"],
        ["tether_force_mean_kN", band],
        {m: unit_of_key(m) for m in ("tether_force_mean_kN", band)},
    )
    check_figure(fig)
    assert [ax.get_ylabel() for ax in fig.axes if ax.get_visible()] == [
        "tether_force_mean_kN [kN]",
        "trajectory [N^2]",
    ]
    # an unknown column: a clear error naming it, after the default table is written
    code, _, err = run_cli("sweep", sweep, "--out", out, "--no-progress", "--columns", "nope")
    assert code == 2 and "--columns: nope: in no case's summary" in err
    assert "f_traj_hz" in next(csv.reader(open(out / "table.csv")))
