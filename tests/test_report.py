"""The report page of a run (``awe-cosim report``, ``run --report``).

A short run of every kind (onshore, platform, coupled, pumping, ``kind: system``, an SSP
package; completed, with an event, failed, with a validity warning) gets its page; the
page is checked against the run folder it comes from: its validity and reasons, the
provenance (with the hash of the resolved scenario), every metric of ``summary.json``
with its unit, every figure (the embedded bytes are the file's), the scenario (the YAML
shown reads back as the summary's scenario), nothing loaded from elsewhere. Headless
Chromium renders pages to a screenshot and reports, from the page's DOM, that every image
loaded and no element overflows horizontally (skipped where no Chromium is installed).
"""

from __future__ import annotations

import base64
import html.parser
import json
import math
import os
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

from orchestrator.analysis.provenance import scenario_hash
from orchestrator.analysis.report import (
    DIMENSIONLESS_TEXT,
    GENERATOR,
    NOT_METRICS,
    UNKNOWN_UNIT,
    report_html,
    validity,
)
from orchestrator.analysis.vocabulary import key_unit

ROOT = Path(__file__).resolve().parents[1]
SCEN = ROOT / "scenarios"
SHORT_ONSHORE = ["--set", "simulation.figure_eights=3", "--set", "simulation.transient_s=60"]


def _set(*pairs: str) -> list[str]:
    return [a for p in pairs for a in ("--set", p)]


#: name -> (the command line after ``run``, the expected validity)
RUNS: dict[str, tuple[list[str], bool]] = {
    "onshore": ([str(SCEN / "onshore_L600.yaml"), *SHORT_ONSHORE], True),
    "onshore_overload": (
        [
            str(SCEN / "onshore_L600.yaml"),
            *SHORT_ONSHORE,
            *_set("kite.tether_breaking_load_n=200000.0"),
        ],
        False,
    ),
    "onshore_failed": (
        [
            str(SCEN / "onshore_L600.yaml"),
            *_set("simulation.duration_s=40", "simulation.transient_s=20"),
        ],
        False,
    ),
    "platform_repeating_sea": (
        [
            str(SCEN / "platform_wave_a.yaml"),
            *_set(
                "simulation.duration_s=700",
                "simulation.transient_s=50",
                "waves.record_length_s=600",
            ),
        ],
        False,
    ),
    "coupled": (
        [
            str(SCEN / "wave_a_L900.yaml"),
            *_set(
                "simulation.figure_eights=2",
                "simulation.transient_s=60",
                "coupling.backend=inprocess",
            ),
        ],
        True,
    ),
    "pumping": ([str(SCEN / "pumping_onshore.yaml"), *_set("simulation.duration_s=300")], True),
    "system": (
        [str(SCEN / "examples" / "system_wave_a.yaml"), *_set("simulation.duration_s=60")],
        True,
    ),
}


def _run(run_cli, name: str, out: Path, *extra: str) -> tuple[int, str, str]:
    args, _ = RUNS[name]
    return run_cli("run", args[0], "--out", out, "--no-progress", *args[1:], *extra)


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    """Every run of :data:`RUNS`, each with ``--report`` (its page beside it)."""
    from orchestrator.cli.main import main

    root = tmp_path_factory.mktemp("report_runs")
    folders = {}
    for name, (args, _) in RUNS.items():
        out = root / name
        code = main(["run", args[0], "--out", str(out), "--no-progress", "--report", *args[1:]])
        assert code == (3 if name == "onshore_failed" else 0), name
        folders[name] = out
    return folders


@pytest.fixture(scope="module")
def ssp_run(tmp_path_factory) -> Path:
    """The wave-A scenario exported as an SSP package and run from it (FMU backend)."""
    pytest.importorskip("orchestrator.interop.fmu_build")
    from orchestrator.cli.main import main

    root = tmp_path_factory.mktemp("report_ssp")
    pkg = root / "wave_a.ssp"
    assert main(["export", str(SCEN / "wave_a_L900.yaml"), "--out", str(pkg)]) == 0
    out = root / "run"
    args = ["run", str(pkg), "--out", str(out), "--no-progress", *_set("simulation.duration_s=30")]
    assert main(args) == 0
    return out


