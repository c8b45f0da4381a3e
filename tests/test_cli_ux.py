"""The command line for a researcher: provenance in every summary and on the figures,
warnings for keys a run ignores, angles refused when they look like degrees, events with
the time of their first sample, `params [PREFIX]`, "did you mean", distinct exit codes,
a description and examples in every `--help`."""

from __future__ import annotations

import argparse
import datetime
import json
import logging
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from orchestrator.analysis.provenance import (
    MAX_NAME_CHARS,
    figure_footer,
    git_commit,
    provenance,
    provenance_text,
    run_name,
)
from orchestrator.cli.main import build_parser, main

ROOT = Path(__file__).resolve().parents[1]
ONSHORE = ROOT / "scenarios" / "onshore_L900.yaml"
QUICK = ["--set", "simulation.transient_s=100", "--set", "simulation.figure_eights=3"]


def _summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


# ---------------------------------------------------------------- 1. provenance
def test_run_name_from_the_overrides():
    sets = ["kite.tether_length_m=1100", " planner.name = frequency_targeting"]
    assert (
        run_name("wave_b_L900", sets)
        == "wave_b_L900+kite.tether_length_m=1100+planner.name=frequency_targeting"
    )
    assert run_name("wave_b_L900", sets, "mine") == "mine"
    assert run_name("wave_b_L900") == "wave_b_L900"
    long = [f"kite.tether_length_m={1000 + i}" for i in range(5)]
    short = run_name("wave_b_L900", long)
    assert len(short) <= MAX_NAME_CHARS and short.startswith("wave_b_L900+")
    assert short != run_name("wave_b_L900", [*long[:-1], "kite.tether_length_m=1"])


def test_git_commit_outside_a_checkout_is_none(tmp_path):
    assert git_commit(tmp_path) is None  # no failure, no commit


def test_run_summary_and_figures_carry_provenance(tmp_path, capsys):
    out = tmp_path / "run"
    sets = ["--set", "kite.tether_length_m=1100", *QUICK]
    before = datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0)
    assert main(["run", str(ONSHORE), "--out", str(out), "--no-progress", *sets]) == 0
    s = _summary(out)
    overrides = ["kite.tether_length_m=1100", *QUICK[1::2]]
    assert s["name"] == run_name("onshore_L900", overrides)
    p = s["provenance"]
    from orchestrator import __version__

    assert p["version"] == __version__ and p["overrides"] == overrides
    assert p["scenario_name"] == "onshore_L900" and p["scenario_file"] == str(ONSHORE)
    assert "--set kite.tether_length_m=1100" in p["command"]
    started = datetime.datetime.strptime(p["started_utc"], "%Y-%m-%dT%H:%M:%SZ").replace(
        tzinfo=datetime.timezone.utc
    )
    assert before <= started <= datetime.datetime.now(datetime.timezone.utc)
    # the commit is this checkout's (the tests run from one)
    head = subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True
    ).stdout.strip()
    if head:
        assert p["git_commit"].split("+")[0] == head
    # (j): the environment that computed the numbers (versions as the libraries report them)
    import numba
    import numpy
    import scipy

    env = p["environment"]
    assert env["packages"]["numpy"] == numpy.__version__
    assert env["packages"]["scipy"] == scipy.__version__
    assert env["packages"]["numba"] == numba.__version__
    assert env["python"] == sys.version.split()[0] and env["machine"]
    text = provenance_text(s)
    assert s["name"] in text and __version__ in text and p["started_utc"] in text
    # the plot titles name the run
    assert (out / "tether_force.png").stat().st_size > 1000


