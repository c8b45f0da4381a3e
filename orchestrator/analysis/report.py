"""The report of a run: one self-contained HTML page per run folder.

:func:`write_report` writes ``report.html`` (:data:`REPORT_FILE`) from what a run folder
holds, for every kind of run (onshore, platform, coupled, ``kind: system``, pumping, SSP
packages) and every status. The page has, in this order:

* the run's name, kind and status, and its validity in colour (:func:`validity`): valid
  (a completed run with no event and no validity warning) or invalid with every reason
  (the error of a failed or interrupted run, each event, each validity warning);
* the provenance (``summary["provenance"]``): package, version, git commit, the command,
  the scenario file, its overrides, the hash of the resolved scenario
  (:func:`orchestrator.analysis.provenance.scenario_hash`, computed from the summary's
  scenario for runs that did not record it), the start time and the environment;
* the metrics: every scalar entry of ``summary.json`` with its unit and meaning
  (:func:`orchestrator.analysis.vocabulary.key_unit`, ``key_description``; a key of no
  known unit is marked so), the nested sections (``coupling``, ``power_bond``, ...)
  dotted, the statistics of a system run's variables with their units from
  ``columns.json``, and the spectra's band variances;
* every figure the run wrote (each ``*.png`` of the folder), embedded;
* the scenario as run: ``scenario.yaml`` when the folder keeps one, else the fully
  resolved scenario of ``summary.json`` written as YAML.

The page loads nothing: images are ``data:`` URIs, the style is inline, there is no script
and no link to another file or to the network. The page marks itself
(:data:`GENERATOR`), so that ``force`` replaces a report and never another file.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from orchestrator.errors import UserError

#: File name of a run's report in its folder.
REPORT_FILE = "report.html"
#: Content of the page's ``<meta name="generator">`` (marks a file as a report).
GENERATOR = "awe-cosim report"
#: A scenario YAML file a run folder may keep (shown as it is when present).
SCENARIO_FILE = "scenario.yaml"
#: Signature of a PNG file (a figure without it is listed as damaged, not embedded).
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: Summary entries that are not metrics (shown in their own sections, or not at all).
NOT_METRICS = (
    "status",
    "name",
    "kind",
    "error",
    "traceback",
    "events",
    "validity_warnings",
    "provenance",
    "scenario",
    "spectra",
    "variables",
    "units",
    "connections",
    "cycles",
    "reel_out_by_length",
    "plots",
    "overrides",
    "case_key",
    "signal",
)
#: Text of the unit cell of a key whose unit is not known.
UNKNOWN_UNIT = "unit unknown"
#: Text of the unit cell of a dimensionless key.
DIMENSIONLESS_TEXT = "dimensionless"

_STYLE = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 70em; padding: 0 1em;
       color: #202124; line-height: 1.4; }
h1 { font-size: 1.5em; overflow-wrap: anywhere; }
h2 { font-size: 1.2em; margin-top: 1.6em; border-bottom: 1px solid #dadce0; }
table { border-collapse: collapse; width: 100%; table-layout: fixed; margin: 0.5em 0; }
th, td { border: 1px solid #dadce0; padding: 0.25em 0.5em; text-align: left;
         vertical-align: top; overflow-wrap: anywhere; word-break: break-word; }
th { background: #f1f3f4; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
td.unknown { color: #a50e0e; font-style: italic; }
code, pre { font-family: monospace; }
pre { background: #f8f9fa; border: 1px solid #dadce0; padding: 0.5em;
      white-space: pre-wrap; overflow-wrap: anywhere; word-break: break-word; }
.validity { padding: 0.6em 1em; border-radius: 4px; border: 2px solid; }
.validity p { margin: 0.2em 0; }
.validity ul { margin: 0.3em 0; }
.validity li { overflow-wrap: anywhere; }
.valid { background: #e6f4ea; border-color: #137333; color: #0d652d; }
.invalid { background: #fce8e6; border-color: #c5221f; color: #a50e0e; }
figure { margin: 1em 0; }
figure img { display: block; max-width: 100%; height: auto; border: 1px solid #dadce0;
             box-sizing: border-box; }
figcaption { font-size: 0.9em; color: #5f6368; overflow-wrap: anywhere; }
.damaged { color: #a50e0e; }
"""