class _Page(html.parser.HTMLParser):
    """The parts of a report page the tests read."""

    def __init__(self, text: str) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.rows: list[list[str]] = []
        self.pre: list[str] = []
        self.validity = ""
        self._cell: list[str] | None = None
        self._row: list[str] | None = None
        self._in_pre = False
        self._in_validity = 0
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append((tag, a))
        if tag == "tr":
            self._row = []
        elif tag in ("td", "th"):
            self._cell = []
        elif tag == "pre":
            self._in_pre = True
            self.pre.append("")
        if a.get("id") == "validity":
            self._in_validity = 1
        elif self._in_validity:
            self._in_validity += 1 if tag not in ("br", "img", "meta") else 0

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None and self._row is not None:
            self._row.append("".join(self._cell).strip())
            self._cell = None
        elif tag == "tr" and self._row is not None:
            self.rows.append(self._row)
            self._row = None
        elif tag == "pre":
            self._in_pre = False
        if self._in_validity:
            self._in_validity -= 1

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)
        if self._in_pre:
            self.pre[-1] += data
        if self._in_validity:
            self.validity += data

    def row(self, first: str) -> list[str]:
        found = [r for r in self.rows if r and r[0] == first]
        assert len(found) == 1, (first, found)
        return found[0]


def _page(run: Path) -> tuple[_Page, str]:
    text = (run / "report.html").read_text(encoding="utf-8")
    return _Page(text), text


def _summary(run: Path) -> dict:
    return json.loads((run / "summary.json").read_text(encoding="utf-8"))


def _expected_unit_text(key: str) -> str:
    unit = key_unit(key)
    return UNKNOWN_UNIT if unit is None else DIMENSIONLESS_TEXT if unit == "-" else unit


def _check_page(run: Path, expect_valid: bool) -> None:
    page, text = _page(run)
    summary = _summary(run)
    # self-contained: no script, no stylesheet link, every source a data URI
    assert f'<meta name="generator" content="{GENERATOR}">' in text
    for tag, attrs in page.tags:
        assert tag not in ("script", "link", "iframe", "object", "embed"), tag
        for attr in ("src", "href", "srcset", "data"):
            if attrs.get(attr) is not None:
                assert attrs[attr].startswith("data:"), (tag, attr, attrs[attr][:80])
    assert "url(" not in text.split("</style>")[0]  # the style loads nothing
    # validity and every reason
    valid, _ = validity(summary)
    assert valid is expect_valid
    marker = next(a for t, a in page.tags if a.get("id") == "validity")
    assert marker["data-valid"] == ("true" if expect_valid else "false")
    assert ("Invalid" in page.validity) is (not expect_valid)
    for w in summary.get("validity_warnings") or []:
        assert w in page.validity
    if summary["status"] in ("failed", "interrupted"):
        assert summary["error"] in page.validity
    for e in summary["events"]:
        assert e["kind"] in page.validity
    # provenance: the command, the version, the scenario's hash
    prov = summary["provenance"]
    assert page.row("command")[1] == prov["command"]
    assert page.row("version")[1] == prov["version"]
    assert page.row("scenario_hash")[1] == prov["scenario_hash"]
    assert prov["scenario_hash"] == scenario_hash(summary["scenario"])  # as read back
    assert page.row("environment.packages.numpy")[1] == prov["environment"]["packages"]["numpy"]
    # every scalar result of the summary is a row with its value and unit
    for key, value in summary.items():
        if key in NOT_METRICS or isinstance(value, dict | list | str):
            continue
        row = page.row(key)
        if isinstance(value, float) and math.isfinite(value):
            assert float(row[1]) == pytest.approx(value, rel=1e-5, abs=1e-300), key
        assert row[2] == _expected_unit_text(key), key
        # every key a run writes has a known unit
        assert row[2] != UNKNOWN_UNIT, f"{key}: add its unit to vocabulary.KEY_UNITS"
    # every figure, byte for byte
    images = [a["src"] for t, a in page.tags if t == "img"]
    figures = sorted(run.glob("*.png"))
    assert len(images) == len(figures)
    for src, path in zip(images, figures, strict=True):
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1]) == path.read_bytes(), path.name
    # the scenario as run reads back as the summary's
    assert len(page.pre) == 1
    assert yaml.safe_load(page.pre[0]) == summary["scenario"]


