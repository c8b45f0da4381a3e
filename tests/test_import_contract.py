"""Import contract of the packages.

1. The import-linter contracts of ``pyproject.toml`` ([tool.importlinter]), one test each:
   (a) the physics packages import neither ``orchestrator`` nor an FMI library, and the
   kite and platform units are independent; (b) the master imports no physics package and
   no orchestrator layer but ``orchestrator.errors``; (c) library code never imports
   ``orchestrator.cli``; (d) the layers cli > api > studies > runs > interop > units |
   analysis | scenario > master > errors (and, said once more on its own, no interop
   module imports a runner).
2. No work at import time: an AST check of the top level (and class bodies) of every module
   of kite_unit, platform_unit, orchestrator and fmus. Only definitions, imports, constant
   assignments, record definitions, pure expressions and the calls of :data:`ALLOWED_CALLS`
   / :data:`ALLOWED_DECORATORS` may run when a module is imported.
3. Tests of the tests: each contract is broken by a violating module in a fake package
   tree, and the AST check reports a backend switch, a registering decorator and the like.
"""

from __future__ import annotations

import ast
import builtins
import functools
import os
import subprocess
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

import pytest
from importlinter.api import read_configuration

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = ROOT / "pyproject.toml"
SCANNED_PACKAGES = ("kite_unit", "platform_unit", "orchestrator", "fmus")

CONFIG = read_configuration(str(PYPROJECT))
CONTRACT_IDS = [c["id"] for c in CONFIG["contracts_options"]]


# --------------------------------------------------------------------------------------
# 1. import-linter contracts
# --------------------------------------------------------------------------------------


