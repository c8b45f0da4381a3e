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
# # A pumping cycle offshore
#
# Kite, winch and spar platform in wave A: the kite reels out at the rated generator
# force from 600 to 1300 m, is depowered and reeled in, and the cycle repeats. We look at
# one cycle's length, force and power, at how the platform answers each phase, and at
# the cycle metrics the run computed. Run from the repository's root.

# %% tags=["parameters"]
duration_s = 900.0  # simulated time [s]: four complete cycles
out = "runs/tutorial_pumping"  # the run's output folder (replaced if it holds a run)

# %%
import matplotlib.pyplot as plt

import orchestrator.api as awe

run = awe.run_scenario(
    "scenarios/pumping_wave_a.yaml",
    out,
    overrides={"simulation.duration_s": duration_s},
    force=True,
)
s = run.summary
print(f"status {s['status']}, {s.get('n_cycles', 0)} complete cycles")
if s.get("n_cycles"):
    print(
        f"mean cycle power {s['cycle_power_mean_kW']:.0f} kW over cycles of "
        f"{s['cycle_duration_s']:.0f} s; reel-out {s['reel_out_duration_s']:.0f} s at "
        f"{s['reel_out_force_mean_kN']:.0f} kN, reel-in {s['reel_in_duration_s']:.0f} s "
        f"at {s['reel_in_force_mean_kN']:.0f} kN"
    )

# %% [markdown]
# The system run records every unit's outputs under the unit's name: the winch's
# tether length and power, the kite's tether force, the platform's sway.

# %%
d = run.data
fig, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 8))
for ax, (column, scale, label) in zip(
    axes,
    [
        ("winch.winch.tether_length", 1.0, "tether length [m]"),
        ("kite.tether_force.magnitude", 1e-3, "tether force [kN]"),
        ("winch.winch.tether_power", 1e-3, "power at the drum [kW]"),
        ("platform.platform.sway", 1.0, "platform sway [m]"),
    ],
    strict=True,
):
    ax.plot(d["t_s"], d[column] * scale)
    ax.set_ylabel(label)
axes[-1].set_xlabel("time [s]")
fig.tight_layout()

# %% [markdown]
# The platform's motion by phase of the complete cycles: the reel-out, with the kite
# flying figure-eights at full force, moves the platform most.

# %%
for phase in ("reel_out", "transition_out_in", "reel_in", "transition_in_out"):
    key = f"{phase}_platform_sway_std_m"
    if key in s:
        surge = s[f"{phase}_platform_surge_std_m"]
        print(f"{phase:18s} sway std {s[key]:.2f} m, surge std {surge:.2f} m")