@pytest.mark.parametrize("name", list(RUNS))
def test_every_kind_of_run_gets_its_page(runs, name):
    _check_page(runs[name], RUNS[name][1])


def test_reports_carry_units_and_reasons(runs):
    page, _ = _page(runs["onshore"])
    assert page.row("tether_force_mean_kN")[2] == "kN"
    assert page.row("f_traj_hz")[2] == "Hz"
    assert page.row("n_figure_eights")[2] == DIMENSIONLESS_TEXT
    assert "Figures" in _page(runs["onshore"])[1]
    page, _ = _page(runs["platform_repeating_sea"])
    assert page.row("pitch_max_abs_deg")[2] == "deg"
    assert "repeats every 600 s" in page.validity
    page, _ = _page(runs["onshore_overload"])
    assert _summary(runs["onshore_overload"])["status"] == "ok_with_events"
    assert "tether_overload" in page.validity
    assert "limit = 200000 N" in page.validity  # each event with its units
    page, _ = _page(runs["onshore_failed"])
    assert "the run failed" in page.validity and "figure-eight" in page.validity
    page, _ = _page(runs["pumping"])
    assert page.row("reel_out_energy_MJ")[2] == "MJ"
    assert page.row("cycle_power_mean_kW")[2] == "kW"
    assert page.row("reel_out_wave_band_force_variance_kN2")[2] == "kN^2"
    assert page.row("n_cycles")[2] == DIMENSIONLESS_TEXT
    # a coupled run's nested sections, dotted, with their units
    page, _ = _page(runs["coupled"])
    assert page.row("power_bond.energy_residual_J")[2] == "J"
    assert page.row("coupling.steps")[2] == DIMENSIONLESS_TEXT
    # a system run's variables with the units of columns.json
    page, _ = _page(runs["system"])
    columns = json.loads((runs["system"] / "columns.json").read_text(encoding="utf-8"))
    for name in _summary(runs["system"])["variables"]:
        assert page.row(name)[1] == columns[name]["unit"], name


@pytest.mark.fmu
def test_an_ssp_run_gets_its_page(ssp_run, run_cli):
    code, out, err = run_cli("report", ssp_run)
    assert code == 0, err
    assert out.strip() == f"wrote {ssp_run / 'report.html'}"
    _check_page(ssp_run, True)


