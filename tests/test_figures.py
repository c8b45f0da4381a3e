"""Every figure kind, rendered from short real runs, checked programmatically.

The checks (:func:`check_figure`) are on the Agg renderer's extents, not on pixels: every
visible text lies inside the figure; annotation texts do not overlap one another nor a
legend; a legend covers no title; every axis limit is finite (positive on a log axis) and a
log PSD axis spans a bounded number of decades; every labelled axis carries its unit in
brackets, brackets balanced; every spectrum is over frequency in Hz. Then the behaviour
the figures must show: f_traj and the platform's resonances marked with their values, a
DOF without motion drawn as a note, the steady window shaded, re-plotting from the saved
results, the spectrum files with their units and Welch settings, the band variances.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from figure_checks import check_figure
from matplotlib.legend import Legend

from orchestrator.analysis import plots
from orchestrator.analysis.metrics import (
    FREQUENCY_COLUMN,
    band_variance,
    psd_column,
    read_spectrum_file,
    spectrum,
)
from orchestrator.analysis.provenance import provenance_text
from orchestrator.cli.main import main
from orchestrator.runs import figures

ROOT = Path(__file__).resolve().parents[1]
SCEN = ROOT / "scenarios"
SHORT = ["--set", "simulation.figure_eights=3", "--set", "simulation.transient_s=60"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    """Short onshore, platform and coupled runs (a few seconds each)."""
    root = tmp_path_factory.mktemp("figure_runs")
    out = {k: root / k for k in ("onshore", "platform", "coupled")}
    quiet = ["--no-progress"]
    assert (
        main(["run", str(SCEN / "onshore_L600.yaml"), "--out", str(out["onshore"]), *SHORT, *quiet])
        == 0
    )
    assert (
        main(
            [
                "run",
                str(SCEN / "platform_wave_a.yaml"),
                "--out",
                str(out["platform"]),
                "--set",
                "simulation.duration_s=300",
                "--set",
                "simulation.transient_s=50",
                *quiet,
            ]
        )
        == 0
    )
    assert (
        main(
            [
                "run",
                str(SCEN / "wave_a_L900.yaml"),
                "--out",
                str(out["coupled"]),
                *SHORT,
                "--set",
                "coupling.backend=inprocess",
                *quiet,
            ]
        )
        == 0
    )
    return out


def _legend_texts(fig) -> list[str]:
    return [t.get_text() for leg in fig.findobj(Legend) for t in leg.get_texts()]


def test_every_run_figure_passes_the_layout_checks(runs, tmp_path):
    for kind, run in runs.items():
        out = tmp_path / kind
        figs = figures.replot_figures(run, out)
        names = sorted(p.name for p in out.glob("*.png"))
        assert names == sorted(figures.FIGURES[kind])
        assert len(figs) == len(figures.FIGURES[kind])
        for fig in figs:
            check_figure(fig)


#: A run name as long as a run's name gets (scenario and overrides, under
#: provenance.MAX_NAME_CHARS) and a footer line of the same length.
LONG_NAME = "wave_a_L900+simulation.duration_s=86400+coupling.backend=inprocess"


@pytest.mark.parametrize("kind", ["onshore", "platform", "coupled"])
def test_figures_with_a_long_name_and_the_footer_pass_the_layout_checks(runs, tmp_path, kind):
    """The titles carry the run's name: a long one is broken into lines that stay in
    the figure; the foot lines (the provenance footer, a spectrum's Welch note) keep
    out of the axes and of one another."""
    run = tmp_path / "run"
    shutil.copytree(runs[kind], run)
    summary = json.loads((run / "summary.json").read_text())
    summary["name"] = LONG_NAME
    (run / "summary.json").write_text(json.dumps(summary))
    figs = figures.replot_figures(run, tmp_path / "out")
    footer = provenance_text(summary)
    assert LONG_NAME in footer
    for fig in figs:
        assert footer in [t.get_text() for t in fig.texts]  # the run's own footer
        check_figure(fig)


def test_wrap_title_breaks_after_spaces_and_plus_signs_into_even_lines():
    text = f"Tether force spectrum, {LONG_NAME}"
    for chars in (30, 45, 60, 80):
        lines = plots.wrap_title(text, chars).split("\n")
        assert all(len(line) <= chars for line in lines)
        assert "".join(lines).replace(" ", "") == text.replace(" ", "")
        # broken only after a space or a "+": every line but the last ends a piece
        for line in lines[:-1]:
            assert line.endswith("+") or text[text.index(line) + len(line)] == " ", line
        # as few lines as filling each line up to chars, none of them longer
        greedy = [""]
        for piece in re.split(r"(?<=[ +])", text):
            if greedy[-1] and len(greedy[-1] + piece.rstrip()) > chars:
                greedy.append("")
            greedy[-1] += piece
        assert len(lines) == len(greedy)
        assert max(map(len, lines)) <= max(len(g.rstrip()) for g in greedy)
    assert plots.wrap_title("short", 20) == "short"
    assert plots.wrap_title("x" * 50, 20).split("\n") == ["x" * 17, "x" * 17, "x" * 16]


def _figure_job(path: Path, fail: bool = False):
    """A job of draw_figures: a small figure written to ``path`` (``fail``: raises)."""

    def job():
        if fail:
            raise ValueError(f"cannot draw {path.name}")
        fig = plots.new_figure(figsize=(3, 2))
        ax = fig.subplots()
        ax.plot([0, 1], [0, 1])
        ax.set_xlabel("t [s]")
        ax.set_ylabel("x [m]")
        return plots.save_figure(fig, path)

    return job


def test_draw_figures_in_two_processes_writes_the_same_files(tmp_path, monkeypatch):
    names = [f"f{i}.png" for i in range(5)]
    for d in ("one", "two"):
        (tmp_path / d).mkdir()
    with monkeypatch.context() as m:
        m.setattr(figures, "_can_fork", lambda: False)
        kept = figures.draw_figures([_figure_job(tmp_path / "one" / n) for n in names])
    assert len(kept) == 5
    forks = []
    fork = os.fork
    monkeypatch.setattr(os, "fork", lambda: forks.append(os.getpid()) or fork())
    jobs = [_figure_job(tmp_path / "two" / n) for n in names]
    assert figures.draw_figures(jobs, keep=False) == []
    assert len(forks) == (1 if figures._can_fork() else 0)
    for n in names:  # the same pixels, whichever process drew them
        assert (tmp_path / "two" / n).read_bytes() == (tmp_path / "one" / n).read_bytes()


def test_draw_figures_redraws_what_the_copy_failed_to_draw(tmp_path, monkeypatch):
    monkeypatch.setattr(figures, "_can_fork", lambda: True)
    me = os.getpid()
    # the copy dies drawing the second figure: it is drawn here
    jobs = [_figure_job(tmp_path / "one.png"), _failing_in_copy(tmp_path / "two.png", me)]
    figures.draw_figures(jobs, keep=False)
    assert (tmp_path / "one.png").exists() and (tmp_path / "two.png").exists()
    # an error of a figure is raised here, as when drawn in one process
    jobs = [_figure_job(tmp_path / "three.png"), _figure_job(tmp_path / "four.png", fail=True)]
    with pytest.raises(ValueError, match=r"cannot draw four\.png"):
        figures.draw_figures(jobs, keep=False)
    assert (tmp_path / "three.png").exists()


def _failing_in_copy(path: Path, parent: int):
    """A job that dies (without raising) in any process but ``parent``."""
    job = _figure_job(path)

    def run():
        if os.getpid() != parent:
            os._exit(7)
        return job()

    return run


def test_spectra_mark_f_traj_and_the_resonances_with_their_values(runs, tmp_path):
    figs = dict(
        zip(
            figures.FIGURES["coupled"],
            figures.replot_figures(runs["coupled"], tmp_path),
            strict=True,
        )
    )
    summary = json.loads((runs["coupled"] / "summary.json").read_text())
    f_traj = summary["f_traj_hz"]
    for name in ("tether_force_spectrum.png", "platform_spectra.png"):
        labels = _legend_texts(figs[name])
        assert f"f_traj = {f_traj:.4g} Hz" in labels
        assert any(re.fullmatch(r"heave resonance = 0\.1\d* Hz", t) for t in labels), labels
        assert any("sway resonance" in t for t in labels), labels
        ax = figs[name].axes[0]
        lo, hi = ax.get_xlim()
        for f in summary["spectra"]["markers_hz"].values():
            assert lo < f < hi  # every marker inside the axes
    # the magnitude is drawn on top of its components
    ax = figs["tether_force_spectrum.png"].axes[0]
    top = max(ax.lines, key=lambda line: line.get_zorder())
    assert top.get_label() == "|F|"
    # readable legend names, not column names
    assert not any("_m" in t for t in _legend_texts(figs["platform_spectra.png"]))


def test_onshore_spectrum_range_is_bounded(runs, tmp_path):
    ((fig, _),) = [(f, 0) for f in figures.replot_figures(runs["onshore"], tmp_path)[2:]]
    lo, hi = fig.axes[0].get_ylim()
    assert math.log10(hi / lo) == pytest.approx(plots.PSD_DECADES + math.log10(3))
    assert not any("resonance" in t for t in _legend_texts(fig))  # no platform onshore


def test_motionless_dof_is_a_note_and_labels_keep_their_units(runs, tmp_path):
    motions, spectra_fig, wave = figures.replot_figures(runs["platform"], tmp_path)
    summary = json.loads((runs["platform"] / "summary.json").read_text())
    dofs = ("surge_m", "sway_m", "heave_m", "roll_rad", "pitch_rad", "yaw_rad")
    still = []
    for d in dofs:
        q, unit = d.rsplit("_", 1)
        if abs(summary[f"{q}_max_{unit}"] - summary[f"{q}_min_{unit}"]) < 1e-9:
            still.append(d)
    assert "sway_m" in still  # wave A along +x, force in the x-z plane
    by_label = {ax.get_ylabel(): ax for ax in motions.axes}
    assert set(by_label) == {
        "surge [m]",
        "sway [m]",
        "heave [m]",
        "roll [rad]",
        "pitch [rad]",
        "yaw [rad]",
    }
    assert any("no motion" in t.get_text() for t in by_label["sway [m]"].texts)
    assert not by_label["sway [m]"].lines  # noise not drawn as motion
    assert by_label["surge [m]"].lines
    units = {ax.get_title(): ax.get_ylabel() for ax in spectra_fig.axes if ax.get_visible()}
    assert units["surge"] == "PSD [m^2/Hz]" and units["pitch"] == "PSD [rad^2/Hz]"
    assert wave.axes[0].get_xlabel() == "frequency [Hz]"
    assert wave.axes[0].get_ylabel() == "S(f) [m^2/Hz]"


def test_tether_force_whole_run_shades_the_steady_window(runs, tmp_path):
    fig = figures.replot_figures(runs["onshore"], tmp_path)[1]
    summary = json.loads((runs["onshore"] / "summary.json").read_text())
    whole = fig.axes[0]
    spans = [p for p in whole.patches if p.get_label() == "steady window"]
    assert len(spans) == 1
    x0, x1 = spans[0].get_x(), spans[0].get_x() + spans[0].get_width()
    assert (x0, x1) == pytest.approx((summary["window_start_s"], summary["window_end_s"]))


def test_saved_spectra_have_units_welch_settings_and_band_variances(runs):
    run = runs["coupled"]
    summary = json.loads((run / "summary.json").read_text())
    frame = read_spectrum_file(run / "tether_force_spectrum.parquet")
    assert frame.attrs["units"][FREQUENCY_COLUMN] == "Hz"
    assert frame.attrs["units"][psd_column("tether_force_N")] == "N^2/Hz"
    welch = frame.attrs["spectrum"]["welch"]
    assert welch["window"] == "hann" and 0 < welch["segment_used_s"] <= welch["segment_s"]
    # Parseval: the PSD's integral is the variance of the record it was computed from
    from orchestrator.analysis.results import load_run

    data = load_run(run).data
    t0, t1 = frame.attrs["spectrum"]["record_s"]
    sel = (data["t_s"] >= t0) & (data["t_s"] <= t1)
    var = float(np.var(data["tether_force_N"][sel]))
    bands = summary["spectra"]["band_variance"]["tether_force_spectrum"]["tether_force_N"]
    assert bands["total"] == pytest.approx(var, rel=0.1)
    assert 0 < bands["trajectory"] <= bands["total"]
    assert 0 <= bands["wave"] <= bands["total"]
    # the kite's force lives in the trajectory band, not the wave band
    assert bands["trajectory"] > 10 * bands["wave"]


def test_band_variance_of_a_sine_is_half_its_squared_amplitude():
    t = np.arange(0, 4000, 0.1)
    x = 3.0 * np.sin(2 * np.pi * 0.05 * t) + 0.5 * np.sin(2 * np.pi * 0.3 * t)
    f, p = spectrum(t, x, segment_s=1000.0)
    assert band_variance(f, p, (0.04, 0.06)) == pytest.approx(4.5, rel=0.02)
    assert band_variance(f, p, (0.25, 0.35)) == pytest.approx(0.125, rel=0.02)
    assert band_variance(f, p, (0.1, 0.2)) < 1e-3


def test_bode_and_overlay_figures_pass_the_layout_checks(tmp_path):
    f = np.geomspace(0.005, 0.5, 400)
    gain = 1e-5 / np.abs(1 - (f / 0.0185) ** 2 + 0.5j * f / 0.0185)
    t = np.arange(0, 2000, 0.1)
    fr, p = spectrum(t, 50 * np.sin(2 * np.pi * 0.02 * t), segment_s=500.0)
    fig = plots.plot_bode_with_spectrum(
        tmp_path / "bode.png", f, gain, "y_P/F_y", fr, p, "F_y", title="Bode |y_P/F_y|, a test"
    )
    check_figure(fig)
    assert "PSD of F_y [kN^2/Hz]" in _legend_texts(fig)
    fig = plots.plot_overlaid(
        tmp_path / "overlay.png",
        {"PSD of x [m^2/Hz]": {"a": (fr, p), "b": (fr, 2 * p)}},
        "frequency [Hz]",
        title="overlay",
        log_y=True,
        markers={"f_traj": 0.02},
    )
    check_figure(fig)


def test_plot_command_redraws_a_saved_run(runs, tmp_path, capsys):
    out = tmp_path / "again"
    assert main(["plot", str(runs["onshore"]), "--out", str(out)]) == 0
    assert sorted(p.name for p in out.glob("*.png")) == sorted(figures.FIGURES["onshore"])
    assert (out / "tether_force_spectrum.parquet").is_file()
    assert main(["plot", str(tmp_path / "missing")]) == 2
    assert "not a directory" in capsys.readouterr().err


def test_compare_command_table_and_figures(runs, tmp_path, capsys):
    a, b = runs["onshore"], runs["coupled"]
    out = tmp_path / "cmp"
    assert (
        main(["compare", str(a), str(b), "--keys", "tether_force_mean_kN", "--out", str(out)]) == 0
    )
    text = capsys.readouterr().out
    sa = json.loads((a / "summary.json").read_text())
    sb = json.loads((b / "summary.json").read_text())
    row = next(line for line in text.splitlines() if line.startswith("| tether_force_mean_kN"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    diff = sb["tether_force_mean_kN"] - sa["tether_force_mean_kN"]
    assert cells[1] == "kN"
    assert float(cells[4]) == pytest.approx(diff, rel=1e-5)
    assert float(cells[5]) == pytest.approx(diff / sa["tether_force_mean_kN"], rel=1e-5)
    assert {p.name for p in out.glob("*.png")} == {
        "compare_tether_force_spectrum.png",
        "compare_timeseries.png",
    }
    assert (out / "compare.csv").is_file()
    assert main(["compare", str(a), str(b), "--keys", "no_such_key"]) == 2
    assert "no_such_key" in capsys.readouterr().err


def test_onshore_table_and_kite_path_pass_the_layout_checks(tmp_path):
    lengths = [600.0, 900.0, 1200.0]
    rows = [
        {
            "tether_length_m": L,
            "tether_force_mean_kN": 240 - L / 100,
            "tether_force_peaks_mean_kN": 290 - L / 100,
            "tether_force_delta_kN": 50.0,
            "f_traj_hz": 18.0 / L,
        }
        for L in lengths
    ]
    targets = {L: (240 - L / 100, 290 - L / 100, 50.0) for L in lengths}
    tol = {
        "tether_force_mean_kN": 0.05,
        "tether_force_peaks_mean_kN": 0.05,
        "tether_force_delta_kN": 0.1,
        "f_traj_hz": 0.05,
    }
    fig = plots.plot_onshore_table(
        tmp_path / "table.png", rows, targets, [(L, 18.0 / L) for L in lengths], tol, title="t"
    )
    check_figure(fig)
    phi = np.linspace(0, 2 * np.pi, 400)
    fig = plots.plot_kite_path(
        tmp_path / "path.png",
        [("run", 0.5 * np.sin(phi), 0.55 + 0.1 * np.sin(2 * phi))],
        [("targets", np.array([[0.6, -0.4], [0.6, 0.4]]))],
        title="Kite path",
    )
    check_figure(fig)


def test_plot_refuses_a_run_without_what_its_figures_need(runs, tmp_path, run_cli):
    import shutil

    failed = tmp_path / "failed"
    shutil.copytree(runs["onshore"], failed)
    summary = json.loads((failed / "summary.json").read_text())
    summary.update(status="failed", error="the kite crashed")
    (failed / "summary.json").write_text(json.dumps(summary))
    code, _, err = run_cli("plot", failed)
    assert code == 2 and "status is 'failed'" in err
    # a run that completed with events (e.g. a tether overload) has its figures
    summary.update(status="ok_with_events")
    summary.pop("error")
    (failed / "summary.json").write_text(json.dumps(summary))
    code, _, err = run_cli("plot", failed, "--out", tmp_path / "events")
    assert code == 0, err
    assert sorted(p.name for p in (tmp_path / "events").glob("*.png")) == sorted(
        figures.FIGURES["onshore"]
    )
    bare = tmp_path / "bare"
    bare.mkdir()
    (bare / "summary.json").write_text(json.dumps({"status": "ok"}))
    code, _, err = run_cli("plot", bare)
    assert code == 2 and "no timeseries" in err
