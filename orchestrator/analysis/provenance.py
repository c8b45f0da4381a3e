"""Provenance of a run: what made it, recorded in its ``summary.json`` and on its figures.

``summary["provenance"]`` (:func:`provenance`) holds the package version, the git commit
of the source tree when the package runs from a git checkout (``null`` otherwise), the
command line, the scenario file and its overrides, the scenario's own name, the UTC
time the run started and the environment that computed it (:func:`environment`: the
versions of Python and of the numerical libraries, the BLAS numpy was built with, the
operating system and the CPU), so that two runs that differ in their last digits can be
traced to a different install or machine. The run's name (``summary["name"]``, the
progress bar, the plot titles) is the scenario's name followed by its overrides
(:func:`run_name`), unless the user gives one (``awe-cosim run --name``).
:func:`provenance_text` is the one-line form drawn at the foot of every figure a run
writes (:func:`figure_footer`). :func:`scenario_hash` identifies the fully resolved
scenario a run computed (``provenance["scenario_hash"]``): two runs with the same hash ran
the same scenario, whatever file and overrides it came from.
"""

from __future__ import annotations

import contextlib
import datetime
import hashlib
import platform
import shlex
import subprocess
import sys
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

#: Longest run name made from the overrides [characters]; a longer one is shortened to
#: the scenario's name and a hash of the overrides.
MAX_NAME_CHARS = 80

_FOOTER: list[str | None] = []  # the footers of the open figure_footer blocks (a stack)
_COMMIT: list[str | None] = []  # the source tree's commit, looked up once per process

#: The libraries whose versions a run records (those that compute or write its numbers):
#: always the first four, the others when the process has imported them.
RECORDED_PACKAGES = (
    "numpy",
    "scipy",
    "numba",
    "llvmlite",
    "pyarrow",
    "matplotlib",
    "fmpy",
    "pythonfmu",
    "capytaine",
    "moorpy",
)
_ALWAYS_RECORDED = 4


def git_commit(root: Path | None = None) -> str | None:
    """The commit of the git checkout the package runs from (with ``+dirty`` when the
    tracked files differ from it), or None outside a checkout or without git."""
    if root is None and _COMMIT:
        return _COMMIT[0]
    here = root or Path(__file__).resolve().parents[2]
    commit = None
    try:
        top = _git(here, "rev-parse", "--show-toplevel")
        if top is not None and Path(top).resolve() == here.resolve():
            commit = _git(here, "rev-parse", "HEAD")
            if commit is not None and _git(here, "status", "--porcelain", "-uno"):
                commit += "+dirty"
    except OSError:
        commit = None
    if root is None:
        _COMMIT.append(commit)
    return commit