def test_a_key_of_unknown_unit_is_shown_as_such(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    summary = {
        "status": "ok",
        "name": "made",
        "kind": "onshore",
        "mystery_value": 1.5,
        "tether_force_mean_kN": 200.0,
        "realtime_factor": 12.0,
        "events": [],
        "scenario": {"name": "made", "kind": "onshore"},
    }
    (run / "summary.json").write_text(json.dumps(summary), encoding="utf-8")
    page = _Page(report_html(run))
    assert page.row("mystery_value")[2] == UNKNOWN_UNIT
    assert page.row("tether_force_mean_kN")[2] == "kN"
    assert page.row("realtime_factor")[2] == DIMENSIONLESS_TEXT
    # no provenance recorded: said so; the scenario's hash computed from the summary
    assert "scenario_hash" not in json.dumps(summary)
    assert page.row("scenario_hash")[1].startswith(scenario_hash(summary["scenario"]))
    assert "The run wrote no figures" in report_html(run)


def test_existing_files_are_replaced_only_with_force(runs, run_cli, tmp_path):
    run = runs["onshore"]
    page = run / "report.html"
    before = page.read_bytes()
    code, _, err = run_cli("report", run)
    assert code == 2 and err.strip() == f"error: {page}: exists (use --force to replace it)"
    assert page.read_bytes() == before
    page.write_text("<html>an older page</html>", encoding="utf-8")
    # --force replaces a report only: this file no longer carries the report's mark
    code, _, err = run_cli("report", run, "--force")
    assert code == 2 and "is not an awe-cosim report" in err and len(err.splitlines()) == 1
    assert page.read_text(encoding="utf-8") == "<html>an older page</html>"
    page.unlink()
    assert run_cli("report", run)[0] == 0
    assert run_cli("report", run, "--force")[0] == 0
    # elsewhere: a missing folder is made; a user's file is never replaced
    out = tmp_path / "pages" / "onshore.html"
    assert run_cli("report", run, "--out", out)[0] == 0
    assert out.read_text(encoding="utf-8") == page.read_text(encoding="utf-8")
    mine = tmp_path / "mine.html"
    mine.write_text("my notes", encoding="utf-8")
    for extra in ((), ("--force",)):
        code, _, err = run_cli("report", run, "--out", mine, *extra)
        assert code == 2 and len(err.splitlines()) == 1
    assert mine.read_text(encoding="utf-8") == "my notes"
    code, _, err = run_cli("report", run, "--out", tmp_path, "--force")
    assert code == 2 and "is a directory" in err
    # a link, even to a report, is not written through
    link = tmp_path / "link.html"
    link.symlink_to(out)
    code, _, err = run_cli("report", run, "--out", link, "--force")
    assert code == 2 and len(err.splitlines()) == 1 and link.is_symlink()


def test_a_damaged_or_missing_run_folder_is_one_line(runs, run_cli, tmp_path):
    code, _, err = run_cli("report", tmp_path / "nope")
    assert code == 2 and "does not exist" in err and len(err.splitlines()) == 1
    damaged = tmp_path / "damaged"
    shutil.copytree(runs["onshore"], damaged)
    (damaged / "report.html").unlink()
    (damaged / "summary.json").write_text('{"status": "ok", "name": ', encoding="utf-8")
    code, _, err = run_cli("report", damaged)
    assert code == 2 and "summary.json" in err and len(err.splitlines()) == 1
    assert not (damaged / "report.html").exists()
    # a damaged figure is named on the page, not embedded
    shutil.copytree(runs["onshore"], tmp_path / "fig")
    (tmp_path / "fig" / "kite_path.png").write_bytes(b"not a png")
    text = report_html(tmp_path / "fig")
    assert "kite_path.png: not a PNG file" in text
    assert text.count("<img ") == len(list((tmp_path / "fig").glob("*.png"))) - 1


def test_scenario_hash_is_that_of_the_resolved_scenario():
    a = {"name": "x", "kite": {"tether_length_m": 900.0, "targets": (0.1, 0.2)}, "v": math.nan}
    b = json.loads(
        json.dumps(
            {"v": None, "kite": {"targets": [0.1, 0.2], "tether_length_m": 900.0}, "name": "x"}
        )
    )
    assert scenario_hash(a) == scenario_hash(b)  # as written and as read back
    c = {**a, "kite": {"tether_length_m": 901.0, "targets": (0.1, 0.2)}}
    assert scenario_hash(c) != scenario_hash(a)


# ------------------------------------------------------------------ in a real browser

CHROMIUM = next(
    (
        p
        for p in (shutil.which("chromium"), shutil.which("chromium-browser"), "/usr/bin/chromium")
        if p and os.access(p, os.X_OK)
    ),
    None,
)
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None,
    reason="no Chromium installed (apt-get install -y chromium); the page is checked in a "
    "browser only where one is",
)