def validity(summary: Mapping[str, Any]) -> tuple[bool, list[str]]:
    """Whether a run's results are valid, and the reasons when they are not.

    Valid: the run completed (``status`` ``ok``) with no event and no validity warning
    (``validity_warnings``, the platform model's limits). Otherwise every reason: a
    failed or interrupted run's ``error``, each event (``ok_with_events``: a real tether
    would have broken), each validity warning.
    """
    reasons: list[str] = []
    status = summary.get("status")
    if status in ("failed", "interrupted"):
        reasons.append(f"the run {status}: {summary.get('error') or 'no reason recorded'}")
    elif status not in ("ok", "ok_with_events"):
        reasons.append(f"unknown status {status!r}")
    for event in summary.get("events") or []:
        reasons.append(f"event: {_event_text(event)}")
    if summary.get("events_dropped"):
        reasons.append(f"{summary['events_dropped']} more events (not listed)")
    for warning in summary.get("validity_warnings") or []:
        reasons.append(f"validity warning: {warning}")
    return not reasons, reasons


def _event_text(event: Any) -> str:
    """One event in words: ``t = 8 s: tether_overload, 200172 N, limit = 200000 N, ...``."""
    from orchestrator.analysis.vocabulary import key_unit

    if not isinstance(event, Mapping):
        return str(event)
    parts = [f"t = {_number(event.get('time_s'))} s", str(event.get("kind", "event"))]
    if "value" in event:
        parts.append(f"{_number(event.get('value'))} {event.get('unit', '')}".rstrip())
    extra = []
    for k, v in event.items():
        if k in _EVENT_SHOWN:
            continue
        # limit and peak are in the value's unit; end_time_s carries its own
        unit = event.get("unit", "") if k in ("limit", "peak") else key_unit(k)
        unit = "" if unit in (None, "-") else f" {unit}"
        extra.append(f"{k} = {_number(v)}{unit}")
    return ": ".join(parts[:2]) + ", " + ", ".join(parts[2:] + extra)


_EVENT_SHOWN = ("time_s", "kind", "value", "unit")


def _number(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.6g}" if math.isfinite(value) else str(value)
    if value is None:
        return "null (not a finite number)"
    return str(value)