def _git(cwd: Path, *args: str) -> str | None:
    try:
        res = subprocess.run(
            ["git", *args], cwd=cwd, capture_output=True, text=True, timeout=10, check=False
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return res.stdout.strip() if res.returncode == 0 else None


def environment() -> dict[str, Any]:
    """What computed a run: ``python``, ``platform`` (operating system), ``machine``
    (``x86_64`` ...), ``cpu`` (the model name the kernel reports, None where it does not),
    ``packages`` (the versions of :data:`RECORDED_PACKAGES`: numpy, scipy, numba and
    llvmlite always, the others when imported by then) and ``blas`` (the BLAS library
    numpy was built with, as numpy reports it)."""
    from importlib import metadata

    packages: dict[str, str] = {}
    for i, name in enumerate(RECORDED_PACKAGES):
        version = getattr(sys.modules.get(name), "__version__", None)
        if not isinstance(version, str) and i < _ALWAYS_RECORDED:
            try:
                version = metadata.version(name)
            except metadata.PackageNotFoundError:
                version = None
        if isinstance(version, str):
            packages[name] = version
    return {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "machine": platform.machine(),
        "cpu": _cpu_model(),
        "packages": packages,
        "blas": _numpy_blas(),
    }


def _cpu_model() -> str | None:
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            for line in f:
                if line.startswith(("model name", "Model", "cpu model")):
                    return line.partition(":")[2].strip() or None
    except OSError:
        pass
    return platform.processor() or None


def _numpy_blas() -> str | None:
    try:
        import numpy as np

        config = np.show_config(mode="dicts")
        blas = config["Build Dependencies"]["blas"]
        return f"{blas.get('name', '?')} {blas.get('version', '?')}".strip()
    except Exception:  # older numpy: no dict mode; the versions above still say enough
        return None


def normalise_override(text: str) -> str:
    """``--set`` text as ``key=value`` without the spaces around the key."""
    key, _, value = text.partition("=")
    return f"{key.strip()}={value.strip()}"


def run_name(scenario_name: str, overrides: Sequence[str] = (), name: str | None = None) -> str:
    """The run's name: ``name`` if given, else the scenario's name with each override
    appended (``wave_b_L900+kite.tether_length_m=1100+planner.name=frequency_targeting``);
    above :data:`MAX_NAME_CHARS` characters, the scenario's name and the first 8 hex
    digits of the overrides' SHA-256 (``wave_b_L900+3f2a9c01``)."""
    if name:
        return name
    parts = [normalise_override(o) for o in overrides]
    full = "+".join([scenario_name, *parts])
    if len(full) <= MAX_NAME_CHARS:
        return full
    digest = hashlib.sha256("\n".join(parts).encode("utf-8")).hexdigest()[:8]
    return f"{scenario_name}+{digest}"


def provenance(
    *,
    scenario_name: str,
    overrides: Sequence[str] = (),
    source: str | None = None,
    argv: Sequence[str] | None = None,
) -> dict[str, Any]:
    """The provenance record of a run started now (module docstring)."""
    from orchestrator import __version__

    args = [str(a) for a in (sys.argv if argv is None else argv)]
    if args:
        args[0] = Path(args[0]).name
    return {
        "package": "offshore-awe-cosim",
        "version": __version__,
        "git_commit": git_commit(),
        "command": shlex.join(args),
        "scenario_file": source,
        "scenario_name": scenario_name,
        "overrides": [normalise_override(o) for o in overrides],
        "python": sys.version.split()[0],
        "environment": environment(),
        "started_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
    }


#: Hexadecimal digits of :func:`scenario_hash`.
SCENARIO_HASH_DIGITS = 16


def _plain_json(value: Any) -> Any:
    """``value`` as ``summary.json`` stores it (tuples as lists, non-finite numbers as
    None), so a scenario hashes alike before it is written and after it is read back."""
    import math

    if isinstance(value, Mapping):
        return {str(k): _plain_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain_json(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return str(value)


def scenario_hash(scenario: Mapping[str, Any]) -> str:
    """The SHA-256 (first :data:`SCENARIO_HASH_DIGITS` hex digits) of a fully resolved
    scenario (``summary["scenario"]``), over its canonical JSON (sorted keys, the values
    as ``summary.json`` stores them)."""
    import json

    text = json.dumps(_plain_json(scenario), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:SCENARIO_HASH_DIGITS]


def provenance_text(summary: Mapping[str, Any]) -> str:
    """One line that traces a figure to its run: name, package version, commit, time
    (``wave_b_L900+kite.tether_length_m=1100 | offshore-awe-cosim 0.1.0, git 1a2b3c4d |
    2026-12-16T05:30:00Z``); empty without provenance."""
    prov = summary.get("provenance")
    if not isinstance(prov, Mapping):
        return ""
    version = f"{prov.get('package', 'offshore-awe-cosim')} {prov.get('version', '?')}"
    commit = prov.get("git_commit")
    if commit:
        version += f", git {commit[:8]}{'+dirty' if commit.endswith('+dirty') else ''}"
    parts = [str(summary.get("name", "")), version, str(prov.get("started_utc", ""))]
    return " | ".join(p for p in parts if p)


@contextlib.contextmanager
def figure_footer(text: str | None) -> Iterator[None]:
    """Within the block, :func:`current_footer` is ``text`` (the figures of a run draw it)."""
    _FOOTER.append(text or None)
    try:
        yield
    finally:
        _FOOTER.pop()


def current_footer() -> str | None:
    """The footer text of the figures being written (None: no footer)."""
    return _FOOTER[-1] if _FOOTER else None


__all__ = [
    "current_footer",
    "environment",
    "figure_footer",
    "git_commit",
    "normalise_override",
    "provenance",
    "provenance_text",
    "run_name",
    "scenario_hash",
]