#: Marks on <body> whether every image loaded (naturalWidth > 0) and which elements
#: stick out of their container, or their own box, horizontally.
CHECK_SCRIPT = """
<script>
window.addEventListener("load", () => {
  const bad = [...document.images].filter(i => !(i.complete && i.naturalWidth > 0));
  const over = [];
  const page = document.documentElement.clientWidth;
  for (const el of document.body.querySelectorAll("*")) {
    if (el.tagName === "SCRIPT") continue;
    const r = el.getBoundingClientRect();
    const p = el.parentElement.getBoundingClientRect();
    const text = (el.textContent || "").slice(0, 40);
    const name = el.tagName + (el.id ? "#" + el.id : "") + ": " + text;
    if (r.width > 0 && (r.right > p.right + 1 || r.left < p.left - 1 || r.right > page + 1)) {
      over.push("outside " + name);
    } else if (el.clientWidth > 0 && el.scrollWidth > el.clientWidth + 1) {
      over.push("overflowing " + name);
    }
  }
  document.body.dataset.images = String(document.images.length);
  document.body.dataset.imagesBad = String(bad.length);
  document.body.dataset.overflow = JSON.stringify(over);
  document.body.dataset.checked = "yes";
});
</script>
"""


def _chromium(page: Path, tmp_path: Path, *, width: int = 900) -> tuple[dict, Path]:
    """Render ``page`` (with :data:`CHECK_SCRIPT`) to a screenshot and its DOM; return
    the marks of the check and the screenshot."""
    checked = tmp_path / f"checked_{page.stem}.html"
    checked.write_text(
        page.read_text(encoding="utf-8").replace("</body>", CHECK_SCRIPT + "</body>"),
        encoding="utf-8",
    )
    flags = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--window-size={width},3000",
        "--virtual-time-budget=10000",
    ]
    shot = tmp_path / f"{page.stem}.png"
    for extra in ([f"--screenshot={shot}"], ["--dump-dom"]):
        profile = tmp_path / f"profile_{page.stem}_{extra[0][2:8]}"
        profile.mkdir()
        proc = subprocess.run(
            [*flags, f"--user-data-dir={profile}", *extra, checked.as_uri()],
            capture_output=True,
            text=True,
            timeout=180,
        )
        assert proc.returncode == 0, proc.stderr[-2000:]
    dom = proc.stdout
    body = _Page(dom).tags
    marks = next(a for t, a in body if t == "body")
    return marks, shot


def _assert_renders_cleanly(page: Path, tmp_path: Path, figures: int) -> None:
    marks, shot = _chromium(page, tmp_path)
    assert marks.get("data-checked") == "yes", "the check did not run"
    assert int(marks["data-images"]) == figures
    assert marks["data-images-bad"] == "0"
    assert json.loads(marks["data-overflow"]) == []
    raw = shot.read_bytes()
    assert raw.startswith(b"\x89PNG") and len(raw) > 10_000


@needs_chromium
@pytest.mark.parametrize("name", ["onshore", "platform_repeating_sea", "pumping", "system"])
def test_the_page_renders_in_a_browser(runs, tmp_path, name):
    run = runs[name]
    _assert_renders_cleanly(run / "report.html", tmp_path, len(list(run.glob("*.png"))))


@needs_chromium
def test_the_browser_check_sees_a_broken_image_and_an_overflow(runs, tmp_path):
    """The check above can fail: a page with a broken image and a line wider than its
    box is caught."""
    bad = tmp_path / "bad.html"
    text = (runs["onshore"] / "report.html").read_text(encoding="utf-8")
    text = text.replace("data:image/png;base64,", "data:image/png;base64,AAAA", 1)
    text = text.replace("</h1>", "</h1><pre style='white-space: pre'>" + "x" * 3000 + "</pre>", 1)
    bad.write_text(text, encoding="utf-8")
    marks, _ = _chromium(bad, tmp_path)
    assert marks.get("data-checked") == "yes"
    assert marks["data-images-bad"] == "1"
    assert json.loads(marks["data-overflow"])