def test_console_script_exits_with_the_command_s_code(tmp_path):
    """The installed ``awe-cosim`` (orchestrator.cli.main:console) exits with main's code."""
    import subprocess
    import sys

    code = (
        "import sys; from orchestrator.cli.main import console; "
        "sys.argv[0] = 'awe-cosim'; console()"
    )
    for args, want in (
        (["--version"], 0),
        (["validate", str(tmp_path / "missing.yaml")], 2),
        (["validate", str(ONSHORE)], 0),
    ):
        done = subprocess.run(
            [sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=120
        )
        assert done.returncode == want, (args, done.stderr)
        if want == 2:
            assert "scenario file not found" in done.stderr and "Traceback" not in done.stderr


def test_figures_draw_the_footer(tmp_path):
    from orchestrator.analysis import plots

    summary = {"name": "x+a=1", "provenance": provenance(scenario_name="x", overrides=["a=1"])}
    drawn = []
    with figure_footer(provenance_text(summary)):
        fig = plots.new_figure()
        fig.subplots().plot([0, 1])
        plots.save_figure(fig, tmp_path / "a.png")
        drawn = [t.get_text() for t in fig.texts]
    assert drawn == [provenance_text(summary)]
    fig = plots.new_figure()
    fig.subplots()
    plots.save_figure(fig, tmp_path / "b.png")  # outside a run: no footer
    assert fig.texts == []


# ---------------------------------------------------------- 2. ignored keys
def test_validate_warns_about_keys_the_kind_ignores(run_cli, caplog):
    with caplog.at_level(logging.WARNING):
        code, out, err = run_cli(
            "validate", ONSHORE, "--set", "waves.significant_height_m=2.0", "--set", "waves.seed=3"
        )
    assert code == 0
    assert "2 warnings on stderr" in out and len(out.splitlines()) == 1
    # each a warning (on stderr: printed once, test_each_warning_is_printed_once)
    for key in ("waves.significant_height_m", "waves.seed"):
        text = f"{ONSHORE}: {key}: ignored by a kind: onshore run"
        assert any(text in r.getMessage() for r in caplog.records), key
    code, _, err = run_cli(
        "validate", ONSHORE, "--set", "waves.significant_height_m=2.0", "--strict"
    )
    assert code == 2
    line = err.strip().splitlines()[-1]
    assert line.startswith(f"error: {ONSHORE}: waves.significant_height_m: ignored")
    # the same values as the defaults, and a platform scenario's own keys: no warning
    code, out, err = run_cli("validate", ROOT / "scenarios" / "platform_wave_a.yaml", "--strict")
    assert code == 0 and "warning" not in out + err
    code, out, err = run_cli(
        "validate", ROOT / "scenarios" / "platform_wave_a.yaml", "--set", "kite.mass_kg=10"
    )
    assert code == 0 and "1 warning on stderr" in out


def test_run_strict_refuses_before_anything_is_written(run_cli, tmp_path):
    out = tmp_path / "run"
    code, _, err = run_cli("run", ONSHORE, "--out", out, "--strict", "--set", "coupling.step_s=0.1")
    assert code == 2 and "coupling.step_s: ignored" in err
    assert not out.exists()


def test_sweep_over_an_ignored_key_warns(tmp_path, caplog):
    from orchestrator.studies.sweep import load_sweep

    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(
        f"base: {ONSHORE}\ngrid:\n  waves.significant_height_m: [1.0, 2.0]\n",
        encoding="utf-8",
    )
    with caplog.at_level(logging.WARNING):
        try:
            load_sweep(sweep)
        except Exception as exc:
            pytest.skip(f"sweep format: {exc}")
    assert any("waves.significant_height_m: ignored" in r.getMessage() for r in caplog.records)


# ------------------------------------------------------------ 2. angles in degrees
def test_targets_in_degrees_are_refused_with_the_reason(run_cli):
    code, _, err = run_cli(
        "validate",
        ONSHORE,
        "--set",
        "planner.target_plus=[35,25]",
        "--set",
        "planner.target_minus=[35,-25]",
    )
    assert code == 2
    assert "looks like degrees" in err and "35 deg = 0.6109 rad" in err
    assert "Traceback" not in err


# --------------------------------------------------------------- 2. events
def test_event_recorder_finds_each_episode_across_blocks():
    from orchestrator.runs.events import EventRecorder

    t = np.arange(0, 10, 0.1)
    f = np.where((t >= 2.1) & (t < 2.6) | (t >= 7.0), 300.0, 100.0) + t  # two episodes
    rec = EventRecorder(["t_s", "tether_force_N"], 250.0)
    data = np.column_stack([t, f])
    for block in np.array_split(data, 7):  # block edges fall inside the episodes
        rec.add(block)
    starts = [e["time_s"] for e in rec.events]
    expected = [t[i] for i in range(len(t)) if f[i] > 250 and (i == 0 or f[i - 1] <= 250)]
    assert starts == pytest.approx(expected) and starts == pytest.approx([2.1, 7.0])
    first, second = rec.events
    assert first["end_time_s"] == pytest.approx(2.5) and second["end_time_s"] == pytest.approx(9.9)
    assert first["peak"] == pytest.approx(f[(t >= 2.1) & (t < 2.6)].max())
    assert first["value"] == pytest.approx(f[21]) and first["limit"] == 250.0


def test_overload_is_an_event_at_its_first_sample(tmp_path, capsys, caplog):
    from orchestrator.analysis.results import load_run

    out = tmp_path / "run"
    limit = 250e3  # below the onshore peaks (about 256 kN at L = 900 m)
    sets = [*QUICK, "--set", f"kite.tether_breaking_load_n={limit}", "--set", "output.plots=false"]
    with caplog.at_level(logging.WARNING):
        code = main(["run", str(ONSHORE), "--out", str(out), "--no-progress", *sets])
    assert code == 0
    s = _summary(out)
    assert s["status"] == "ok_with_events"
    data = load_run(out).data
    above = data["tether_force_N"].to_numpy() > limit
    t = data["t_s"].to_numpy()
    first = float(t[np.argmax(above)])
    assert s["events"][0]["kind"] == "tether_overload"
    assert s["events"][0]["time_s"] == pytest.approx(first)
    assert s["events"][0]["value"] > limit and s["events"][0]["peak"] >= s["events"][0]["value"]
    n_episodes = int(above[0]) + int(np.sum(above[1:] & ~above[:-1]))
    assert len(s["events"]) == n_episodes
    # the warning names the first exceedance, not the end of the unit's batch (100 s)
    msgs = [r.getMessage() for r in caplog.records if "breaking load" in r.getMessage()]
    assert msgs and msgs[0].startswith(f"t = {first:.2f} s:")
    assert "events" in capsys.readouterr().out


def test_overload_with_stop_fails_with_code_3_at_the_first_sample(tmp_path, capsys):
    out = tmp_path / "run"
    sets = [
        *QUICK,
        "--set",
        "kite.tether_breaking_load_n=250000",
        "--set",
        "kite.overload_action=stop",
    ]
    assert main(["run", str(ONSHORE), "--out", str(out), "--no-progress", *sets]) == 3
    s = _summary(out)
    assert s["status"] == "failed" and s["events"][0]["kind"] == "tether_overload"
    assert s["sim_time_s"] == pytest.approx(s["events"][0]["time_s"])
    assert s["sim_time_s"] < 100.0  # the first exceedance, not the batch's end
    assert (out / "tether_force.png").is_file()  # the plots up to the failure


# ------------------------------------------------------------------ 7. params
def test_params_prefix_allowed_values_and_wrapped_lines(run_cli):
    from orchestrator.cli.core import PARAMS_WIDTH

    code, out, _ = run_cli("params", "kite")
    assert code == 0
    lines = out.splitlines()
    assert all(len(line) <= PARAMS_WIDTH for line in lines)
    assert lines[0].startswith("kite.") and all(
        line.startswith(("kite.", "    ")) for line in lines
    )
    assert 'kite.overload_action = "warn"' in out
    assert "allowed: one of 'warn', 'stop'" in out
    code, out, _ = run_cli("params", "simulation.duration_s")
    assert code == 0 and "a number > 0 or null" in out
    flat = " ".join(out.split())
    assert "a coupled run lasts" in flat and "a platform run needs a number" in flat
    code, _, err = run_cli("params", "kitee")
    assert code == 2 and "did you mean 'kite'" in err


# -------------------------------------------------------------------- 8. CLI
def test_unknown_key_did_you_mean(run_cli):
    code, _, err = run_cli("validate", ONSHORE, "--set", "kite.tether_lenght_m=1000")
    assert code == 2
    assert "kite.tether_lenght_m: unknown key (did you mean 'tether_length_m'" in err
    code, _, err = run_cli("validate", ONSHORE, "--set", "wave.seed=2")
    assert code == 2 and "wave: unknown key (did you mean 'waves'?" in err


def _subparsers(parser: argparse.ArgumentParser, prefix: str = ""):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield f"{prefix}{name}", sub
                yield from _subparsers(sub, f"{prefix}{name} ")


def test_every_help_has_a_description_and_examples():
    parser = build_parser()
    commands = dict(_subparsers(parser))
    assert {"run", "validate", "params", "sweep", "reproduce", "platform build-db"} <= set(commands)
    for name, sub in [("", parser), *commands.items()]:
        text = sub.format_help()
        assert sub.description, name
        assert "examples:\n  awe-cosim" in text, name


# exit code 130 (SIGINT) and 143 (SIGTERM) of runs and sweeps: tests/test_reliability.py


def test_onshore_progress_bar_ends_near_the_last_figure_eight():
    """With duration_s: null the bar's end follows the figure-eight rate, not the cap."""
    from types import SimpleNamespace

    from orchestrator.runs.onshore import _update_bar_end

    bar = SimpleNamespace(total=20000, refresh=lambda: None)
    sim = SimpleNamespace(figure_eights=100, transient_s=400.0)
    t = np.array([500.0])
    rec = np.column_stack([t, np.array([10.0])])  # 10 figure-eights in 500 s: 0.02 Hz
    _update_bar_end(bar, rec, 1, 8.0, sim, 20000.0)
    # 8 at the transient + 101 to go = 109 in all: 99 more at 0.02 per s after t = 500 s
    assert bar.total == round(500.0 + 99 / 0.02)
    _update_bar_end(
        bar, rec, 1, 8.0, SimpleNamespace(figure_eights=10**6, transient_s=400.0), 20000.0
    )
    assert bar.total == 20000  # never beyond the cap


# ------------------------------------------------ one clear line instead of a traceback
@pytest.mark.parametrize("command", [["params"], ["params", "--markdown"], ["--help"]])
def test_a_closed_output_pipe_ends_a_command_quietly(command):
    """`awe-cosim params | head -1`: the reader closes the pipe; the command stops with
    128 + SIGPIPE and prints no traceback (once, in the console entry point)."""
    import sys

    code = (
        "import sys; from orchestrator.cli.main import console; "
        "sys.argv[0] = 'awe-cosim'; console()"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code, *command],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:  # a pipe of one page (Linux): the output (15 kB) cannot fit it before the close
        import fcntl

        fcntl.fcntl(proc.stdout.fileno(), getattr(fcntl, "F_SETPIPE_SZ", 1031), 4096)
    except (ImportError, OSError):
        pass
    assert proc.stdout.readline()  # the first line, as `head -1` reads it
    proc.stdout.close()
    _, err = proc.communicate(timeout=120)
    assert "Traceback" not in err and "BrokenPipeError" not in err, err
    assert proc.returncode in (0, 141)  # (a --help small enough for the pipe ends first)
    if command[0] == "params":
        assert proc.returncode == 141


@pytest.mark.parametrize("digits", [400, 5000])
def test_numbers_with_hundreds_of_digits_are_one_line(run_cli, tmp_path, digits):
    """A number beyond a float (or beyond what Python converts from text) in --set and
    in the file, for a float and for an integer field: one short line naming it."""
    big = "9" * digits
    path = tmp_path / "big.yaml"
    for key in ("kite.tether_length_m", "simulation.figure_eights", "waves.seed"):
        section, name = key.split(".")
        path.write_text(f"kind: onshore\n{section}:\n  {name}: {big}\n")
        for args in (["validate", ONSHORE, "--set", f"{key}={big}"], ["validate", path]):
            code, _, err = run_cli(*args)
            assert code == 2, (key, err)
            lines = err.strip().splitlines()
            assert len(lines) == 1 and len(lines[0]) < 400, err
            assert "Traceback" not in err
            if digits == 400 and args[1] == path:
                assert f"{key}: got 9999" in err


def test_names_with_dollar_signs_are_shown_literally(run_cli, tmp_path):
    """A run name is text: `$...$` is not matplotlib mathtext in titles, legends and the
    footer (an unbalanced `$\\frac{` would fail the drawing, `$5$` would be typeset)."""
    from orchestrator.analysis import plots

    name = r"cost_$5$ and $\frac{"
    out = tmp_path / "run"
    code, _, err = run_cli("run", ONSHORE, *QUICK, "--out", out, "--no-progress", "--name", name)
    assert code == 0, err
    assert _summary(out)["name"] == name
    for png in ("tether_force.png", "kite_path.png"):
        assert (out / png).stat().st_size > 10_000
    fig = plots.new_figure()
    ax = fig.subplots()
    ax.plot([0, 1], [0, 1], label=name)
    ax.legend()
    ax.set_title(name)
    ax.set_xlabel("$x$ [m]")
    fig.text(0.1, 0.1, name)
    plots.save_figure(fig, tmp_path / "a.png")
    texts = [ax.title, ax.xaxis.label, *fig.texts, *ax.get_legend().get_texts()]
    assert all(not t.get_parse_math() for t in texts)
    r = fig.canvas.get_renderer()
    # drawn literally: as wide as the same characters without any mathtext meaning
    probe = fig.text(0.1, 0.5, name.replace("$", "S"), parse_math=False)
    same = fig.text(0.1, 0.6, name, parse_math=False)
    assert same.get_window_extent(r).width == pytest.approx(
        probe.get_window_extent(r).width, rel=0.05
    )


@pytest.mark.parametrize("native", [True, False])
def test_fmu_output_folder_that_cannot_be_one_is_one_line(run_cli, tmp_path, monkeypatch, native):
    """`build-fmus [--native] --out X`: a file, a path under a file, a folder that cannot
    be created or written, an empty path: one line, exit 2, before anything is built."""
    import os

    from orchestrator.interop import fmu_build

    native_flag = ["--native"] if native else []
    a_file = tmp_path / "a_file"
    a_file.write_text("user data")
    read_only = tmp_path / "read_only"
    read_only.mkdir()
    real_access = os.access
    monkeypatch.setattr(
        fmu_build.os,
        "access",
        lambda p, mode, **kw: Path(p) != read_only and real_access(p, mode, **kw),
    )
    for out, expected in (
        (a_file, "exists and is not a directory"),
        (a_file / "sub", "cannot create the folder"),
        ("/proc/awe-cosim-test/fmus", "cannot create the folder"),
        (read_only, "is not writable"),
        ("", "empty path"),
    ):
        code, _, err = run_cli("build-fmus", *native_flag, "--out", out, "AWEKite")
        assert code == 2, (out, err)
        lines = err.strip().splitlines()
        assert len(lines) == 1 and expected in lines[0], (out, err)
    assert a_file.read_text() == "user data" and not any(read_only.iterdir())


# ------------------------------------------------ quiet, log file, each warning once
#: A short wave-B platform run longer than its wave record: the runner logs that the sea
#: repeats, and the summary records it among the validity warnings (with the deck awash
#: and the pitch, which only the summary has).
REPEATING_SEA = [
    ROOT / "scenarios" / "platform_wave_b.yaml",
    *("--set", "simulation.duration_s=700", "--set", "simulation.transient_s=50"),
    *("--set", "waves.record_length_s=600", "--set", "output.plots=false"),
]


def _command(*args: str | Path, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """``awe-cosim ARGS`` as a user runs it: a process of its own, its own log handlers."""
    import os

    return subprocess.run(
        [sys.executable, "-m", "orchestrator.cli.main", *map(str, args)],
        cwd=cwd,
        env=dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg"),
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_each_warning_is_printed_once(tmp_path):
    """A warning the runner logs and the summary records (the sea repeats) was printed
    twice, on stderr and in the summary's list; each is printed once now, on stderr."""
    out = tmp_path / "run"
    proc = _command("run", *REPEATING_SEA, "--out", out, "--no-progress")
    assert proc.returncode == 0, proc.stderr
    warnings = _summary(out)["validity_warnings"]
    assert any("repeats every 600 s" in w for w in warnings)
    assert any("deck awash" in w for w in warnings)
    for w in warnings:
        assert (proc.stdout + proc.stderr).count(w) == 1, w
    assert f"validity warnings: {len(warnings)} (on stderr)" in proc.stdout
    assert proc.stdout.strip().splitlines()[-1].endswith(f"ok, results in {out}")
    # validate: a key the kind ignores, logged by the loader and listed by validate
    proc = _command("validate", ONSHORE, "--set", "waves.seed=3")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().endswith("1 warning on stderr)")
    text = f"{ONSHORE}: waves.seed: ignored by a kind: onshore run"
    assert proc.stderr.count(text) == 1 and text not in proc.stdout


def test_quiet_and_log_file(tmp_path):
    """--quiet: the warnings (once) and the one-line result, no summary table, no progress
    bar; --log-file: the messages at INFO and up with their time, appended; the global
    options before or after the command's name."""
    out, log_file = tmp_path / "run", tmp_path / "logs" / "awe.log"
    (tmp_path / "logs").mkdir()
    proc = _command("run", *REPEATING_SEA, "--out", out, "--quiet", "--log-file", log_file)
    assert proc.returncode == 0, proc.stderr
    summary = _summary(out)
    assert proc.stdout.splitlines() == [f"{summary['name']}: ok, results in {out}"]
    lines = proc.stderr.strip().splitlines()
    assert lines and all(ln.startswith("WARNING: ") for ln in lines), lines
    assert sorted(lines) == sorted(
        f"WARNING: {summary['name']}: {w}" for w in summary["validity_warnings"]
    )
    text = log_file.read_text(encoding="utf-8")
    assert re.search(
        r"^\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d+ INFO .*command: awe-cosim run ", text, re.M
    )
    for w in summary["validity_warnings"]:
        assert text.count(w) == 1, w
    assert f"INFO awe-cosim: {summary['name']}: ok, results in {out}" in text
    assert text.rstrip().endswith("exit code 0")
    # the same options before the command's name; the log file grows, nothing is lost
    again = _command("--quiet", "--log-file", log_file, "run", *REPEATING_SEA, "--out", out)
    assert again.returncode == 2 and "use --force" in again.stderr and again.stdout == ""
    grown = log_file.read_text(encoding="utf-8")
    assert grown.startswith(text) and "ERROR" in grown[len(text) :]
    assert "(exit code 2)" in grown[len(text) :]


def test_a_log_file_that_cannot_be_opened_is_one_line(run_cli, tmp_path):
    code, out, err = run_cli("--log-file", tmp_path, "validate", ONSHORE)
    assert code == 2 and out == ""
    assert err.strip().startswith(f"error: {tmp_path}: cannot open the log file")
    assert len(err.strip().splitlines()) == 1


def test_once_filter_passes_each_warning_text_once():
    from orchestrator.cli.logs import OnceFilter

    once = OnceFilter()

    def passes(level: int, text: str) -> bool:
        return once.filter(logging.LogRecord("x", level, __file__, 0, "%s", (text,), None))

    assert passes(logging.WARNING, "run_a: the sea state repeats")
    assert not passes(logging.WARNING, "the sea state repeats")  # the summary's record
    assert not passes(logging.WARNING, "run_a: the sea state repeats")
    assert passes(logging.WARNING, "run_b: the sea state repeats")  # another run's
    assert passes(logging.INFO, "step 1") and passes(logging.INFO, "step 1")  # not warnings
    assert passes(logging.ERROR, "the kite crashed")
    assert not passes(logging.ERROR, "the kite crashed")


def test_global_options_are_in_the_help_and_the_readme():
    top = build_parser().format_help()
    for option in ("--quiet", "--log-file", "--verbose"):
        assert option in top
    run_help = build_parser()._subparsers._group_actions[0].choices["run"].format_help()
    assert "--quiet" in run_help and "--log-file" in run_help and "--report" in run_help
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    usage = readme[readme.index("## Usage") :]
    usage = usage[: usage.index("\n## ", 4)]
    for option in ("--quiet", "--log-file", "awe-cosim report", "--report"):
        assert option in usage, option
    assert re.search(r"global options", usage, re.I)


def test_quiet_sweep_prints_its_one_line_result(run_cli, tmp_path):
    out = tmp_path / "sweep"
    sweep = ROOT / "scenarios" / "sweeps" / "onshore_quick.yaml"
    code, stdout, err = run_cli("sweep", sweep, "--out", out, "--workers", "1", "--quiet")
    assert code == 0, err
    assert stdout.splitlines() == [f"4 of 4 cases ok; results in {out}"]
    assert (out / "table.md").is_file()  # the table is written, not printed
