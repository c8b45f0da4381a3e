"""The exchange plan and both backends with 3 and 4 units (native units, exact answer).

A chain of masses on springs is split into one unit per mass. Each unit is a native unit
(:mod:`orchestrator.master.native`): a linear state-space system with numba ``cfunc``
entry points of the FMI 2.0 shape, discretised exactly for inputs held over a step, so
the difference to the exact solution of the whole chain is the coupling error alone. The
first unit is an impedance with direct feedthrough (it outputs the coupling force from
its neighbour's position, as the kite does), the others admittances (force or
neighbour positions in, position and velocity out, as the platform).
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numba import carray, cfunc, njit, types
from scheme_helpers import register
from scipy.linalg import expm

from orchestrator.master.connections import Connection, CouplingSettings
from orchestrator.master.execution import Execution, Recorder
from orchestrator.master.native import NativeSlave
from orchestrator.master.plan import POINT, READ, SET, STEP, make_plan
from orchestrator.master.schemes import DEFAULT, SCHEMES, system_schemes
from orchestrator.master.slaves import SlaveError

MASS = (1.0, 2.0, 1.5, 0.8)
SPRING = (3.0, 8.0, 5.0, 4.0)  # to ground [N/m]
KC = 5.0  # coupling springs [N/m]
X0 = (0.0, 1.0, -0.5, 0.3)  # initial positions [m]

# Buffer of a linear unit (float64 slots): header (n_u, n_y), values (u then y), state s
# (2), then Phi (2x2), Gamma (2 x n_u), C (n_y x 2), D (n_y x n_u).
NU, NY, V0 = 0, 1, 4
_VALUES = types.int32(types.voidptr, types.voidptr, types.uintp, types.voidptr)
_STEP = types.int32(types.voidptr, types.float64, types.float64, types.int32)


def _layout(nu: int, ny: int) -> tuple[int, int, int, int, int, int]:
    s0 = V0 + nu + ny
    phi0 = s0 + 2
    gam0 = phi0 + 4
    c0 = gam0 + 2 * nu
    d0 = c0 + 2 * ny
    return s0, phi0, gam0, c0, d0, d0 + ny * nu


@njit
def _outputs(f, nu, ny):
    s0 = V0 + nu + ny
    c0 = s0 + 2 + 4 + 2 * nu
    d0 = c0 + 2 * ny
    for i in range(ny):
        y = f[c0 + 2 * i] * f[s0] + f[c0 + 2 * i + 1] * f[s0 + 1]
        for j in range(nu):
            y += f[d0 + i * nu + j] * f[V0 + j]
        f[V0 + nu + i] = y


def _set_real(c, vr, n, v):
    head = carray(c, 2, np.float64)
    nu, ny = int(head[NU]), int(head[NY])
    f = carray(c, V0 + nu + ny, np.float64)
    refs, src = carray(vr, n, np.uint32), carray(v, n, np.float64)
    for i in range(n):
        if refs[i] >= nu:
            return 3
        f[V0 + refs[i]] = src[i]
    return 0


def _get_real(c, vr, n, v):
    head = carray(c, 2, np.float64)
    nu, ny = int(head[NU]), int(head[NY])
    f = carray(c, 64, np.float64)
    _outputs(f, nu, ny)  # y = C s + D u: direct feedthrough where D != 0
    refs, out = carray(vr, n, np.uint32), carray(v, n, np.float64)
    for i in range(n):
        out[i] = f[V0 + refs[i]]
    return 0


def _do_step(c, t, h, flag):
    head = carray(c, 2, np.float64)
    nu, ny = int(head[NU]), int(head[NY])
    f = carray(c, 64, np.float64)
    s0 = V0 + nu + ny
    phi0, gam0 = s0 + 2, s0 + 6
    a = f[phi0] * f[s0] + f[phi0 + 1] * f[s0 + 1]
    b = f[phi0 + 2] * f[s0] + f[phi0 + 3] * f[s0 + 1]
    for j in range(nu):
        a += f[gam0 + j] * f[V0 + j]
        b += f[gam0 + nu + j] * f[V0 + j]
    f[s0], f[s0 + 1] = a, b
    return 0


@functools.cache
def _cfuncs() -> dict[str, Any]:
    return {
        "fmi2SetReal": cfunc(_VALUES)(_set_real),
        "fmi2GetReal": cfunc(_VALUES)(_get_real),
        "fmi2DoStep": cfunc(_STEP)(_do_step),
    }


class LinearUnit:
    """s' = A s + B u, y = C s + D u (native unit protocol of orchestrator.master.native)."""

    def __init__(self, a, b, c, d, inputs, outputs, s0):
        self.a, self.b = np.asarray(a, float), np.asarray(b, float).reshape(2, -1)
        self.c, self.d = np.asarray(c, float), np.asarray(d, float).reshape(len(outputs), -1)
        self.inputs, self.outputs = list(inputs), list(outputs)
        self.s0 = np.asarray(s0, float)
        nu, ny = len(inputs), len(outputs)
        self.buffer = np.zeros(64)
        self.buffer[NU], self.buffer[NY] = nu, ny
        self.variables = tuple((n, "input", None) for n in inputs) + tuple(
            (n, "output", None) for n in outputs
        )
        self._lay = _layout(nu, ny)

    @property
    def component(self) -> int:
        return self.buffer.ctypes.data

    @staticmethod
    def entry_points() -> dict[str, int]:
        return {k: f.address for k, f in _cfuncs().items()}

    def value_reference(self, name: str) -> int:
        return (self.inputs + self.outputs).index(name)

    def start(self, t0):
        s0, _, _, c0, d0, end = self._lay
        self.buffer[s0 : s0 + 2] = self.s0
        self.buffer[c0:d0] = self.c.ravel()
        self.buffer[d0:end] = self.d.ravel()

    def prepare_step(self, h):
        _, phi0, gam0, c0, _, _ = self._lay
        nu = len(self.inputs)
        big = np.zeros((2 + nu, 2 + nu))
        big[:2, :2], big[:2, 2:] = self.a, self.b
        e = expm(big * h)
        self.buffer[phi0:gam0] = e[:2, :2].ravel()
        self.buffer[gam0:c0] = e[:2, 2:].ravel()

    def service(self, h):
        pass

    def failure(self, h):
        return "linear unit failed"

    def get_state(self):
        return self.buffer.copy()

    def set_state(self, state):
        self.buffer[:] = state


