"""Plotting never touches the caller's matplotlib backend nor pyplot.

A notebook user keeps their backend: every figure of the library (run plots, platform
plots, Bode plots, the coupling and reproduction studies) is a plain ``Figure`` on its
own Agg canvas (:func:`orchestrator.analysis.plots.new_figure`).  The check runs in a
fresh interpreter that selects a non-Agg backend first, then asserts that the backend is
unchanged, that ``matplotlib.pyplot`` was never imported and that the PNG files are valid.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

SCRIPT = textwrap.dedent(
    """
    import json
    import sys
    from pathlib import Path

    import matplotlib

    matplotlib.use("svg")
    before = matplotlib.get_backend()

    import numpy as np

    from orchestrator.analysis.results import read_timeseries
    from orchestrator.cli.main import main
    from orchestrator.studies import convergence, reproduce

    root, out = Path(sys.argv[1]), Path(sys.argv[2])
    scen = root / "scenarios"
    quiet = ["--no-progress"]
    onshore = out / "onshore"
    platform = out / "platform"
    assert main([
        "run", str(scen / "onshore_L900.yaml"), "--out", str(onshore), *quiet,
        "--set", "simulation.figure_eights=3", "--set", "simulation.transient_s=150",
        "--set", "output.plots=true", "--set", "output.timeseries=npz",
    ]) == 0
    assert main([
        "run", str(scen / "platform_wave_a.yaml"), "--out", str(platform), *quiet,
        "--set", "simulation.duration_s=120", "--set", "simulation.transient_s=20",
        "--set", "output.plots=true",
    ]) == 0
    assert main(["frf", "--out", str(out / "frf")]) == 0

    # the coupling study figure, from a small hand-made result
    steps = [0.04, 0.02, 0.01]
    errors = {q: {"rms": [4e-2, 1e-2, 2.5e-3]} for q in convergence.QUANTITIES}
    orders = {q: {"order": 2.0} for q in convergence.QUANTITIES}
    entry = {"steps_s": steps, "errors": errors, "observed_order": orders,
             "extrapolation_order": 1}
    result = {
        "scenario": "fake", "duration_s": 10.0, "backend": "inprocess",
        "schemes": {
            "jacobi_linear": {**entry, "scheme": "jacobi"},
            "gauss_seidel_linear": {**entry, "scheme": "gauss_seidel"},
            "iterative": {**entry, "scheme": "iterative"},
        },
    }
    convergence.plot_convergence(out / "convergence.png", result)

    # the reproduction study figures: a fake study directory whose cases are the runs
    # above plus one time series with both kite and platform columns
    study = out / "study"
    study.mkdir()
    kite = read_timeseries(onshore / "timeseries.npz")
    kite.setdefault("span_rad", np.full_like(kite["t_s"], 0.5))
    motions = {"sway_m": 0.1 * np.sin(kite["t_s"]), "surge_m": np.cos(kite["t_s"]),
               "heave_m": 0.01 * kite["t_s"]}
    coupled = out / "coupled"
    coupled.mkdir()
    columns = {**kite, **motions}
    np.savez(coupled / "timeseries.npz", columns=np.array(list(columns)),
             data=np.column_stack(list(columns.values())))
    f = np.geomspace(0.005, 0.5, 50)
    np.savez(study / "frf_bode.npz", frequency_hz=f,
             bem=np.ones((f.size, 3)) / (1 + 1j * f[:, None]))
    window = json.loads((onshore / "summary.json").read_text())["window_start_s"]
    case_dir, by_tag = {}, {}
    for tag, d in {
        ("onshore", "baseline", 900): onshore,
        ("wave_a", "baseline", 900): coupled,
        ("wave_a", "baseline", 1100): coupled,
        ("wave_a", "frequency_targeting", 1100): coupled,
    }.items():
        case_dir[tag] = d
        by_tag[tag] = {"status": "ok", "window_start_s": window}
    figures = reproduce._figures(study, case_dir, by_tag, {})

    print(json.dumps({
        "before": before,
        "after": matplotlib.get_backend(),
        "pyplot": "matplotlib.pyplot" in sys.modules,
        "figures": figures,
    }))
    """
)

EXPECTED = {
    "onshore": ["kite_path.png", "tether_force.png", "tether_force_spectrum.png"],
    "platform": ["motions.png", "motion_spectra.png", "wave_spectrum.png"],
    "frf": ["bode_surge.png", "bode_sway.png", "bode_heave.png"],
    ".": ["convergence.png"],
    "study": [
        "fig_force_spectra_L900.png",
        "fig_bode_x_waveA_L900.png",
        "fig_bode_y_waveA_L900.png",
        "fig_bode_z_waveA_L900.png",
        "fig_kite_paths_wave_a_L1100.png",
        "fig_platform_motions_waveA_L1100.png",
    ],
}


def test_plots_keep_the_backend_and_never_import_pyplot(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    proc = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(ROOT), str(out)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={k: v for k, v in os.environ.items() if k != "MPLBACKEND"},
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-4000:]
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report["before"] == "svg"
    assert report["after"] == "svg"
    assert report["pyplot"] is False
    assert set(EXPECTED["study"]) <= set(report["figures"])
    for sub, names in EXPECTED.items():
        for name in names:
            png = out / sub / name
            assert png.is_file(), png
            data = png.read_bytes()
            assert data.startswith(PNG_MAGIC), png
            assert len(data) > 5000, png
