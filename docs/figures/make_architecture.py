"""Draw the package-level import graph of the project: ``docs/figures/architecture.png``.

The layers and their order are read from the ``layers`` contract of ``pyproject.toml``
([tool.importlinter], id ``layers``); the arrows are the direct imports between the
packages, found by grimp in the source tree (an arrow A -> B: some module of A imports
some module of B). The FMU slave scripts of ``fmus/`` are no package: they load a
bundled copy of their physics package by name at run time, and
``orchestrator.interop.fmu_build`` stages them into FMUs; both links are found by
looking for the names in the sources and drawn dashed.

Run from anywhere: ``python docs/figures/make_architecture.py``.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
OUT = Path(__file__).resolve().parent / "architecture.png"
PHYSICS = ("kite_unit", "platform_unit")

# Colours of the layer bands (top to bottom) and of the arrows.
BAND = ("#e8eef7", "#eef3e6", "#f6eee2", "#f3e7ee", "#e6f2f2", "#eeeeee")
PHYSICS_FILL, FMUS_FILL = "#dff0d8", "#fcf3cf"
DOWN, TO_PHYSICS, WRONG, LOOSE = "#4a4a4a", "#3c8d40", "#c0392b", "#8e6c1f"


def layer_rows() -> list[tuple[list[str], str]]:
    """The layers of the ``layers`` contract, top to bottom: (package names, separator)
    with separator ``|`` (independent siblings) or ``:`` (may import each other)."""
    from importlinter.api import read_configuration

    config = read_configuration(str(ROOT / "pyproject.toml"))
    contract = next(c for c in config["contracts_options"] if c["id"] == "layers")
    rows = []
    for entry in contract["layers"]:
        sep = ":" if ":" in entry else "|"
        names = [p.strip().removeprefix("orchestrator.") for p in entry.split(sep)]
        rows.append((names, sep))
    return rows


def package_imports(packages: list[str]) -> set[tuple[str, str]]:
    """Direct imports (importer, imported) between ``packages`` (short names: the
    orchestrator's subpackages without their prefix, and the physics packages)."""
    import grimp

    sys.path.insert(0, str(ROOT))
    graph = grimp.build_graph("orchestrator", *PHYSICS, cache_dir=None)
    full = {p: p if p in PHYSICS else f"orchestrator.{p}" for p in packages}
    return {
        (a, b)
        for a in packages
        for b in packages
        if a != b
        and graph.direct_import_exists(importer=full[a], imported=full[b], as_packages=True)
    }


def _names_in(path: Path) -> set[str]:
    """The string constants of a source file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    nodes = ast.walk(tree)
    return {n.value for n in nodes if isinstance(n, ast.Constant) and isinstance(n.value, str)}


def fmu_links() -> set[tuple[str, str]]:
    """(fmus, physics package) for each package a slave script loads by name, and
    (interop, fmus) if the FMU builder names the ``fmus`` folder."""
    links = set()
    for script in sorted((ROOT / "fmus").glob("*_slave.py")):
        links |= {("fmus", p) for p in PHYSICS if p in _names_in(script)}
    if "fmus" in _names_in(ROOT / "orchestrator" / "interop" / "fmu_build.py"):
        links.add(("interop", "fmus"))
    return links


def draw(rows, imports, loose) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

    # positions: the layers in bands, x spread so long arrows pass between the boxes
    w, h, row_h = 1.55, 0.52, 1.2
    legend_top = 6.6 - (len(rows) - 1) * row_h - 0.75  # the legend below the last band
    bottom = min(-0.9, legend_top - 0.75)
    fig = Figure(figsize=(11.5, 8.6 / 8.3 * (7.4 - bottom)), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, 11.5)
    ax.set_ylim(bottom, 7.4)
    ax.axis("off")

    x_of = {
        1: [3.6],
        2: [2.6, 5.2],
        3: [1.2, 3.9, 6.6],
    }
    pos: dict[str, tuple[float, float]] = {}
    layer_of: dict[str, int] = {}
    for i, (names, sep) in enumerate(rows):
        y = 6.6 - i * row_h
        xs = x_of[len(names)] if len(names) > 1 else [3.9 if i % 2 else 3.3]
        band = FancyBboxPatch(
            (0.15, y - 0.5),
            7.7,
            1.0,
            boxstyle="round,pad=0,rounding_size=0.08",
            fc=BAND[i % len(BAND)],
            ec="none",
            zorder=0,
        )
        ax.add_patch(band)
        label = f" {sep} ".join(names)
        note = {":": "may import each other", "|": "independent"}[sep] if len(names) > 1 else ""
        head = f"layer {i + 1}" + (f": {label} ({note})" if note else "")
        ax.text(0.25, y + 0.38, head, fontsize=8, color="#555555", va="center")
        for name, x in zip(names, xs, strict=True):
            pos[name] = (x, y)
            layer_of[name] = i
    # beside the layers: the FMU slave scripts and the physics packages
    pos["fmus"] = (9.7, 6.6 - 2 * row_h)
    pos["kite_unit"] = (9.0, 6.6 - 3.6 * row_h)
    pos["platform_unit"] = (10.4, 6.6 - 4.6 * row_h)
    side = FancyBboxPatch(
        (8.15, 6.6 - 5.2 * row_h),
        3.2,
        4.0 * row_h,
        boxstyle="round,pad=0,rounding_size=0.08",
        fc="#f7fbf5",
        ec="#b9d7b0",
        ls="--",
        zorder=0,
    )
    ax.add_patch(side)
    ax.text(9.75, 6.6 - 1.35 * row_h, "beside the layers", fontsize=8, color="#666666", ha="center")

    boxes = {}
    for name, (x, y) in pos.items():
        fill = PHYSICS_FILL if name in PHYSICS else FMUS_FILL if name == "fmus" else "white"
        box = FancyBboxPatch(
            (x - w / 2, y - h / 2),
            w,
            h,
            boxstyle="round,pad=0.02,rounding_size=0.1",
            fc=fill,
            ec="#333333",
            lw=1.2,
            zorder=3,
        )
        ax.add_patch(box)
        boxes[name] = box
        text = name if name in PHYSICS or name == "fmus" else f"orchestrator.\n{name}"
        if name == "fmus":
            text = "fmus/\n(slave scripts)"
        ax.text(x, y, text, ha="center", va="center", fontsize=9, zorder=4, linespacing=1.05)

    mid_x = 3.9

    def arrow(a: str, b: str, color: str, style: str = "-", lw: float = 1.1) -> None:
        (xa, ya), (xb, yb) = pos[a], pos[b]
        layered = a in layer_of and b in layer_of
        span = abs(layer_of[a] - layer_of[b]) if layered else 0
        rad = 0.0
        if span >= 2 and ya != yb:
            # bow outwards (away from the middle of the layers) so the arrow passes the boxes
            outward = 1.0 if (xa + xb) / 2 >= mid_x else -1.0
            rad = -outward * 0.12 * span * (1.0 if yb < ya else -1.0)
        if ya == yb:
            rad = 0.35  # the two directions of a sibling pair as two arcs
        ax.add_patch(
            FancyArrowPatch(
                (xa, ya),
                (xb, yb),
                patchA=boxes[a],
                patchB=boxes[b],
                connectionstyle=f"arc3,rad={rad}",
                arrowstyle="-|>",
                mutation_scale=11,
                color=color,
                lw=lw,
                ls=style,
                shrinkA=1,
                shrinkB=1,
                zorder=2,
                alpha=0.85,
            )
        )

    for a, b in sorted(imports):
        if b in PHYSICS:
            arrow(a, b, TO_PHYSICS, lw=0.9)
        elif a in layer_of and b in layer_of and layer_of[a] >= layer_of[b]:
            siblings = layer_of[a] == layer_of[b] and rows[layer_of[a]][1] == ":"
            arrow(a, b, DOWN if siblings else WRONG, lw=1.6 if not siblings else 1.1)
        else:
            arrow(a, b, DOWN)
    for a, b in sorted(loose):
        arrow(a, b, LOOSE, style="--")

    legend = [
        (DOWN, "-", "imports (a module of the tail imports one of the head)"),
        (TO_PHYSICS, "-", "imports of a physics package"),
        (
            LOOSE,
            "--",
            "by name at run time: a slave script loads a bundled copy of its "
            "physics package; interop.fmu_build stages fmus/ into FMUs",
        ),
        (WRONG, "-", "an import against the layers (none when the contracts are kept)"),
    ]
    for j, (color, style, text) in enumerate(legend):
        y = min(-0.15, legend_top) - j * 0.19
        ax.plot([0.3, 0.8], [y, y], color=color, ls=style, lw=1.4)
        ax.text(0.9, y, text, fontsize=8, va="center")
    ax.text(
        0.25,
        7.2,
        "offshore-awe-cosim: packages and their direct imports (grimp); layers from the "
        "import-linter contract, higher layers import lower ones",
        fontsize=10,
        weight="bold",
        va="center",
    )
    fig.savefig(OUT)


def main() -> None:
    rows = layer_rows()
    packages = [n for names, _ in rows for n in names] + list(PHYSICS)
    imports = package_imports(packages)
    draw(rows, imports, fmu_links())
    print(f"{OUT.relative_to(ROOT)}: {len(imports)} package imports")


if __name__ == "__main__":
    main()