def chain(n: int) -> tuple[dict[str, NativeSlave], list[Connection], np.ndarray, np.ndarray]:
    """Slaves and connections of an n-mass chain; the exact system matrix and state."""
    names = [f"m{i}" for i in range(n)]
    slaves = {}
    for i, name in enumerate(names):
        m, k = MASS[i], SPRING[i]
        if i == 0:  # impedance: neighbour position in, coupling force out (feedthrough)
            unit = LinearUnit(
                [[0, 1], [-(k + KC) / m, 0]],
                [[0], [KC / m]],
                [[KC, 0], [1, 0]],
                [[-KC], [0]],
                ["x_right"],
                ["F", "x"],
                (X0[i], 0.0),
            )
        else:  # admittance: force from the left (unit 1) or left position, right position
            left_force = i == 1
            kk = k + KC * (0 if left_force else 1) + KC * (1 if i < n - 1 else 0)
            inputs = ["F_left" if left_force else "x_left"] + (["x_right"] if i < n - 1 else [])
            b = [1.0 / m if left_force else KC / m] + ([KC / m] if i < n - 1 else [])
            unit = LinearUnit(
                [[0, 1], [-kk / m, 0]],
                [[0.0] * len(b), b],
                [[1, 0], [0, 1]],
                np.zeros((2, len(inputs))),
                inputs,
                ["x", "v"],
                (X0[i], 0.0),
            )
        slaves[name] = NativeSlave(name, unit)
    conns = [Connection("m1", "x", "m0", "x_right"), Connection("m0", "F", "m1", "F_left")]
    for i in range(1, n - 1):
        conns.append(Connection(names[i + 1], "x", names[i], "x_right"))
        if i + 1 < n:
            conns.append(Connection(names[i], "x", names[i + 1], "x_left"))
    # the exact chain
    a = np.zeros((2 * n, 2 * n))
    for i in range(n):
        a[2 * i, 2 * i + 1] = 1.0
        a[2 * i + 1, 2 * i] -= SPRING[i] / MASS[i]
        for j in (i - 1, i + 1):
            if 0 <= j < n:
                a[2 * i + 1, 2 * i] -= KC / MASS[i]
                a[2 * i + 1, 2 * j] += KC / MASS[i]
    s0 = np.zeros(2 * n)
    s0[0::2] = X0[:n]
    return slaves, conns, a, s0


