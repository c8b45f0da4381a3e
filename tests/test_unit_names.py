"""No unit is spelled outside its adapter: the orchestrator asks the units' specs.

An AST check of every module of ``orchestrator/`` but ``orchestrator/units/`` (the adapter
layer, where each unit's spec lives): no string constant (docstrings aside) is the name of
a registered unit (``kite``, ``platform`` ...) or the name of one of its ports
(``exit_point.x``, ``winch.phase`` ...). The names come from the registry itself
(:func:`orchestrator.units.registry.unit_registry`), so a unit added later is held too.

The check is fail-closed with an explicit allowlist, :data:`ALLOWED`, of the occurrences
that remain, each (file, name) with its exact count and why it is there: a new
occurrence fails, and so does an entry whose count is larger than what the file has (the
list only shrinks). The tests at the end plant violations in a fake tree.
"""

from __future__ import annotations

import ast
from collections import Counter
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: The folder whose modules the check scans, and the adapter layer it leaves out.
SCANNED = "orchestrator"
ADAPTERS = "orchestrator/units"

#: Remaining (file, name) -> (count, reason). Shrink it: each entry removed is a place
#: that asks the registry.
ALLOWED: dict[tuple[str, str], tuple[int, str]] = {
    # the run kind "platform" (the platform runner: kind: platform), a vocabulary of the
    # scenario kinds (onshore, platform, coupled, system) that shares the word
    ("orchestrator/analysis/vocabulary.py", "platform"): (1, "run kind"),
    ("orchestrator/cli/platform.py", "platform"): (1, "the command awe-cosim platform"),
    ("orchestrator/runs/figures.py", "platform"): (5, "run kind"),
    ("orchestrator/runs/platform.py", "platform"): (1, "run kind"),
    ("orchestrator/runs/registry.py", "platform"): (2, "run kind -> runner"),
    # the operating system's name in a run's provenance (platform.platform())
    ("orchestrator/analysis/provenance.py", "platform"): (1, "the OS platform key"),
    # the coupled scenario (kind: coupled) is the kite and the platform by definition:
    # its sections, units and kinds
    ("orchestrator/scenario/model.py", "kite"): (1, "coupled scenario sections"),
    ("orchestrator/scenario/model.py", "platform"): (5, "coupled scenario sections; run kind"),
    ("orchestrator/studies/reproduce.py", "kite"): (1, "coupled scenario section"),
    ("orchestrator/studies/reproduce.py", "platform"): (1, "coupled scenario section"),
    # being rewritten by another change (the platform's native FMU)
    ("orchestrator/interop/native_build.py", "platform"): (1, "native platform FMU"),
}


def _docstrings(tree: ast.AST) -> set[int]:
    """ids of the docstring nodes of a module and its classes and functions."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                out.add(id(body[0].value))
    return out


def spelled_names(root: Path, names: set[str], scanned: str, adapters: str) -> Counter:
    """(file, name) -> how often a string constant of a module under ``root/scanned``
    (not under ``root/adapters``, docstrings aside) is one of ``names``."""
    found: Counter = Counter()
    for path in sorted((root / scanned).rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        if rel.startswith(adapters + "/"):
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=rel)
        skip = _docstrings(tree)
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Constant)
                and isinstance(node.value, str)
                and node.value in names
                and id(node) not in skip
            ):
                found[(rel, node.value)] += 1
    return found


def contract_problems(found: Counter, allowed: dict[tuple[str, str], tuple[int, str]]) -> list:
    """What breaks the contract: occurrences beyond the allowlist, and allowlist entries
    beyond the occurrences (to be shrunk)."""
    problems = []
    for key, n in sorted(found.items()):
        limit = allowed.get(key, (0, ""))[0]
        if n > limit:
            problems.append(f"{key[0]}: {key[1]!r} spelled {n} times (allowed {limit})")
    for key, (limit, _) in sorted(allowed.items()):
        if found.get(key, 0) < limit:
            problems.append(
                f"{key[0]}: {key[1]!r} allowed {limit} times, spelled {found.get(key, 0)}: "
                "shrink ALLOWED"
            )
    return problems


def registered_names() -> set[str]:
    """Every registered unit's name and port names."""
    from orchestrator.units.registry import unit_registry

    names: set[str] = set()
    for spec in unit_registry().values():
        names.add(spec.name)
        names.update(spec.port_names)
    return names


def test_no_unit_name_or_port_is_spelled_outside_the_units():
    names = registered_names()
    assert {"kite", "platform", "winch", "mooring", "exit_point.x", "winch.phase"} <= names
    found = spelled_names(ROOT, names, SCANNED, ADAPTERS)
    assert not contract_problems(found, ALLOWED)


# ------------------------------------------------------------------ tests of the test
def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        path = tmp_path / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return tmp_path


NAMES = {"kite", "exit_point.x"}


@pytest.mark.parametrize(
    "source",
    [
        'UNIT = "kite"\n',
        'def f(u):\n    return u.builtin == "kite"\n',
        'CONN = ("exit_point.x", 1)\n',
        'def f(s):\n    """Doc."""\n    return getattr(s, "kite")\n',
    ],
)
def test_check_reports_a_planted_name(tmp_path, source):
    root = _tree(tmp_path, {"orchestrator/runs/leak.py": source})
    found = spelled_names(root, NAMES, SCANNED, ADAPTERS)
    assert sum(found.values()) == 1
    assert contract_problems(found, {})


def test_check_leaves_docstrings_fstrings_and_the_adapters(tmp_path):
    root = _tree(
        tmp_path,
        {
            "orchestrator/runs/ok.py": '"""kite"""\n\ndef f(n):\n    """kite"""\n'
            '    return f"units.kite.{n}", "kite_path.png", "kites"\n',
            "orchestrator/units/kite.py": 'NAME = "kite"\nPORT = "exit_point.x"\n',
        },
    )
    assert not spelled_names(root, NAMES, SCANNED, ADAPTERS)


def test_allowlist_is_exact(tmp_path):
    root = _tree(tmp_path, {"orchestrator/runs/a.py": 'A = "kite"\nB = "kite"\n'})
    found = spelled_names(root, NAMES, SCANNED, ADAPTERS)
    key = ("orchestrator/runs/a.py", "kite")
    assert not contract_problems(found, {key: (2, "")})
    assert contract_problems(found, {key: (1, "")})  # one more than allowed
    assert contract_problems(found, {key: (3, "")})  # a stale entry: shrink it
    assert contract_problems(found, {**{key: (2, "")}, ("x.py", "kite"): (1, "")})