def lint_imports(config: Path, cwd: Path, contract: str | None = None):
    """Run ``lint-imports`` on ``config`` from ``cwd`` (whose packages come first on the
    path) in a fresh interpreter, without a cache; ``contract``: only that contract id."""
    args = [str(config), "--no-cache", "--no-logo"]
    if contract:
        args += ["--contract", contract]
    code = "import sys; from importlinter.cli import lint_imports_command as c; c(sys.argv[1:])"
    env = {**os.environ, "PYTHONPATH": str(cwd)}
    return subprocess.run(
        [sys.executable, "-c", code, *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.parametrize("contract", CONTRACT_IDS)
def test_import_contract(contract):
    """The project keeps each contract."""
    result = lint_imports(PYPROJECT, ROOT, contract)
    assert result.returncode == 0, result.stdout + result.stderr


def _contract_modules(options: dict) -> set[str]:
    """The modules of the root packages that a contract names."""
    names: set[str] = set()
    for key in ("source_modules", "forbidden_modules", "modules", "layers"):
        for entry in options.get(key, ()):
            for part in entry.replace(":", "|").split("|"):
                names.add(part.strip().strip("()"))
    roots = set(CONFIG["session_options"]["root_packages"])
    return {n for n in names if n.split(".")[0] in roots}


def _fake_tree(root: Path) -> None:
    """Empty packages for every module the contracts name, under ``root``."""
    for contract in CONFIG["contracts_options"]:
        for name in _contract_modules(contract):
            parts = name.split(".")
            for i in range(1, len(parts) + 1):
                package = root.joinpath(*parts[:i])
                package.mkdir(exist_ok=True)
                (package / "__init__.py").touch()
    (root / "pyproject.toml").write_text(PYPROJECT.read_text())


#: (contract id, violating module, its source): each must break that contract.
VIOLATIONS = [
    ("physics", "kite_unit.leak", "import fmpy\n"),
    ("physics", "platform_unit.leak", "import pythonfmu\n"),
    ("physics", "kite_unit.leak", "def f():\n    from orchestrator import errors\n"),
    ("physics-apart", "platform_unit.leak", "import kite_unit\n"),
    ("master", "orchestrator.master.leak", "import platform_unit\n"),
    ("master", "orchestrator.master.leak", "def f():\n    import orchestrator.units\n"),
    ("master", "orchestrator.master.leak", "import orchestrator.scenario\n"),
    ("cli", "orchestrator.analysis.leak", "def f():\n    import orchestrator.cli\n"),
    ("cli", "orchestrator.errors.leak", "import orchestrator.cli\n"),
    ("layers", "orchestrator.scenario.leak", "import orchestrator.runs\n"),
    ("layers", "orchestrator.units.leak", "import orchestrator.analysis\n"),
    ("layers", "orchestrator.runs.leak", "import orchestrator.studies\n"),
    ("layers", "orchestrator.errors.leak", "import orchestrator.master\n"),
    ("layers", "orchestrator.interop.leak", "import orchestrator.runs\n"),
    ("interop-runs", "orchestrator.interop.leak", "import orchestrator.runs.coupled\n"),
    ("interop-runs", "orchestrator.interop.leak", "def f():\n    import orchestrator.runs\n"),
]


def test_contracts_hold_on_the_empty_fake_tree(tmp_path):
    """The fake tree of the tests below keeps every contract (no violation by itself)."""
    _fake_tree(tmp_path)
    result = lint_imports(tmp_path / "pyproject.toml", tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr


def test_every_contract_has_a_violation_case():
    assert {case[0] for case in VIOLATIONS} == set(CONTRACT_IDS)


@pytest.mark.parametrize(("contract", "module", "source"), VIOLATIONS)
def test_contract_catches_violation(tmp_path, contract, module, source):
    _fake_tree(tmp_path)
    tmp_path.joinpath(*module.split(".")).with_suffix(".py").write_text(source)
    result = lint_imports(tmp_path / "pyproject.toml", tmp_path, contract)
    assert result.returncode != 0
    assert "BROKEN" in result.stdout, result.stdout + result.stderr
    assert module in result.stdout, result.stdout


# --------------------------------------------------------------------------------------
# 2. no work at import time
# --------------------------------------------------------------------------------------

#: Calls that may run at import (qualified names as imported; ``X()`` a call's result).
ALLOWED_CALLS = {
    # builtins: constructors and functions over constants
    *("tuple", "list", "dict", "set", "frozenset", "object", "int", "float", "str"),
    *("len", "range", "zip", "enumerate", "sorted", "slice"),
    "logging.getLogger",
    *("typing.TypeVar", "typing.NewType", "typing.NamedTuple", "typing.cast"),
    "collections.namedtuple",
    "dataclasses.field",
    "re.compile",
    # arrays of constants
    *(f"numpy.{f}" for f in ("array", "zeros", "ones", "arange", "linspace", "geomspace")),
    "numpy.eye",
    # a path value; Path(__file__).resolve(): the module's own location (nothing is read
    # or tested; .exists(), .is_file(), .iterdir(), open() are not allowed)
    "pathlib.Path",
    "pathlib.Path(__file__).resolve",
    # LLVM type objects of the master's compiled FMI calls (values, no compilation)
    *("llvmlite.ir.IntType", "llvmlite.ir.DoubleType", "llvmlite.ir.FunctionType"),
    "llvmlite.ir.IntType().as_pointer",
    # numba signatures and ctypes prototypes of the native (C-callable) FMI entry points
    "numba.types.*",
    "ctypes.CFUNCTYPE",
    # project helpers that only build constants
    "kite_unit.parameters.param",  # a dataclasses.field with the metadata convention
    "platform_unit.parameters.param",  # the same for the platform records
    "kite_unit.ports.output_port",  # port name and unit of an output column (strings)
    "platform_unit.ports._recorded",  # a Port record with its column name
    "orchestrator.units.builtin._table",  # variable table of a slave class from its ports
    "orchestrator.runs.platform._columns",  # a platform run's columns from the port tables
    "orchestrator.master.schemes.option_field",  # a scenario field of a scheme's option
}
#: Decorators that may run at import: they wrap or compile lazily and register nothing.
ALLOWED_DECORATORS = {
    "property",
    "staticmethod",
    "classmethod",
    "abc.abstractmethod",
    "dataclasses.dataclass",
    "functools.cache",
    "functools.lru_cache",
    "functools.cached_property",
    "typing.overload",
    "contextlib.contextmanager",
    # numba: compiled at the first call (or from its cache), not at decoration
    "numba.njit",
    "numba.cfunc",
    "numba.extending.intrinsic",
}
#: Methods that only read their receiver: a constant of this or another project module, a
#: literal or a comprehension variable.
PURE_METHODS = {"keys", "values", "items", "index", "count", "get", "copy"}
PURE_METHODS |= {"join", "format", "split", "strip", "startswith", "endswith", "upper", "lower"}
PURE_METHODS |= {"replace"}
#: Also allowed (consistency assertions on constants, which cost nothing): ``assert`` and
#: ``if <pure test>: raise <builtin exception>(...)``, e.g. kite_unit.dynamics' check of
#: the KiteConstants field count; ``if TYPE_CHECKING:`` and ``if __name__ == "__main__":``
#: blocks (they do not run at import); a try of imports that falls back on ImportError.

#: Known import-time work in modules being edited by others (path -> (the exact violations
#: without line numbers, what to change)). Such a module's test is an expected failure
#: while it has exactly these violations; it fails on any other and once they are gone
#: (then remove the entry).
PENDING: dict[str, tuple[set[str], str]] = {}


@dataclass(frozen=True)
class Violation:
    path: str
    line: int
    what: str

    def __str__(self) -> str:
        return f"{self.path}:{self.line}: {self.what}"


def _module_name(path: Path) -> str:
    parts = path.with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_name(node: ast.expr, *names: str) -> bool:
    if isinstance(node, ast.Name):
        return node.id in names
    return isinstance(node, ast.Attribute) and node.attr in names


class Project:
    """What the check needs to know across modules: the names each module imports (to
    follow re-exports) and the record types (dataclasses and named tuples) it defines."""

    def __init__(self, sources: dict[str, tuple[str, str]]):
        self.sources = sources  # module name -> (path, source)
        self.trees = {m: (p, _parse(s, p)) for m, (p, s) in sources.items()}
        self.imports = {m: _imports(tree.body, m) for m, (_, tree) in self.trees.items()}
        self.records: set[str] = set()
        for module, (_, tree) in self.trees.items():
            self.records |= _records(tree.body, module, self.imports[module])
        self.records = {self.canonical(r) for r in self.records}
        self.constants = {
            f"{m}.{name}" for m, (_, tree) in self.trees.items() for name in _assigned(tree.body)
        }

    @classmethod
    def scan(cls, root: Path = ROOT) -> Project:
        sources = {}
        for package in SCANNED_PACKAGES:
            for path in sorted((root / package).rglob("*.py")):
                rel = path.relative_to(root)
                sources[_module_name(rel)] = (rel.as_posix(), path.read_text())
        return cls(sources)

    def canonical(self, name: str) -> str:
        """``name`` with re-exports followed (``kite_unit.unit.output_port`` ->
        ``kite_unit.ports.output_port`` when unit imports it from ports)."""
        for _ in range(10):
            parts = name.split(".")
            for i in range(len(parts) - 1, 0, -1):
                module = ".".join(parts[:i])
                target = self.imports.get(module, {}).get(parts[i])
                if target:
                    name = ".".join([target, *parts[i + 1 :]])
                    break
            else:
                return name
        return name

    def violations(self, module: str) -> list[Violation]:
        path, tree = self.trees[module]
        return ModuleCheck(self, module, path, tree).run()


@functools.cache
def _parse(source: str, path: str) -> ast.Module:
    return ast.parse(source, path)


def _imports(body: list[ast.stmt], module: str) -> dict[str, str]:
    """Name -> qualified name of what the top level imports (also under if/try)."""
    names: dict[str, str] = {}
    for node in body:
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.asname:
                    names[alias.asname] = alias.name
                else:
                    top = alias.name.split(".")[0]
                    names[top] = top
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                package = module.split(".")[: -node.level] if node.level else []
                base = ".".join([*package, *([base] if base else [])])
            for alias in node.names:
                if alias.name != "*":
                    names[alias.asname or alias.name] = f"{base}.{alias.name}"
        elif isinstance(node, ast.If | ast.Try):
            nested = list(node.body) + list(getattr(node, "orelse", []))
            for handler in getattr(node, "handlers", []):
                nested += handler.body
            names.update(_imports(nested, module))
    return names


def _assigned(body: list[ast.stmt]) -> set[str]:
    """The names the top level assigns (its constants)."""
    names = set()
    for node in body:
        targets = node.targets if isinstance(node, ast.Assign) else []
        if isinstance(node, ast.AnnAssign):
            targets = [node.target]
        for target in targets:
            names |= {n.id for n in ast.walk(target) if isinstance(n, ast.Name)}
    return names


def _records(body: list[ast.stmt], module: str, imports: dict[str, str]) -> set[str]:
    """Qualified names of the dataclasses and named tuples defined at the top level."""

    def qual(node: ast.expr) -> str:
        if isinstance(node, ast.Call):
            node = node.func
        if isinstance(node, ast.Name):
            return imports.get(node.id, node.id)
        if isinstance(node, ast.Attribute):
            return f"{qual(node.value)}.{node.attr}"
        return ""

    found = set()
    for node in body:
        if isinstance(node, ast.ClassDef):
            decorated = any(qual(d) == "dataclasses.dataclass" for d in node.decorator_list)
            named_tuple = any(qual(b) == "typing.NamedTuple" for b in node.bases)
            if decorated or named_tuple:
                found.add(f"{module}.{node.name}")
        elif isinstance(node, ast.Assign) and isinstance(node.value, ast.Call):
            if qual(node.value) in ("collections.namedtuple", "typing.NamedTuple"):
                found |= {f"{module}.{t.id}" for t in node.targets if isinstance(t, ast.Name)}
    return found


class ModuleCheck:
    """The import-time work of one module."""

    def __init__(self, project: Project, module: str, path: str, tree: ast.Module):
        self.project, self.module, self.path, self.tree = project, module, path, tree
        self.imports = project.imports[module]
        self.defined = {
            n.name
            for n in tree.body
            if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef)
        }
        self.lazy_annotations = any(
            isinstance(n, ast.ImportFrom)
            and n.module == "__future__"
            and any(a.name == "annotations" for a in n.names)
            for n in tree.body
        )
        self.found: list[Violation] = []

    def run(self) -> list[Violation]:
        self.statements(self.tree.body)
        return self.found

    # names ------------------------------------------------------------------------------

    def qualname(self, node: ast.expr) -> str:
        """The qualified name of a callee: ``numpy.array``, ``kite_unit.unit.KiteUnit``,
        ``len``, ``pathlib.Path(__file__).resolve``; a local value's method: ``X.items``."""
        if isinstance(node, ast.Name):
            if node.id in self.imports:
                return self.imports[node.id]
            if node.id in self.defined or f"{self.module}.{node.id}" in self.project.records:
                return f"{self.module}.{node.id}"
            return node.id
        if isinstance(node, ast.Attribute):
            return f"{self.qualname(node.value)}.{node.attr}"
        if isinstance(node, ast.Call):
            file_arg = len(node.args) == 1 and _is_name(node.args[0], "__file__")
            return f"{self.qualname(node.func)}({'__file__' if file_arg else ''})"
        if isinstance(node, ast.Constant):
            return type(node.value).__name__
        return ast.unparse(node)

    def is_value(self, node: ast.expr) -> bool:
        """A constant of this or another project module, a comprehension variable or a
        literal (not a module, function or class)."""
        if isinstance(node, ast.Constant | ast.JoinedStr):
            return True
        if self.project.canonical(self.qualname(node)) in self.project.constants:
            return True
        return (
            isinstance(node, ast.Name)
            and node.id not in self.imports
            and node.id not in self.defined
            and not hasattr(builtins, node.id)
        )

    def call_allowed(self, call: ast.Call) -> bool:
        name = self.project.canonical(self.qualname(call.func))
        if name in ALLOWED_CALLS or name in self.project.records:
            return True
        if any(name.startswith(a[:-1]) for a in ALLOWED_CALLS if a.endswith(".*")):
            return True
        func = call.func
        return (
            isinstance(func, ast.Attribute)
            and func.attr in PURE_METHODS
            and self.is_value(func.value)
        )

    # expressions ------------------------------------------------------------------------

    def calls(self, node: ast.AST | None) -> list[ast.Call]:
        """The calls that evaluating ``node`` makes (lambda bodies do not run)."""
        if node is None or isinstance(node, ast.Lambda):
            return []
        found = [node] if isinstance(node, ast.Call) else []
        for child in ast.iter_child_nodes(node):
            found += self.calls(child)
        return found

    def expression(self, node: ast.AST | None) -> None:
        for call in self.calls(node):
            if not self.call_allowed(call):
                name = self.project.canonical(self.qualname(call.func))
                self.report(call, name)

    def report(self, node: ast.AST, what: str) -> None:
        self.found.append(Violation(self.path, node.lineno, what))

    def describe(self, node: ast.AST, kind: str) -> None:
        calls = [self.project.canonical(self.qualname(c.func)) for c in self.calls(node)]
        self.report(node, f"{kind}: {', '.join(calls)}" if calls else kind)

    # statements -------------------------------------------------------------------------

    def statements(self, body: list[ast.stmt]) -> None:
        for node in body:
            self.statement(node)

    def statement(self, node: ast.stmt) -> None:
        if isinstance(node, ast.Import | ast.ImportFrom | ast.Pass):
            return
        if isinstance(node, ast.Expr):
            if not (isinstance(node.value, ast.Constant) and isinstance(node.value.value, str)):
                self.describe(node, "expression statement")  # a call for its side effect
            return
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            self.decorators(node)
            self.expression_list([*node.args.defaults, *node.args.kw_defaults])
            if not self.lazy_annotations:
                args = [*node.args.posonlyargs, *node.args.args, *node.args.kwonlyargs]
                self.expression_list([a.annotation for a in args] + [node.returns])
            return
        if isinstance(node, ast.ClassDef):
            self.decorators(node)
            self.expression_list([*node.bases, *(k.value for k in node.keywords)])
            self.statements(node.body)  # a class body runs at import
            return
        if isinstance(node, ast.Assign | ast.AnnAssign | ast.AugAssign):
            self.assignment(node)
            return
        if isinstance(node, ast.Assert):
            self.expression(node.test)
            self.expression(node.msg)
            return
        if isinstance(node, ast.If) and self.if_allowed(node):
            return
        if isinstance(node, ast.Try) and self.import_fallback(node):
            return
        if isinstance(node, ast.Delete) and all(isinstance(t, ast.Name) for t in node.targets):
            return
        kinds = {ast.For: "for loop", ast.While: "while loop", ast.With: "with block"}
        self.describe(node, f"{kinds.get(type(node), type(node).__name__ + ' statement')}")

    def expression_list(self, nodes) -> None:
        for n in nodes:
            self.expression(n)

    def decorators(self, node) -> None:
        for decorator in node.decorator_list:
            target = decorator.func if isinstance(decorator, ast.Call) else decorator
            name = self.project.canonical(self.qualname(target))
            if name not in ALLOWED_DECORATORS:
                self.report(decorator, f"decorator {name}")
            if isinstance(decorator, ast.Call):
                self.expression_list([*decorator.args, *(k.value for k in decorator.keywords)])

    def assignment(self, node) -> None:
        targets = node.targets if isinstance(node, ast.Assign) else [node.target]
        for target in targets:
            names = [target]
            while any(isinstance(t, ast.Tuple | ast.List | ast.Starred) for t in names):
                names = [
                    e
                    for t in names
                    for e in (
                        t.elts
                        if isinstance(t, ast.Tuple | ast.List)
                        else [t.value]
                        if isinstance(t, ast.Starred)
                        else [t]
                    )
                ]
            for t in names:
                if not isinstance(t, ast.Name):  # mutates another object (a registry?)
                    self.report(node, f"assignment to {ast.unparse(t)}")
                elif isinstance(node, ast.AugAssign) and t.id in self.imports:
                    self.report(node, f"in-place update of imported {ast.unparse(t)}")
        if isinstance(node, ast.AnnAssign) and not self.lazy_annotations:
            self.expression(node.annotation)
        self.expression(node.value)

    def if_allowed(self, node: ast.If) -> bool:
        test = node.test
        if _is_name(test, "TYPE_CHECKING"):
            return True  # only for type checkers
        if (
            isinstance(test, ast.Compare)
            and _is_name(test.left, "__name__")
            and isinstance(test.comparators[0], ast.Constant)
            and test.comparators[0].value == "__main__"
        ):
            return True  # runs as a script only
        # a consistency assertion: if <pure test>: raise <builtin exception>(<pure args>)
        if node.orelse or len(node.body) != 1 or not isinstance(node.body[0], ast.Raise):
            return False
        exc = node.body[0].exc
        exc_type = exc.func if isinstance(exc, ast.Call) else exc
        if not (
            isinstance(exc_type, ast.Name)
            and isinstance(getattr(builtins, exc_type.id, None), type)
            and issubclass(getattr(builtins, exc_type.id), BaseException)
        ):
            return False
        args = exc.args if isinstance(exc, ast.Call) else []
        return all(self.call_allowed(c) for n in [test, *args] for c in self.calls(n))

    def import_fallback(self, node: ast.Try) -> bool:
        """``try: import x`` / ``except ImportError: <assignments>``."""
        if node.finalbody or not all(isinstance(n, ast.Import | ast.ImportFrom) for n in node.body):
            return False
        for handler in node.handlers:
            if not _is_name(handler.type, "ImportError", "ModuleNotFoundError"):
                return False
            self.statements(handler.body)
        self.statements(node.orelse)
        return True


PROJECT = Project.scan()


@pytest.mark.parametrize("module", sorted(PROJECT.trees))
def test_no_work_at_import(module):
    path = PROJECT.trees[module][0]
    found = PROJECT.violations(module)
    expected, reason = PENDING.get(path, (set(), ""))
    if expected:
        assert {v.what for v in found} == expected, (
            "\n".join(map(str, found)) or f"{path} is clean now: remove it from PENDING"
        )
        pytest.xfail(f"{path}: pending: {reason}")
    assert not found, "work at import time:\n" + "\n".join(map(str, found))


def test_pending_entries_are_scanned_modules():
    assert set(PENDING) <= {path for path, _ in PROJECT.trees.values()}


# --------------------------------------------------------------------------------------
# 3. tests of the AST check
# --------------------------------------------------------------------------------------


def check_source(source: str, module: str = "orchestrator.fake") -> list[str]:
    """Violations of a fake module (in the real project, for names it imports)."""
    path = module.replace(".", "/") + ".py"
    project = Project({**PROJECT.sources, module: (path, textwrap.dedent(source))})
    return [str(v) for v in project.violations(module)]


WORK = [
    (
        "import matplotlib\n\nmatplotlib.use('Agg')\n",
        "fake.py:3: expression statement: matplotlib.use",
    ),
    (
        "from orchestrator.runs.registry import register\n\n"
        "@register('onshore')\ndef run(scenario):\n    return scenario\n",
        "fake.py:3: decorator orchestrator.runs.registry.register",
    ),
    (
        "from orchestrator.runs import registry\n\n"
        "@registry.register\ndef run(scenario):\n    return scenario\n",
        "fake.py:3: decorator orchestrator.runs.registry.register",
    ),
    ("import os\nDEBUG = os.environ.get('DEBUG')\n", "fake.py:2: os.environ.get"),
    ("from os import getenv\nDEBUG = getenv('DEBUG')\n", "fake.py:2: os.getenv"),
    (
        "from pathlib import Path\nHAVE = Path('data').exists()\n",
        "fake.py:2: pathlib.Path().exists",
    ),
    ("import os.path\nHAVE = os.path.isfile('x')\n", "fake.py:2: os.path.isfile"),
    ("TEXT = open('x').read()\n", "fake.py:1: open().read"),
    ("import threading\nT = threading.Thread(target=print)\n", "fake.py:2: threading.Thread"),
    (
        "from orchestrator.runs import registry\nregistry.RUNNERS['x'] = print\n",
        "fake.py:2: assignment to registry.RUNNERS['x']",
    ),
    ("from kite_unit.unit import OUTPUT_COLUMNS\nOUTPUT_COLUMNS.append('x')\n", "append"),
    (
        "import xml.etree.ElementTree as ET\nfor p in 'ab':\n    ET.register_namespace(p, p)\n",
        "fake.py:2: for loop: xml.etree.ElementTree.register_namespace",
    ),
    ("class A:\n    X = compute()\n", "fake.py:2: compute"),
    ("def f(x=time.time()):\n    pass\n", "fake.py:1: time.time"),
]


@pytest.mark.parametrize(("source", "expected"), WORK)
def test_check_reports_import_time_work(source, expected):
    found = check_source(source)
    assert any(v.endswith(expected) for v in found), found


def test_check_allows_definitions_and_constants():
    source = '''
    """Doc."""
    from __future__ import annotations

    import logging
    import re
    from collections import namedtuple
    from dataclasses import dataclass, field
    from pathlib import Path
    from typing import TYPE_CHECKING, NamedTuple

    import numpy as np
    from numba import njit

    if TYPE_CHECKING:
        from kite_unit.unit import KiteUnit

    log = logging.getLogger(__name__)
    HERE = Path(__file__).resolve().parent / "data"
    PATTERN = re.compile(r"[a-z]+")
    GRID = np.array([1.0, 2.0])
    TABLE = {k: v for k, v in zip("ab", (1, 2), strict=True)}
    NAMES = tuple(k.upper() for k in TABLE.keys())
    Pair = namedtuple("Pair", "a b")
    ORIGIN = Pair(0, 0)
    __all__ = ["f"]
    __all__ += ["Rec"]

    class Point(NamedTuple):
        x: float = 0.0

    @dataclass(frozen=True)
    class Rec:
        values: list = field(default_factory=list)

    DEFAULT = Rec()
    ZERO = Point()

    if len(Pair._fields) != 2:
        raise ImportError("Pair changed")
    assert len(NAMES) == 2

    @njit(cache=True)
    def f(x, key=lambda r: r.run()):
        return x

    if __name__ == "__main__":
        f(1)
    '''
    assert check_source(source) == []