def simulate(n, scheme, order, h, duration, sequence=(), compiled=True):
    slaves, conns, a, s0 = chain(n)
    rec = Recorder({name: ["x"] for name in slaves}, every=1)
    ex = Execution(
        slaves,
        conns,
        CouplingSettings(scheme=scheme, order=order, sequence=tuple(sequence), tolerance=1e-12),
        h,
        feedthrough={"m0": True},
        observers=[rec],
        compiled=compiled,
    )
    ex.run(round(duration / h))
    data = rec.data()
    exact = np.array([expm(a * t) @ s0 for t in data[:, 0]])[:, 0::2]
    return data[:, 1:], exact, ex


@pytest.mark.parametrize("n", [3, 4])
@pytest.mark.parametrize("scheme", system_schemes())
@pytest.mark.parametrize("order", [0, 1, 2])
@pytest.mark.parametrize("reverse", [False, True])
def test_n_units_both_backends_agree_and_converge(n, scheme, order, reverse):
    """Every scheme, order and unit order with 3 and 4 units: the compiled backend gives
    the Python backend's values (to the summation order of the products), and both
    approach the exact solution as H shrinks."""
    seq = [f"m{i}" for i in range(n)][:: -1 if reverse else 1]
    errors = []
    for h in (0.02, 0.01):
        py, exact, ex_py = simulate(n, scheme, order, h, 4.0, seq, compiled=False)
        co, _, ex_co = simulate(n, scheme, order, h, 4.0, seq, compiled=True)
        assert ex_py.backend == "python"
        # the compiled backend runs Jacobi and Gauss-Seidel (iteration needs rollback)
        assert ex_co.backend == ("compiled" if SCHEMES[scheme].compiled else "python")
        assert SCHEMES[scheme].compiled == (scheme != "iterative")
        np.testing.assert_allclose(co, py, rtol=1e-11, atol=1e-12)
        errors.append(np.max(np.abs(py - exact)))
    assert np.ptp(exact[:, 1]) > 0.5  # the chain does move
    assert errors[1] < 0.1, errors  # (amplitudes of about 1 m)
    # at least first order in H
    assert errors[1] < 0.6 * errors[0], errors


def test_plan_of_each_scheme():
    """The action tables: Jacobi sets every input before any step, Gauss-Seidel sets a
    unit's inputs right before its own step; the feedthrough unit's read after its step
    is left out when its communication-point update re-reads it before anyone uses it."""
    units = ("k", "p", "w")
    sources = {"k": ["p"], "p": ["k", "w"], "w": ["p"]}
    jac = make_plan("jacobi", units, sources, ["k"])
    assert jac.describe() == [
        "set k", "set p", "set w",
        "step k", "step p", "read p", "step w", "read w",
        "point k",
    ]  # fmt: skip
    gs = make_plan("gauss_seidel", units, sources, ["k"])
    assert gs.describe() == [
        "set k", "step k", "read k",
        "set p", "step p", "read p",
        "set w", "step w", "read w",
        "point k",
    ]  # fmt: skip
    assert gs.ahead("p", "k") and not gs.ahead("k", "p") and gs.ahead("w", "p")
    last = make_plan("gauss_seidel", ("p", "w", "k"), sources, ["k"])
    assert "read k" not in last.describe()  # nobody reads k between its step and point
    it = make_plan("iterative", units, sources, ["k"])
    assert it.ahead("k", "p") and "read k" in it.describe()
    codes = {c for c, _ in gs.actions}
    assert codes == {SET, STEP, READ, POINT}


def test_unknown_scheme_is_refused():
    with pytest.raises(ValueError, match="unknown coupling scheme 'seidel'"):
        make_plan("seidel", ("a",), {})


# --------------------------------------------------------------------------------------
# Schemes as plug-ins: a scheme defined here runs through the same registry and master
# --------------------------------------------------------------------------------------


