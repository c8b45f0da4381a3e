"""The tutorials (docs/tutorials/*.py, jupytext scripts) run as a user runs them, with
their parameters cell shortened: a fresh interpreter at the repository's root."""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TUTORIALS = sorted((ROOT / "docs" / "tutorials").glob("*.py"))
#: Shortened parameters of each tutorial (the rest of its parameters cell unchanged).
QUICK = {
    "onshore_flight.py": {"figure_eights": 3},
    "coupled_wave_a.py": {"figure_eights": 2},
    "pumping_offshore.py": {"duration_s": 260.0},
}
_PARAMETERS = re.compile(r'^# %% tags=\["parameters"\]\n(?P<body>.*?)(?=^# %%)', re.M | re.S)


def with_parameters(text: str, values: dict[str, object]) -> str:
    """The script with the assignments of its parameters cell replaced by ``values``
    (every key must be assigned there)."""
    m = _PARAMETERS.search(text)
    assert m, "no parameters cell"
    body = m.group("body")
    assigned = {
        t.id for node in ast.parse(body).body if isinstance(node, ast.Assign) for t in node.targets
    }
    missing = set(values) - assigned
    assert not missing, f"not parameters of the tutorial: {missing}"
    body += "".join(f"{k} = {v!r}\n" for k, v in values.items())
    return text[: m.start("body")] + body + text[m.end("body") :]


def test_every_tutorial_has_quick_parameters():
    assert {p.name for p in TUTORIALS} == set(QUICK)


def test_parameters_cell_is_found_and_checked():
    text = '# %% tags=["parameters"]\nn = 10  # steps\n\n# %%\nprint(n)\n'
    assert "n = 3\n# %%" in with_parameters(text, {"n": 3})
    with pytest.raises(AssertionError, match="not parameters"):
        with_parameters(text, {"m": 3})


@pytest.mark.parametrize("path", TUTORIALS, ids=lambda p: p.stem)
def test_tutorial_runs(path: Path, tmp_path):
    values = {**QUICK[path.name], "out": str(tmp_path / "run")}
    script = tmp_path / path.name
    script.write_text(with_parameters(path.read_text(encoding="utf-8"), values), encoding="utf-8")
    env = {**os.environ, "MPLBACKEND": "Agg"}
    res = subprocess.run(
        [sys.executable, str(script)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    statuses = re.findall(r"status (\w+)", res.stdout)
    assert statuses and set(statuses) == {"ok"}, res.stdout
