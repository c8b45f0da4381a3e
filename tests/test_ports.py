"""The ports modules (kite_unit.ports, platform_unit.ports) against their users.

One definition of the ports of each unit: the built FMUs' model descriptions, the
in-process slaves and the coupled result-file columns must expose exactly those ports,
with the same units and causalities, and the layout constants must index the right
values (checked against the physics units run independently).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from kite_unit import ports as kp
from platform_unit import ports as pp

FORCE = (2.0e5, 3.0e4, 1.5e5)  # a known tether force on the platform [N]


# ---------------------------------------------------------------------- the contract
def test_port_names_and_units_are_those_of_model_md_section_3():
    assert [(p.name, p.unit) for p in kp.INPUTS] == [
        ("exit_point.x", "m"),
        ("exit_point.y", "m"),
        ("exit_point.z", "m"),
        ("exit_point.vx", "m/s"),
        ("exit_point.vy", "m/s"),
        ("exit_point.vz", "m/s"),
    ]
    assert [(p.name, p.unit) for p in pp.INPUTS] == [
        ("tether_force.x", "N"),
        ("tether_force.y", "N"),
        ("tether_force.z", "N"),
    ]
    # the power bond: the kite's force outputs are the platform's inputs, the
    # platform's exit outputs the kite's inputs, with the same units
    kite_out = {p.name: p.unit for p in kp.OUTPUTS}
    assert all(kite_out[p.name] == p.unit for p in pp.INPUTS)
    assert kp.TETHER_FORCE_PORTS == pp.TETHER_FORCE_PORTS
    assert [(p.name, p.unit) for p in pp.EXIT_OUTPUTS] == [(p.name, p.unit) for p in kp.INPUTS]
    assert kp.EXIT_POINT_PORTS == pp.EXIT_POINT_PORTS


def test_platform_columns_are_the_canonical_result_columns():
    dof = ("surge", "sway", "heave", "roll", "pitch", "yaw")
    expected = [
        *(f"exit_point_{c}_m" for c in "xyz"),
        *(f"exit_point_v{c}_m_s" for c in "xyz"),
        "surge_m",
        "sway_m",
        "heave_m",
        "roll_rad",
        "pitch_rad",
        "yaw_rad",
        *(f"{d}_rate_{u}" for d, u in zip(dof, ("m_s",) * 3 + ("rad_s",) * 3, strict=True)),
        *(f"mooring_force_{c}_N" for c in "xyz"),
        "wave_elevation_m",
    ]
    assert list(pp.COLUMNS) == expected
    assert pp.DOF == dof
    for p in pp.MOTION_OUTPUTS:
        d = p.name.removeprefix("platform.").removesuffix("_rate")
        base = pp.DOF_UNITS[pp.DOF.index(d)]
        assert p.unit == (f"{base}/s" if p.name.endswith("_rate") else base)
    assert all(p.column is None for p in pp.EXCITATION_OUTPUTS)


def test_kite_output_ports_follow_the_output_row():
    from kite_unit.dynamics import N_OUT

    assert len(kp.OUTPUTS) == len(kp.OUTPUT_COLUMNS) == N_OUT
    assert [p.column for p in kp.OUTPUTS] == list(kp.OUTPUT_COLUMNS)
    assert kp.port("kite.theta") == (
        "kite.theta",
        "rad",
        "elevation theta about O_W",
        "theta_rad",
        0.0,
    )
    assert kp.port("kite.active_target").unit is None
    assert kp.OUTPUT_INDEX["tether_force.x"] == kp.COLUMN_INDEX["tether_force_x_N"]
    assert kp.FORCE_PORTS == (
        "tether_force.magnitude",
        "tether_force.x",
        "tether_force.y",
        "tether_force.z",
    )
    names = [p.name for p in (*kp.INPUTS, *kp.OUTPUTS)]
    assert names[kp.FORCE_VALUES] == list(kp.FORCE_PORTS)
    assert names[kp.OUTPUT_VALUES] == [p.name for p in kp.OUTPUTS]
    assert len(set(names)) == len(names)


def test_platform_layout_constants_name_contiguous_blocks():
    names = [p.name for p in (*pp.INPUTS, *pp.FMU_OUTPUTS)]
    assert names[pp.FORCE_VALUES] == list(pp.TETHER_FORCE_PORTS)
    assert names[pp.EXIT_VALUES] == list(pp.EXIT_POINT_PORTS)
    assert names[pp.STATE_VALUES] == [f"platform.{d}" for d in pp.DOF] + [
        f"platform.{d}_rate" for d in pp.DOF
    ]
    assert names[pp.MOORING_VALUES] == list(pp.MOORING_FORCE_PORTS)
    assert names[pp.MOORING_VALUES] == [f"mooring.force.{c}" for c in "xyz"]
    assert names[pp.WAVE_OFFSET] == "wave.elevation"
    assert names[pp.EXCITATION_VALUES] == [f"wave.excitation.{d}" for d in pp.DOF]
    assert len(names) == pp.N_FMU_VALUES and len(set(names)) == len(names)


def test_ports_modules_import_no_fmi_or_orchestrator():
    import subprocess
    import sys

    code = (
        "import sys, kite_unit.ports, platform_unit.ports\n"
        "bad = [m for m in sys.modules if m.split('.')[0] in "
        "('orchestrator', 'fmpy', 'pythonfmu', 'numba')]\n"
        "print(bad)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


# ---------------------------------------------------------------------- the users
def _expected(inputs, outputs) -> list[tuple[str, str, str | None]]:
    return [(p.name, "input", p.unit) for p in inputs] + [
        (p.name, "output", p.unit) for p in outputs
    ]


def _kite_params():
    from kite_unit.parameters import ControllerParameters, KiteParameters, PlannerParameters

    return KiteParameters(), ControllerParameters(), PlannerParameters()


def _platform_model(duration_s: float = 200.0):
    from platform_unit.cummins import CumminsModel
    from platform_unit.parameters import PlatformParameters, WaveParameters

    return CumminsModel(PlatformParameters(), WaveParameters())


def _slaves():
    from orchestrator.units.builtin import KiteSlave, PlatformSlave

    return KiteSlave("kite", *_kite_params()), PlatformSlave("platform", _platform_model())


def test_builtin_slaves_expose_the_ports():
    from kite_unit.parameters import WinchParameters
    from orchestrator.units import builtin

    kite, platform = _slaves()
    winch = builtin.WinchSlave("winch", WinchParameters())
    reeling = [(p.name, "input", p.unit) for p in kp.REELING_INPUTS]
    for slave, inputs, outputs, index, extra in (
        (kite, kp.INPUTS, kp.OUTPUTS, {**kp.VALUE_INDEX, **kp.REELING_VALUE_INDEX}, reeling),
        (platform, pp.INPUTS, pp.OUTPUTS, pp.VALUE_INDEX, []),
        (winch, kp.WINCH_INPUTS, kp.WINCH_OUTPUTS, kp.WINCH_VALUE_INDEX, []),
    ):
        got = [(v.name, v.causality, v.unit) for v in slave.variables.values()]
        # the kite's reeling inputs come after its outputs (every other reference unchanged)
        assert got == _expected(inputs, outputs) + extra
        assert all(v.type == "Real" for v in slave.variables.values())
        # the slaves' values have the ports modules' layout (as the FMUs' value references)
        names = list(slave.variables)
        assert [int(r) for r in slave.value_references(names)] == [index[n] for n in names]
    assert builtin.EXIT_POINT_PORTS == kp.EXIT_POINT_PORTS
    assert builtin.TETHER_FORCE_PORTS == pp.TETHER_FORCE_PORTS
    assert builtin.DOF == pp.DOF
    assert builtin.KITE_OUTPUTS == tuple((p.name, p.unit) for p in kp.OUTPUTS)
    assert builtin.PLATFORM_OUTPUTS == tuple((p.name, p.unit) for p in pp.OUTPUTS)


def test_coupled_tables_come_from_the_platform_ports():
    from orchestrator.runs import coupled

    assert coupled.PLATFORM_COLUMNS == {p.column: (p.name, p.description) for p in pp.OUTPUTS}
    assert coupled.PLATFORM_PORTS == (*pp.TETHER_FORCE_PORTS, *pp.EXIT_POINT_PORTS)
    assert coupled.RECORDED_PORTS == {
        p.name: p.unit for p in (*pp.MOTION_OUTPUTS, *pp.MOORING_OUTPUTS, pp.WAVE_OUTPUT)
    }


def test_builtin_parameter_groups_are_the_ports_groups():
    from orchestrator.interop.fmu_build import builtin_parameter_groups

    groups = {u: builtin_parameter_groups(u) for u in ("kite", "platform", "winch")}
    assert groups == {
        "kite": ("kite", "controller", "planner"),
        "platform": ("platform", "waves"),
        "winch": ("winch",),
    }
    assert [k for k, _ in kp.WINCH_PARAMETER_GROUPS] == list(groups["winch"])
    assert [k for k, _ in kp.PARAMETER_GROUPS] == list(groups["kite"])
    assert [k for k, _ in pp.PARAMETER_GROUPS] == list(groups["platform"])
    # the MoorDyn lines' FMU takes its settings section; a kind without an FMU has none
    assert builtin_parameter_groups("mooring") == ("mooring",)
    with pytest.raises(ValueError, match="unknown builtin unit 'no_such_unit'"):
        builtin_parameter_groups("no_such_unit")


def _read(slave, names) -> np.ndarray:
    out = np.empty(len(names))
    slave.get_outputs(slave.prepare_outputs(list(names)), out)
    return out


def test_platform_slave_reports_the_model_outputs_by_name():
    """After steps with a known force, each output port of the in-process platform
    reads what an independently stepped CumminsModel computes."""
    from orchestrator.units.builtin import PlatformSlave

    h, n = 0.05, 40
    slave = PlatformSlave("platform", _platform_model())
    slave.setup(0.0, {})
    slave.initialize()
    slave.set_inputs(slave.prepare_inputs(list(pp.TETHER_FORCE_PORTS)), np.array(FORCE))
    ref = _platform_model()
    ref.reset()
    for k in range(n):
        slave.do_step(k * h, h)
        out = ref.step(h, np.array(FORCE))
    assert np.array_equal(_read(slave, pp.EXIT_POINT_PORTS), ref.exit_state)
    np.testing.assert_allclose(
        _read(slave, pp.EXIT_POINT_PORTS),
        np.concatenate([out.exit_point, out.exit_velocity]),
        rtol=1e-12,
        atol=1e-12,
    )
    motion = [p.name for p in pp.MOTION_OUTPUTS]
    assert np.array_equal(_read(slave, motion), np.concatenate([out.nu, out.nu_dot]))
    assert _read(slave, ["wave.elevation"])[0] == out.wave_elevation
    assert abs(out.nu[1]) > 0.0  # the force moved the platform: not a trivial comparison


def test_kite_slave_reports_the_unit_outputs_by_name():
    from kite_unit.unit import KiteUnit
    from orchestrator.units.builtin import KiteSlave

    h, n = 0.05, 20
    e = tuple(p.start for p in kp.INPUTS[kp.EXIT_POSITION])
    params = _kite_params()
    slave = KiteSlave("kite", *params, exit_point_m=e)
    slave.setup(0.0, {})
    slave.initialize()
    unit = KiteUnit(*params)
    unit.reset(e, (0.0, 0.0, 0.0), 0.0)
    for k in range(n):
        slave.do_step(k * h, h)
        row = unit.step(h, e, (0.0, 0.0, 0.0))
    names = [p.name for p in kp.OUTPUTS]
    assert np.array_equal(_read(slave, names), row)
    assert _read(slave, ["kite.time"])[0] == pytest.approx(n * h)
    # direct feedthrough: moving the exit point changes the force block only
    moved = np.array([0.0, 1.0, e[2] + 0.5])
    slave.set_inputs(slave.prepare_inputs(list(kp.EXIT_POINT_PORTS[kp.EXIT_POSITION])), moved)
    assert np.array_equal(_read(slave, kp.FORCE_PORTS), unit.tether_force(moved))


# ---------------------------------------------------------------------- the FMUs
@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    from orchestrator.interop.fmu_build import ensure_fmus

    return ensure_fmus(tmp_path_factory.mktemp("fmus"))


def _model_description(path):
    from fmpy import read_model_description

    return read_model_description(str(path))


def _check_fmu_ports(md, inputs, outputs, groups, extra_parameters=(), late_inputs=()):
    real = [v for v in md.modelVariables if v.causality in ("input", "output")]
    # inputs added later (the kite's reeling inputs) come after every other variable, so
    # the value references of all the others are unchanged
    late = [v for v in real if v.name in {p.name for p in late_inputs}]
    real = [v for v in real if v not in late]
    assert [(v.name, v.causality, v.unit) for v in late] == [
        (p.name, "input", p.unit) for p in late_inputs
    ]
    last = max(v.valueReference for v in md.modelVariables if v not in late)
    assert all(v.valueReference > last for v in late)
    assert [(v.name, v.causality, v.unit) for v in real] == _expected(inputs, outputs)
    for v, p in zip(real, (*inputs, *outputs), strict=True):
        assert v.type == "Real" and v.description == p.description
    # the value references are the ports modules' value-vector indices
    ports = {p.name: i for i, p in enumerate((*inputs, *outputs))}
    assert {v.name: v.valueReference for v in real} == ports
    for v in inputs:
        start = next(x.start for x in real if x.name == v.name)
        assert float(start) == v.start
    # every parameter belongs to a declared group (or is one of the extra parameters)
    params = [v.name for v in md.modelVariables if v.causality == "parameter"]
    prefixes = tuple(f"{key}." for key, _ in groups)
    assert all(n.startswith(prefixes) or n in extra_parameters for n in params)
    for key, record in groups:
        for f in dataclasses.fields(record):
            name = f"{key}.{f.name}"
            assert name in params or f"{name}[0]" in params, name


@pytest.mark.fmu
def test_kite_fmu_exposes_exactly_the_kite_ports(fmus):
    md = _model_description(fmus["AWEKite"])
    _check_fmu_ports(md, kp.INPUTS, kp.OUTPUTS, kp.PARAMETER_GROUPS, late_inputs=kp.REELING_INPUTS)
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    assert {k: v for k, v in deps.items() if v} == {
        k: set(v) for k, v in kp.OUTPUT_DEPENDENCIES.items()
    }


@pytest.mark.fmu
def test_winch_fmu_exposes_exactly_the_winch_ports(fmus):
    md = _model_description(fmus["AWEWinch"])
    _check_fmu_ports(md, kp.WINCH_INPUTS, kp.WINCH_OUTPUTS, kp.WINCH_PARAMETER_GROUPS)
    assert all(not u.dependencies for u in md.outputs)  # no feedthrough


@pytest.mark.fmu
def test_platform_fmu_exposes_exactly_the_platform_ports(fmus):
    md = _model_description(fmus["SparPlatform"])
    duration = pp.DURATION_PARAMETER
    _check_fmu_ports(md, pp.INPUTS, pp.FMU_OUTPUTS, pp.PARAMETER_GROUPS, (duration.name,))
    v = next(x for x in md.modelVariables if x.name == duration.name)
    assert (v.unit, float(v.start)) == (duration.unit, duration.start)
    assert all(not u.dependencies for u in md.outputs)  # an admittance
    for name, n in pp.PARAMETER_TUPLE_LENGTHS.items():
        params = {x.name for x in md.modelVariables}
        assert {f"{name}[{i}]" for i in range(n)} <= params and f"{name}[{n}]" not in params


@pytest.mark.fmu
def test_platform_fmu_layout_by_value_reference(fmus):
    """Read the FMU's outputs by the layout constants (value references) after steps with
    a known force: the blocks hold the exit state, nu and nu', the wave elevation and the
    excitation of an independently stepped CumminsModel."""
    import shutil

    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    path = fmus["SparPlatform"]
    md = _model_description(path)
    unzipdir = extract(str(path))
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="platform",
    )
    h, n, duration = 0.05, 40, 200.0
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        vr_duration = next(
            x.valueReference for x in md.modelVariables if x.name == pp.DURATION_PARAMETER.name
        )
        fmu.setReal([vr_duration], [duration])
        fmu.exitInitializationMode()
        fmu.setReal(list(range(pp.FORCE_VALUES.start, pp.FORCE_VALUES.stop)), list(FORCE))
        for k in range(n):
            fmu.doStep(k * h, h)
        values = np.array(fmu.getReal(list(range(pp.N_FMU_VALUES))))
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzipdir, ignore_errors=True)
    ref = _platform_model(duration)
    ref.reset()
    for _ in range(n):
        out = ref.step(h, np.array(FORCE))
    assert np.array_equal(values[pp.FORCE_VALUES], FORCE)
    assert np.array_equal(values[pp.EXIT_VALUES], ref.exit_state)
    assert np.array_equal(values[pp.STATE_VALUES], np.concatenate([out.nu, out.nu_dot]))
    assert np.array_equal(values[pp.MOORING_VALUES], out.mooring_force)
    assert values[pp.WAVE_OFFSET] == out.wave_elevation
    assert np.array_equal(values[pp.EXCITATION_VALUES], out.excitation)


def test_every_platform_implementation_has_the_same_default_wave_record():
    """The default wave record [s] is one number: the Python unit's
    (``platform_unit.waves.DEFAULT_RECORD_S``), the one the native platform FMU compiles
    (its kernels are the unit's, no C platform exists to hold a copy) and the one the FMU
    parameter and the parameter docs name (a native FMU with another record would realise
    another sea, rule (m) of docs/reliability.md)."""
    from platform_unit import native_fmu
    from platform_unit.parameters import WaveParameters
    from platform_unit.waves import DEFAULT_RECORD_S

    assert native_fmu.DEFAULT_RECORD_S == DEFAULT_RECORD_S
    native = Path(__file__).resolve().parents[1] / "fmus/native"
    assert not [p.name for p in native.glob("*.c") if "DEFAULT_RECORD_S" in p.read_text()]
    assert f"{DEFAULT_RECORD_S:g} s" in pp.DURATION_PARAMETER.description
    doc = WaveParameters.__dataclass_fields__["record_length_s"].metadata["doc"]
    assert f"{DEFAULT_RECORD_S:g} s" in doc