@pytest.fixture
def backward_sweep(monkeypatch):
    """The test scheme of scheme_helpers entered in the registry."""
    return register(monkeypatch)


def test_registry_names_each_scheme_by_its_own_name():
    assert SCHEMES and all(name == scheme.name for name, scheme in SCHEMES.items())
    assert DEFAULT in SCHEMES
    # exactly one reference, and every scheme a system may use builds a plan
    assert sum(s.reference for s in SCHEMES.values()) == 1
    for name in system_schemes():
        plan = make_plan(name, ("a", "b"), {"a": ["b"], "b": ["a"]}, ["a"])
        assert {"step a", "step b"} <= set(plan.describe())


def test_a_scheme_defined_in_the_tests_runs_through_the_master(backward_sweep):
    """Registered like a builtin scheme, the test scheme builds its own table and runs in
    both backends: its steps are those of Gauss-Seidel over the reversed sequence, value
    for value, and they converge to the exact solution."""
    n, h = 4, 0.01
    seq = [f"m{i}" for i in range(n)]
    sources = {"m0": ["m1"], "m1": ["m0", "m2"], "m2": ["m1", "m3"], "m3": ["m2"]}
    plan = make_plan("backward_sweep", seq, sources, ["m0"])
    assert plan.describe()[:4] == ["set m3", "step m3", "read m3", "set m2"]
    assert plan.ahead("m2", "m3") and not plan.ahead("m3", "m2")
    for compiled in (False, True):
        got, exact, ex = simulate(n, "backward_sweep", 1, h, 2.0, seq, compiled=compiled)
        assert ex.scheme is backward_sweep
        assert ex.backend == ("compiled" if compiled else "python")
        ref, _, ex_ref = simulate(n, "gauss_seidel", 1, h, 2.0, seq[::-1], compiled=compiled)
        assert ex.plan.describe() == ex_ref.plan.describe()
        np.testing.assert_array_equal(got, ref)
        assert np.max(np.abs(got - exact)) < 0.05


def test_an_unregistered_scheme_is_refused_by_the_execution():
    slaves, conns, _, _ = chain(3)
    with pytest.raises(ValueError, match="unknown coupling scheme 'backward_sweep'"):
        Execution(slaves, conns, CouplingSettings(scheme="backward_sweep"), 0.01)


def test_the_scenario_lists_and_accepts_the_registered_schemes(backward_sweep):
    """Scenario validation and the parameter reference take the schemes from the
    registry: the test scheme is accepted once registered, an unknown one refused with
    every registered name."""
    from orchestrator.errors import ScenarioError
    from orchestrator.scenario.model import Scenario, scenario_from_data
    from orchestrator.scenario.schema import describe

    s = scenario_from_data({"kind": "coupled", "coupling": {"scheme": "backward_sweep"}})
    assert s.coupling.scheme == "backward_sweep"
    with pytest.raises(ScenarioError) as err:
        scenario_from_data({"kind": "coupled", "coupling": {"scheme": "sweep"}})
    text = str(err.value)
    assert "coupling.scheme" in text and "got 'sweep'" in text
    for name in SCHEMES:
        assert repr(name) in text
    row = next(r for r in describe(Scenario) if r["path"] == "coupling.scheme")
    assert row["allowed"] == "one of " + ", ".join(repr(n) for n in SCHEMES)


def test_the_scenario_fields_of_a_scheme_option_are_the_scheme_declarations():
    """Each option a scheme declares is a field of ``coupling`` with that default, unit
    and bounds."""
    from orchestrator.scenario.model import Scenario
    from orchestrator.scenario.schema import describe

    rows = {r["path"]: r for r in describe(Scenario)}
    options = [(s, o) for s in SCHEMES.values() for o in s.options]
    assert options  # (the iterative scheme's)
    for scheme, o in options:
        row = rows[f"coupling.{o.name}"]
        assert row["default"] == o.default and row["unit"] == o.unit
        assert row["doc"] == f"{scheme.name}: {o.doc}"
        if "min" in o.bounds:
            assert f"{o.bounds['min']:g}" in row["allowed"]


