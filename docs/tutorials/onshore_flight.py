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
# # An onshore flight and its spectra
#
# The kite unit alone, its tether's exit point fixed on the ground: the paper's onshore
# case at a tether length of 900 m. We fly it, look at the figure-eights and the tether
# force, and read the force spectrum the run saved. Open this file as a notebook with
# jupytext (`jupytext --to notebook onshore_flight.py`) or run it as a script from the
# repository's root.

# %% tags=["parameters"]
figure_eights = 20  # figure-eights in the steady window (the paper's study uses 100)
out = "runs/tutorial_onshore"  # the run's output folder (replaced if it holds a run)

# %%
import matplotlib.pyplot as plt
import numpy as np

import orchestrator.api as awe

run = awe.run_scenario(
    "scenarios/onshore_L900.yaml",
    out,
    overrides={"simulation.figure_eights": figure_eights},
    force=True,
)
s = run.summary
n, f = s["n_figure_eights"], s["f_traj_hz"]
print(f"status {s['status']}: {n} figure-eights at f_traj = {f:.4f} Hz")
print(
    f"tether force: mean {s['tether_force_mean_kN']:.1f} kN, "
    f"peaks {s['tether_force_peaks_mean_kN']:.1f} kN, Delta F {s['tether_force_delta_kN']:.1f} kN"
)

# %% [markdown]
# The time series is a pandas DataFrame; every column carries its unit in its name
# (`run.units` has them too). The kite's path, seen from the ground station looking
# downwind: azimuth phi across, elevation theta up.

# %%
d = run.data
window = d[d["t_s"] >= d["t_s"].iloc[-1] - 3 / s["f_traj_hz"]]  # the last three figure-eights
fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.5))
a1.plot(np.degrees(window["phi_rad"]), np.degrees(window["theta_rad"]))
a1.set(xlabel="azimuth phi [deg]", ylabel="elevation theta [deg]", title="figure-eights")
a2.plot(window["t_s"], window["tether_force_N"] / 1e3)
a2.set(xlabel="time [s]", ylabel="tether force [kN]", title="the force peaks twice per loop")
fig.tight_layout()

# %% [markdown]
# The spectra a run saves beside its figures: the tether force's Welch PSD over the
# steady window, with the figure-eight frequency marked.

# %%
spectra = awe.spectra(out)
force = spectra["tether_force_spectrum"]
print(force.attrs["spectrum"]["welch"])
fig, ax = plt.subplots(figsize=(6, 3.5))
ax.loglog(force["frequency_Hz"], force["psd_tether_force_N"])
for k in (1, 2):
    ax.axvline(k * s["f_traj_hz"], color="k", lw=0.8, ls=":")
ax.set(xlabel="frequency [Hz]", ylabel="PSD of the tether force [N²/Hz]", xlim=(1e-3, 0.5))
fig.tight_layout()