def _e(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _is_scalar(value: Any) -> bool:
    return value is None or isinstance(value, bool | int | float)


def _unit_cell(unit: str | None) -> str:
    if unit is None:
        return f'<td class="unknown">{UNKNOWN_UNIT}</td>'
    if unit == "-":
        return f"<td>{DIMENSIONLESS_TEXT}</td>"
    return f"<td>{_e(unit)}</td>"


def _flatten(data: Mapping[str, Any], prefix: str = "") -> Iterable[tuple[str, Any]]:
    for k, v in data.items():
        if isinstance(v, Mapping):
            yield from _flatten(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


def metric_rows(summary: Mapping[str, Any]) -> list[tuple[str, Any, str | None, str]]:
    """The metrics of a summary as ``(key, value, unit, meaning)``: its numeric (and
    true/false) entries, those of its nested sections dotted (``coupling.steps``,
    ``power_bond.energy_residual_J``), except the sections shown on their own
    (:data:`NOT_METRICS`). ``unit`` is None where it is not known
    (:func:`orchestrator.analysis.vocabulary.key_unit`)."""
    from orchestrator.analysis.vocabulary import key_description, key_unit

    rows = []
    for key, value in summary.items():
        if key in NOT_METRICS:
            continue
        items = _flatten(value, f"{key}.") if isinstance(value, Mapping) else [(key, value)]
        for k, v in items:
            if _is_scalar(v):
                rows.append((k, v, key_unit(k), key_description(k)))
    return rows


def _table(header: Sequence[str], rows: Iterable[str], widths: Sequence[int] = ()) -> str:
    """A table; ``widths``: the first columns' widths [% of the table]."""
    cols = "".join(f'<col style="width: {w}%">' for w in widths)
    cols = f"<colgroup>{cols}</colgroup>" if cols else ""
    head = "".join(f"<th>{_e(h)}</th>" for h in header)
    body = "".join(rows)
    return f"<table>{cols}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _metrics_section(summary: Mapping[str, Any]) -> str:
    rows = [
        f'<tr><td><code>{_e(k)}</code></td><td class="num">{_e(_number(v))}</td>'
        f"{_unit_cell(unit)}<td>{_e(meaning)}</td></tr>"
        for k, v, unit, meaning in metric_rows(summary)
    ]
    if not rows:
        return "<h2>Metrics</h2><p>The summary holds no metrics.</p>"
    return "<h2>Metrics</h2>" + _table(("key", "value", "unit", "meaning"), rows, (34, 16, 14))


def _variables_section(summary: Mapping[str, Any], columns: Mapping[str, Any]) -> str:
    variables = summary.get("variables")
    if not isinstance(variables, Mapping) or not variables:
        return ""
    stats: list[str] = []
    for v in variables.values():
        if isinstance(v, Mapping):
            stats += [s for s in v if s not in stats]
    rows = []
    for name, values in variables.items():
        meta = columns.get(name) if isinstance(columns.get(name), Mapping) else {}
        unit = meta.get("unit") if isinstance(meta.get("unit"), str) and meta["unit"] else None
        cells = (
            "".join(
                f'<td class="num">{_e(_number(values.get(s)))}</td>' if s in values else "<td></td>"
                for s in stats
            )
            if isinstance(values, Mapping)
            else ""
        )
        rows.append(f"<tr><td><code>{_e(name)}</code></td>{_unit_cell(unit)}{cells}</tr>")
    return (
        "<h2>Recorded variables</h2><p>Statistics of each recorded variable over the run; "
        "the unit is the one <code>columns.json</code> gives.</p>"
        + _table(("variable", "unit", *stats), rows)
    )


def _spectra_section(summary: Mapping[str, Any]) -> str:
    spectra = summary.get("spectra")
    if not isinstance(spectra, Mapping):
        return ""
    parts = ["<h2>Spectra</h2>"]
    welch = spectra.get("welch")
    if isinstance(welch, Mapping):
        text = ", ".join(f"{k} = {_number(v)}" for k, v in _flatten(welch))
        parts.append(f"<p>Welch settings: {_e(text)}.</p>")
    rows = []
    for group in ("bands_hz", "markers_hz"):
        entries = spectra.get(group)
        if isinstance(entries, Mapping):
            for k, v in _flatten(entries):
                value = ", ".join(map(_number, v)) if isinstance(v, list) else _number(v)
                rows.append(
                    f"<tr><td><code>{_e(group)}.{_e(k)}</code></td><td>{_e(value)}</td></tr>"
                )
    if rows:
        parts.append(_table(("frequency [Hz]", "value"), rows, (40,)))
    bands = spectra.get("band_variance")
    if isinstance(bands, Mapping):
        names: list[str] = []
        for sig in bands.values():
            for v in sig.values() if isinstance(sig, Mapping) else ():
                for b in v if isinstance(v, Mapping) else ():
                    if b != "unit" and b not in names:
                        names.append(b)
        rows = []
        for spectrum, signals in bands.items():
            for signal, v in signals.items() if isinstance(signals, Mapping) else ():
                if not isinstance(v, Mapping):
                    continue
                unit = v.get("unit") if isinstance(v.get("unit"), str) else None
                cells = "".join(f'<td class="num">{_e(_number(v.get(b)))}</td>' for b in names)
                rows.append(
                    f"<tr><td><code>{_e(spectrum)}</code></td><td><code>{_e(signal)}</code></td>"
                    f"{_unit_cell(unit)}{cells}</tr>"
                )
        if rows:
            parts.append("<p>Variance of each signal in each band (the PSD's integral):</p>")
            parts.append(_table(("spectrum", "signal", "unit", *names), rows))
    return "".join(parts) if len(parts) > 1 else ""


def _validity_section(summary: Mapping[str, Any]) -> str:
    valid, reasons = validity(summary)
    status = _e(summary.get("status"))
    if valid:
        return (
            '<div class="validity valid" id="validity" data-valid="true"><p><strong>Valid'
            f"</strong>: status {status}, no event, no validity warning.</p></div>"
        )
    items = "".join(f"<li>{_e(r)}</li>" for r in reasons)
    return (
        '<div class="validity invalid" id="validity" data-valid="false"><p><strong>Invalid'
        f"</strong> (status {status}):</p><ul>{items}</ul></div>"
    )


def _provenance_section(summary: Mapping[str, Any]) -> str:
    from orchestrator.analysis.provenance import scenario_hash

    prov = summary.get("provenance")
    prov = dict(prov) if isinstance(prov, Mapping) else {}
    scenario = summary.get("scenario")
    if "scenario_hash" not in prov and isinstance(scenario, Mapping):
        prov["scenario_hash"] = scenario_hash(scenario) + " (computed from summary.json)"
    if not prov:
        return "<h2>Provenance</h2><p>The summary records no provenance.</p>"
    rows = []
    for key, value in _flatten(prov):
        if isinstance(value, list):
            value = ", ".join(map(str, value)) if value else "none"
        elif not isinstance(value, str):
            value = _number(value)
        rows.append(f"<tr><td><code>{_e(key)}</code></td><td>{_e(value)}</td></tr>")
    return "<h2>Provenance</h2>" + _table(("entry", "value"), rows, (30,))


def figure_files(run_dir: Path) -> list[Path]:
    """The figures of a run folder: its ``*.png`` files, by name."""
    return sorted(p for p in Path(run_dir).glob("*.png") if p.is_file())


def _figures_section(run_dir: Path) -> str:
    figures = figure_files(run_dir)
    if not figures:
        return "<h2>Figures</h2><p>The run wrote no figures.</p>"
    parts = ["<h2>Figures</h2>"]
    for path in figures:
        try:
            raw = path.read_bytes()
        except OSError as exc:
            parts.append(f'<p class="damaged">{_e(path.name)}: unreadable ({_e(exc)})</p>')
            continue
        if not raw.startswith(PNG_SIGNATURE):
            parts.append(f'<p class="damaged">{_e(path.name)}: not a PNG file (not shown)</p>')
            continue
        data = base64.b64encode(raw).decode("ascii")
        parts.append(
            f'<figure><img src="data:image/png;base64,{data}" alt="{_e(path.stem)}">'
            f"<figcaption>{_e(path.name)}</figcaption></figure>"
        )
    return "".join(parts)


def _scenario_section(run_dir: Path, summary: Mapping[str, Any]) -> str:
    import yaml

    kept = Path(run_dir) / SCENARIO_FILE
    if kept.is_file():
        try:
            text = kept.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise UserError(f"{kept}: unreadable ({exc})") from None
        where = f"<code>{SCENARIO_FILE}</code> of the run folder"
    elif isinstance(summary.get("scenario"), Mapping):
        text = yaml.safe_dump(
            _plain(summary["scenario"]), sort_keys=False, default_flow_style=False, width=88
        )
        where = "the fully resolved scenario of <code>summary.json</code>"
    else:
        return "<h2>Scenario</h2><p>The summary records no scenario.</p>"
    return f"<h2>Scenario as run</h2><p>From {where}:</p><pre>{_e(text)}</pre>"


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def report_html(run_dir: str | Path) -> str:
    """The report page of the run folder ``run_dir`` (module docstring), as HTML text.

    Raises
    ------
    RunFolderError
        If ``summary.json`` (or ``columns.json``, when present) is missing, damaged or
        not a summary, naming the file.
    """
    from orchestrator.analysis.results import COLUMNS_FILE, read_columns, read_summary

    run_dir = Path(run_dir)
    summary = read_summary(run_dir)
    columns = read_columns(run_dir) if (run_dir / COLUMNS_FILE).is_file() else {}
    name = summary.get("name") or run_dir.name
    kind = summary.get("kind", "?")
    title = f"{name}: {kind} run, {summary.get('status')}"
    body = [
        f"<h1>{_e(name)}</h1>",
        f"<p>Kind <strong>{_e(kind)}</strong>, status "
        f"<strong>{_e(summary.get('status'))}</strong>; folder <code>{_e(run_dir)}</code>.</p>",
        _validity_section(summary),
        _provenance_section(summary),
        _metrics_section(summary),
        _variables_section(summary, columns),
        _spectra_section(summary),
        _figures_section(run_dir),
        _scenario_section(run_dir, summary),
    ]
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f'<meta name="generator" content="{GENERATOR}">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{_e(title)}</title><style>{_STYLE}</style></head>\n<body>\n"
        + "\n".join(b for b in body if b)
        + "\n</body></html>\n"
    )


def is_report(path: Path) -> bool:
    """Whether the file ``path`` is a report this project wrote (its generator mark)."""
    try:
        with open(path, "rb") as f:
            head = f.read(4096)
    except OSError:
        return False
    return f'<meta name="generator" content="{GENERATOR}">'.encode() in head


def report_path(run_dir: str | Path, out: str | Path | None = None, *, force: bool = False) -> Path:
    """The file the report of ``run_dir`` goes to (``out``, default ``run_dir``/
    :data:`REPORT_FILE`), checked before anything is written.

    Raises
    ------
    UserError
        ``out`` is a directory, or an existing file without ``force``, or (with
        ``force``) an existing file that is not a report of this project's.
    """
    path = Path(run_dir) / REPORT_FILE if out is None else Path(out)
    if str(out if out is not None else path).strip() == "":
        raise UserError("--out: empty path (expected the name of the report file)")
    if path.is_dir():
        raise UserError(f"{path}: is a directory (expected the name of the report file)")
    if path.exists() or path.is_symlink():
        if not force:
            raise UserError(f"{path}: exists (use --force to replace it)")
        if not is_report(path) or path.is_symlink():
            raise UserError(
                f"{path}: exists and is not an awe-cosim report, so --force does not "
                "replace it; choose another --out or remove it yourself"
            )
    return path


def write_report(
    run_dir: str | Path, out: str | Path | None = None, *, force: bool = False
) -> Path:
    """Write the report page of the run folder ``run_dir`` (:func:`report_html`) to
    ``out`` (default ``run_dir``/:data:`REPORT_FILE`), atomically; return its path.

    An existing file is replaced only with ``force`` and only when it is a report
    (:func:`report_path`); the folder of ``out`` is created if missing.

    Raises
    ------
    UserError
        The path is refused (:func:`report_path`) or cannot be written; a
        :class:`~orchestrator.errors.RunFolderError` when the run folder is damaged.
    """
    from orchestrator.analysis.results import write_text

    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        what = "is not a directory" if run_dir.exists() else "does not exist"
        raise UserError(f"{run_dir}: the run folder {what} (expected a run's output folder)")
    path = report_path(run_dir, out, force=force)
    page = report_html(run_dir)  # (reads everything before anything is written)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_text(path, page)
    except OSError as exc:
        raise UserError(f"{path}: cannot write the report ({exc.strerror or exc})") from None
    return path


__all__ = [
    "GENERATOR",
    "REPORT_FILE",
    "SCENARIO_FILE",
    "figure_files",
    "is_report",
    "metric_rows",
    "report_html",
    "report_path",
    "validity",
    "write_report",
]