class _NoRollback(NativeSlave):
    @property
    def can_rollback(self) -> bool:
        return False


def test_a_scheme_that_needs_rollback_refuses_a_unit_without_it():
    """The iterative scheme declares that it repeats steps: a unit that cannot save and
    restore its state is named before any step (also when its state could be copied)."""
    slaves, conns, _, _ = chain(3)
    slaves["m2"] = _NoRollback("m2", slaves["m2"].native)
    ex = Execution(slaves, conns, CouplingSettings(scheme="iterative"), 0.01)
    assert ex.scheme.needs_rollback
    with pytest.raises(SlaveError, match=r"'m2'.*iterative scheme repeats steps"):
        ex.run(10)
    assert ex.stats.steps == 0
    # a scheme that does not repeat steps runs the same units
    ok = Execution(slaves, conns, CouplingSettings(scheme="jacobi"), 0.01)
    assert ok.run(10).steps == 10


def _scheme_tests(path: Path) -> list[str]:
    """Comparisons of a value with a scheme's name (``x == "jacobi"``, ``x in ("jacobi",
    ...)``, ``match``/``case "jacobi"``) in a module, as ``path:line``."""
    names = set(SCHEMES)

    def named(node: ast.AST) -> bool:
        if isinstance(node, ast.Constant):
            return node.value in names
        if isinstance(node, ast.Tuple | ast.List | ast.Set):
            return any(named(e) for e in node.elts)
        return False

    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Compare) and any(
            named(side) for side in [node.left, *node.comparators]
        ):
            found.append(f"{path}:{node.lineno}")
        elif isinstance(node, ast.MatchValue) and named(node.value):
            found.append(f"{path}:{node.lineno}")
    return found


def test_no_scheme_name_is_switched_on_outside_the_schemes():
    """Only the scheme modules and their registry know the schemes by name: everything
    else asks a scheme what it declares."""
    root = Path(__file__).resolve().parents[1] / "orchestrator"
    schemes = root / "master" / "schemes"
    found = [
        hit
        for path in sorted(root.rglob("*.py"))
        if schemes not in path.parents
        for hit in _scheme_tests(path)
    ]
    assert not found, found


def test_the_scheme_switch_check_finds_a_switch(tmp_path):
    path = tmp_path / "switch.py"
    path.write_text(
        'def f(c):\n    if c.scheme == "monolithic":\n        return 1\n'
        '    return c.scheme not in ("jacobi", "x")\n'
    )
    assert _scheme_tests(path) == [f"{path}:2", f"{path}:4"]


class _Trace:
    """A trace observer: keeps every step's samples."""

    def __init__(self):
        self.rows = []

    def start(self, slaves, n_steps):
        pass

    def observe(self, k, t, slaves):
        pass

    def trace(self, samples, inputs):
        self.rows.append(samples.copy())


@pytest.mark.parametrize("traced", [False, True])
def test_the_compiled_loop_steps_with_the_record_it_was_warmed_up_for(monkeypatch, traced):
    """The compiled loop's arrays travel as one record built once per run: the warm-up
    compiles run_plan for it, and no batch of steps compiles anything more."""
    from orchestrator.master import compiled

    counts = {}
    warm_up = compiled.CompiledLoop.warm_up

    def counted(self):
        warm_up(self)
        counts["after warm-up"] = len(compiled.run_plan.signatures)
        counts["record"] = self.record

    monkeypatch.setattr(compiled.CompiledLoop, "warm_up", counted)
    slaves, conns, _, _ = chain(3)
    trace = _Trace()
    observers = [Recorder({"m1": ["x"]}, every=3)] + ([trace] if traced else [])
    ex = Execution(slaves, conns, CouplingSettings(scheme="jacobi", order=2), 0.01,
                   feedthrough={"m0": True}, observers=observers)  # fmt: skip
    ex.run(2500)
    assert ex.backend == "compiled" and ex.stats.steps == 2500
    assert len(compiled.run_plan.signatures) == counts["after warm-up"]
    record = counts["record"]
    assert isinstance(record, compiled.LoopRecord) and record.deep
    assert record.hist is ex.hist_all and record.rec_data is observers[0].buffer
    assert sum(len(r) for r in trace.rows) == (2500 if traced else 0)
