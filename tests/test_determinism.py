"""The same scenario gives the same bits whether numba compiles the kernels in this
process (an empty cache) or loads them from its cache, and no kernel lets LLVM reorder
floating-point sums (``fastmath``), which made the two differ."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_RUN = """
import hashlib, sys
import numpy as np
from orchestrator.runs.coupled import simulate_coupled
from orchestrator.scenario.model import load_scenario
sc = load_scenario(sys.argv[1], ["simulation.duration_s=20", "coupling.backend=inprocess",
                                 "output.interval_s=0.05"])
data = np.ascontiguousarray(simulate_coupled(sc)["data"])
print(hashlib.sha256(data.tobytes()).hexdigest(), data.shape)
"""


def test_a_run_is_the_same_compiled_cold_or_loaded_from_the_cache(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    scenario = str(ROOT / "scenarios" / "wave_a_L900.yaml")
    digests = []
    for _ in range(2):  # the first compiles into the empty cache, the second loads it
        res = subprocess.run(
            [sys.executable, "-c", _RUN, scenario],
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert res.returncode == 0, res.stderr[-2000:]
        digests.append(res.stdout.split()[0])
    assert any((tmp_path / "numba").rglob("*.nbi")), "nothing was cached"
    assert digests[0] == digests[1]


def _fastmath_calls(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [
        f"{path.name}:{node.lineno}"
        for node in ast.walk(tree)
        if isinstance(node, ast.Call) and any(k.arg == "fastmath" for k in node.keywords)
    ]


def test_no_kernel_is_compiled_with_fastmath(tmp_path):
    found = [
        hit
        for package in ("kite_unit", "platform_unit")
        for path in sorted((ROOT / package).rglob("*.py"))
        for hit in _fastmath_calls(path)
    ]
    assert found == []
    planted = tmp_path / "k.py"
    planted.write_text(
        "from numba import njit\n@njit(cache=True, fastmath=True)\ndef f(x):\n    return x\n"
    )
    assert len(_fastmath_calls(planted)) == 1
