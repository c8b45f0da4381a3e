"""Comparison of runs: their summaries side by side with absolute and relative differences.

A summary (``summary.json``) is flattened to dotted keys (``spectra.welch.nperseg``,
``spectra.band_variance.tether_force_spectrum.tether_force_N.trajectory``); every
numeric entry is a row, the resolved scenario's entries only where the runs differ (what
was changed between them). The first run is the reference: for every other run ``B``
the table has ``B - ref`` and ``(B - ref)/abs(ref)`` (NaN where the reference is zero or
a value is missing).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

#: Summary entries that are not results (kept out of the comparison's rows).
SKIPPED = ("scenario", "traceback", "case_key")


def flatten(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}}`` -> ``{"a.b": 1}`` (lists of scalars kept as they are)."""
    out: dict[str, Any] = {}
    for k, v in data.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, f"{key}."))
        else:
            out[key] = v
    return out


def _number(v: Any) -> float | None:
    if isinstance(v, bool) or not isinstance(v, int | float):
        return None
    return float(v)


def unit_of_key(key: str) -> str:
    """The unit of a summary key (``tether_force_mean_kN`` -> kN, ``f_traj_hz`` -> Hz,
    ``eta_m_per_kN`` -> m/kN: :func:`orchestrator.analysis.vocabulary.key_unit`), or
    ``-`` (dimensionless or not known)."""
    from orchestrator.analysis.vocabulary import key_unit

    return key_unit(key) or "-"


def compare_summaries(
    summaries: Sequence[Mapping[str, Any]],
    labels: Sequence[str],
    *,
    keys: Sequence[str] | None = None,
) -> Any:
    """A pandas DataFrame comparing ``summaries`` (the first is the reference).

    Index: the flattened summary keys (``keys``: only these, in this order); columns:
    ``unit``, one per run (``labels``), then per other run ``B``: ``B - <ref>`` and
    ``(B - <ref>)/abs(<ref>)``. Rows: the numeric results of any run, and the scenario
    entries that differ between the runs (as text).
    """
    import pandas as pd

    if len(summaries) != len(labels):
        raise ValueError("one label per summary")
    if len(set(labels)) != len(labels):
        raise ValueError(f"the run labels must differ: {list(labels)}")
    flat = [flatten({k: v for k, v in s.items() if k not in SKIPPED}) for s in summaries]
    scen = [flatten(s.get("scenario") or {}, "scenario.") for s in summaries]
    rows: list[str] = []
    for f in flat:
        rows += [k for k, v in f.items() if _number(v) is not None and k not in rows]
    differing = []
    for k in dict.fromkeys(k for s in scen for k in s):
        values = [repr(s.get(k)) for s in scen]
        if len(set(values)) > 1:
            differing.append(k)
    if keys is not None:
        unknown = [k for k in keys if k not in rows and k not in differing]
        if unknown:
            raise KeyError(f"not in any summary: {', '.join(unknown)}")
        rows, differing = [k for k in keys if k in rows], [k for k in keys if k in differing]
    ref = labels[0]
    table: dict[str, list[Any]] = {"unit": [unit_of_key(k) for k in rows]}
    values = [[_number(f.get(k)) for k in rows] for f in flat]
    for label, vals in zip(labels, values, strict=True):
        table[label] = [math.nan if v is None else v for v in vals]
    for label, vals in zip(labels[1:], values[1:], strict=True):
        diff, rel = [], []
        for a, b in zip(values[0], vals, strict=True):
            d = math.nan if a is None or b is None else b - a
            diff.append(d)
            rel.append(d / abs(a) if a not in (None, 0.0) and not math.isnan(d) else math.nan)
        table[f"{label} - {ref}"] = diff
        table[f"({label} - {ref})/abs({ref})"] = rel
    frame = pd.DataFrame(table, index=pd.Index(rows, name="key"))
    if differing:
        extra = pd.DataFrame(
            {
                "unit": ["" for _ in differing],
                **{lab: [s.get(k) for k in differing] for lab, s in zip(labels, scen, strict=True)},
            },
            index=pd.Index(differing, name="key"),
        )
        frame = pd.concat([frame.astype(object), extra]) if len(frame) else extra
    return frame


__all__ = ["SKIPPED", "compare_summaries", "flatten", "unit_of_key"]
