"""Wall time and peak memory of long coupled runs, this tree against another commit.

Usage: ``python benchmarks/bench_results.py [--base COMMIT] [--hours 2,24,72]
[--base-hours 2,24,72] [--repeat N] [--set KEY=VALUE ...]``

Runs ``awe-cosim run scenarios/wave_a_L900.yaml --set simulation.duration_s=... --set
coupling.backend=inprocess`` (output every 0.1 s, plots on, the default time-series file)
for each duration, each in its own process, and prints the process's wall time, its peak
resident memory (``ru_maxrss`` of that child), the stepping time (``stepping_time_s`` of the
summary: the master's loop with the recorder) and the ratio of the wall time to the
stepping time (of the base's run when there is one: its loop records into memory and
writes nothing, the simulation itself; ``wall/own``: over the run's own stepping time).
With ``--base``
the same runs of ``COMMIT`` (checked out into a temporary git worktree, its own packages
first on ``PYTHONPATH``) alternate with this tree's, so that both see the same machine
load, and the metrics of the two summaries are compared (every key but timings). Each
tree first makes a short run (``--warm-up-s``, not reported) that fills its numba cache:
the measured runs load the compiled kernels instead of compiling them (a kernel compiled
in the run can differ from the cached one in the last bits, and compiling takes seconds).
With ``--repeat N`` every run is made N times, alternating, and the medians follow. The
runs see the environment of an installed command (bytecode cached: the variable
``PYTHONDONTWRITEBYTECODE`` is dropped). Targets: total wall time within 1.3x of the
stepping time, peak memory below 400 MB and
independent of the duration.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SKIP = ("wall_time", "realtime", "init_time", "setup_time", "stepping_time", "scenario", "database")


def run(tree: Path, hours: float, out: Path, sets: list[str] = ()) -> dict[str, float]:
    """One run of ``tree``: wall time [s], peak RSS [MB], the summary's stepping time [s]."""
    env = dict(os.environ, PYTHONPATH=str(tree), OPENBLAS_NUM_THREADS="1", MPLBACKEND="Agg")
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # as installed: the bytecode is cached
    # the tree's own console script (its module moved between versions), called as the
    # installed script calls it
    entry = re.search(r'awe-cosim\s*=\s*"([\w.]+):(\w+)"', (tree / "pyproject.toml").read_text())
    module, func = entry.groups()
    cmd = [
        sys.executable,
        "-c",
        f"import sys; from {module} import {func} as m; sys.exit(m())",
        "run",
        str(tree / "scenarios" / "wave_a_L900.yaml"),
        "--out",
        str(out),
        "--no-progress",
        "--set",
        f"simulation.duration_s={hours * 3600:g}",
        "--set",
        "coupling.backend=inprocess",
        *(a for kv in sets for a in ("--set", kv)),
    ]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=tree, env=env, stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    if status != 0:
        raise SystemExit(f"{tree}: run of {hours} h failed (status {status})")
    summary = json.loads((out / "summary.json").read_text())
    return {
        "wall_s": wall,
        "peak_mb": usage.ru_maxrss / 1024.0,
        # (an earlier tree's summary has no stepping_time_s: its wall_time_s was the stepping)
        "stepping_s": summary.get("stepping_time_s", summary["wall_time_s"]),
        "summary": summary,
    }


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = v
    return out


def same_metrics(a: dict, b: dict) -> list[str]:
    """The keys whose values differ between two summaries (timings and paths aside)."""
    fa, fb = _flat(a), _flat(b)
    keys = set(fa) & set(fb)
    return sorted(k for k in keys if not any(s in k for s in SKIP) and fa[k] != fb[k])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", help="the commit to compare with")
    ap.add_argument("--hours", default="2,24,72", help="durations of this tree's runs [h]")
    ap.add_argument("--base-hours", default="2,24,72", help="durations of the base's runs [h]")
    ap.add_argument(
        "--set", action="append", default=[], help="a scenario override for every run (KEY=VALUE)"
    )
    ap.add_argument(
        "--warm-up-s",
        type=float,
        default=900.0,
        help="length of each tree's first, unreported run [s] (0: none)",
    )
    ap.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="runs of each tree and duration, alternating (each printed; then the median)",
    )
    args = ap.parse_args()
    hours = [float(h) for h in args.hours.split(",")]
    base_hours = {float(h) for h in args.base_hours.split(",")} if args.base else set()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        base = tmp / "base"
        if args.base:
            subprocess.run(
                ["git", "worktree", "add", "--detach", str(base), args.base],
                cwd=ROOT,
                check=True,
                capture_output=True,
            )
        try:
            if args.warm_up_s > 0:
                for tree in (base, ROOT) if args.base else (ROOT,):
                    run(tree, args.warm_up_s / 3600.0, tmp / f"warm_{tree.name}", args.set)
            for h in hours:
                for k in range(args.repeat):
                    b = None
                    if h in base_hours:
                        b = run(base, h, tmp / f"base_{h:g}_{k}", args.set)
                    t = run(ROOT, h, tmp / f"this_{h:g}_{k}", args.set)
                    differ = same_metrics(b["summary"], t["summary"]) if b else None
                    rows.append((h, b, t, differ))
        finally:
            if args.base:
                subprocess.run(
                    ["git", "worktree", "remove", "--force", str(base)], cwd=ROOT, check=False
                )
    print("wave_a_L900, in-process units, output every 0.1 s, plots on", *args.set)
    print(
        f"{'tree':10s} {'hours':>5s} {'wall [s]':>9s} {'stepping [s]':>13s} "
        f"{'wall/stepping':>14s} {'wall/own':>9s} {'peak [MB]':>10s}  metrics"
    )
    for h, b, t, differ in rows:
        for name, r in (("base", b), ("this tree", t)):
            if r is None:
                continue
            # this tree's wall time against the base's stepping (pure simulation and
            # recording in memory), when the base ran
            step = (b or r)["stepping_s"]
            ratio = r["wall_s"] / step if step > 0 else math.nan
            note = ""
            if name == "this tree" and differ is not None:
                note = "equal to the base"
                if differ:
                    note = f"{len(differ)} differ ({', '.join(differ[:3])}, ...)"
            own = r["wall_s"] / r["stepping_s"] if r["stepping_s"] > 0 else math.nan
            print(
                f"{name:10s} {h:5g} {r['wall_s']:9.1f} {r['stepping_s']:13.1f} "
                f"{ratio:14.2f} {own:9.2f} {r['peak_mb']:10.0f}  {note}"
            )
    if args.repeat > 1:
        print(f"median of {args.repeat} runs (of each ratio on its own):")
        for h in hours:
            mine = [r for r in rows if r[0] == h]
            for name, pick in (("base", 1), ("this tree", 2)):
                runs = [r[pick] for r in mine if r[pick] is not None]
                if not runs:
                    continue
                steps = [(r[1] or r[pick])["stepping_s"] for r in mine]
                med = statistics.median
                print(
                    f"{name:10s} {h:5g} {med(x['wall_s'] for x in runs):9.1f} "
                    f"{med(x['stepping_s'] for x in runs):13.1f} "
                    f"{med(x['wall_s'] / s for x, s in zip(runs, steps, strict=True)):14.2f} "
                    f"{med(x['wall_s'] / x['stepping_s'] for x in runs):9.2f} "
                    f"{med(x['peak_mb'] for x in runs):10.0f}"
                )
    if args.base:
        print(f"base: {args.base}")


if __name__ == "__main__":
    main()
