# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # The kite on the spar in wave A: onshore against offshore, and the frequency-targeting planner
#
# Three runs at L = 900 m: the kite alone onshore, the kite on the floating platform in
# wave A with the baseline planner, and the same with the frequency-targeting planner,
# which moves the figure-eight frequency away from the platform's sway resonance. We
# compare their summaries and the platform's sway spectra. Run from the repository's root.

# %% tags=["parameters"]
figure_eights = 20  # figure-eights in each steady window (the paper's study uses 100)
out = "runs/tutorial_coupled"  # the parent folder of the three runs (replaced if they hold runs)

# %%
from pathlib import Path

import matplotlib.pyplot as plt

import orchestrator.api as awe

common = {"simulation.figure_eights": figure_eights}
onshore = awe.run_scenario(
    "scenarios/onshore_L900.yaml", Path(out) / "onshore", overrides=common, force=True
)
# in process: the same physics as the FMUs without building them (coupling.backend: fmu)
offshore = {**common, "coupling.backend": "inprocess"}
baseline = awe.run_scenario(
    "scenarios/wave_a_L900.yaml", Path(out) / "baseline", overrides=offshore, force=True
)
targeting = awe.run_scenario(
    "scenarios/wave_a_L900.yaml",
    Path(out) / "frequency_targeting",
    overrides={**offshore, "planner.name": "frequency_targeting"},
    force=True,
)
for r in (onshore, baseline, targeting):
    print(f"{r.folder.name}: status {r.summary['status']}")

# %% [markdown]
# `compare` puts the summaries side by side (the first run is the reference of the
# differences). The platform changes the kite's flight little; the sway it answers with
# depends on how close the figure-eight frequency f_traj is to the sway resonance, and
# eta (sway peak per kN of lateral force) measures it.

# %%
keys = ["f_traj_hz", "tether_force_mean_kN", "tether_force_delta_kN", "sway_peak_m", "eta_m_per_kN"]
table = awe.compare([onshore, baseline, targeting])
print(table.loc[keys, ["unit", "onshore", "baseline", "frequency_targeting"]].to_string())

# %% [markdown]
# The sway spectra of the two offshore runs, with each run's f_traj marked: the baseline
# planner flies close to the sway resonance (about 0.0185 Hz), the frequency-targeting
# planner away from it.

# %%
fig, ax = plt.subplots(figsize=(7, 3.5))
for label, run in (("baseline", baseline), ("frequency targeting", targeting)):
    sp = awe.spectra(run)["platform_spectra"]
    (line,) = ax.loglog(sp["frequency_Hz"], sp["psd_sway_m"], label=label)
    ax.axvline(run.summary["f_traj_hz"], color=line.get_color(), lw=0.8, ls=":")
ax.set(xlabel="frequency [Hz]", ylabel="PSD of the sway [m²/Hz]", xlim=(3e-3, 0.5))
ax.legend()
fig.tight_layout()
