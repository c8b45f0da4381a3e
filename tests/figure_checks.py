"""Layout checks of a rendered matplotlib figure (shared by the figure tests).

:func:`check_figure` works on the Agg renderer's extents: every visible text lies inside
the figure (tick labels: those drawn); annotation texts overlap neither one another nor a
legend; figure-level texts (a note, the provenance footer) overlap neither an axes nor
one another; no legend covers a title; limits are finite (positive on a log axis); a log PSD
axis spans a bounded number of decades; every axis with data has its unit in brackets
(a shared x axis labelled once), brackets balanced; a spectrum is over frequency in Hz.
"""

from __future__ import annotations

import math
import re

from matplotlib.legend import Legend
from matplotlib.text import Text

from orchestrator.analysis import plots

UNIT = re.compile(r"\[[^\[\]]+\]")


def _texts(fig) -> list[Text]:
    return [
        t
        for t in fig.findobj(Text)
        if t.get_visible()
        and t.get_text().strip()
        and t.figure is not None
        and (t.axes is None or t.axes.get_visible())
    ]


def _overlap(a, b) -> bool:
    return a.x0 < b.x1 - 1 and b.x0 < a.x1 - 1 and a.y0 < b.y1 - 1 and b.y0 < a.y1 - 1


def check_figure(fig) -> None:
    """The layout checks of the module docstring; raises AssertionError naming the text."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    box = fig.bbox
    ticks = set()
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            for tick in (*axis.get_major_ticks(), *axis.get_minor_ticks()):
                ticks.update((id(tick.label1), id(tick.label2)))
            if ax.get_visible():  # the tick labels drawn (those inside the view limits)
                e = axis.get_tightbbox(renderer)
                if e is not None:
                    assert e.x0 >= box.x0 - 1 and e.x1 <= box.x1 + 1, "tick labels clipped"
                    assert e.y0 >= box.y0 - 1 and e.y1 <= box.y1 + 1, "tick labels clipped"
    for t in _texts(fig):
        if id(t) in ticks:
            continue
        e = t.get_window_extent(renderer)
        inside = e.x0 >= box.x0 - 1 and e.x1 <= box.x1 + 1 and e.y0 >= box.y0 - 1
        assert inside and e.y1 <= box.y1 + 1, f"text {t.get_text()!r} outside the figure"
        text = t.get_text()
        assert text.count("[") == text.count("]"), f"unbalanced brackets in {text!r}"
    legends = [leg for leg in fig.findobj(Legend) if leg.get_visible()]
    notes = [t for t in fig.texts if t.get_visible() and t.get_text().strip()]
    for i, note in enumerate(notes):  # a figure-level note overlaps no axes (with its
        e = note.get_window_extent(renderer)  # labels) and no other note
        for ax in fig.axes:
            if ax.get_visible():
                assert not _overlap(e, ax.get_tightbbox(renderer)), (
                    f"figure text {note.get_text()!r} over an axes"
                )
        for other in notes[i + 1 :]:
            assert not _overlap(e, other.get_window_extent(renderer)), (
                f"figure texts {note.get_text()!r} and {other.get_text()!r} overlap"
            )
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        notes = [t for t in ax.texts if t.get_visible() and t.get_text().strip()]
        extents = [t.get_window_extent(renderer) for t in notes]
        for i in range(len(notes)):
            for j in range(i + 1, len(notes)):
                assert not _overlap(extents[i], extents[j]), (
                    f"texts {notes[i].get_text()!r} and {notes[j].get_text()!r} overlap"
                )
            for leg in legends:
                assert not _overlap(extents[i], leg.get_window_extent(renderer)), (
                    f"text {notes[i].get_text()!r} under a legend"
                )
        if ax.get_title():
            title = ax.title.get_window_extent(renderer)
            for leg in legends:
                assert not _overlap(title, leg.get_window_extent(renderer)), (
                    f"a legend covers the title {ax.get_title()!r}"
                )
        for lim, scale in ((ax.get_xlim(), ax.get_xscale()), (ax.get_ylim(), ax.get_yscale())):
            assert all(math.isfinite(v) for v in lim), f"non-finite limits {lim}"
            if scale == "log":
                assert min(lim) > 0
        has_data = bool(ax.lines or ax.collections)
        xlabel = ax.get_xlabel()
        if not xlabel:  # a shared (or twin) x axis is labelled once
            shared = ax.get_shared_x_axes().get_siblings(ax)
            xlabel = next((a.get_xlabel() for a in shared if a.get_xlabel()), "")
        if has_data:
            for label in (xlabel, ax.get_ylabel()):
                assert UNIT.search(label), f"axis label {label!r} without a unit"
        if ax.get_yscale() == "log" and "PSD" in ax.get_ylabel():
            lo, hi = ax.get_ylim()
            assert math.log10(hi / lo) <= plots.PSD_DECADES + 1
        if "PSD" in ax.get_ylabel() or "S(f)" in ax.get_ylabel():
            assert xlabel == "frequency [Hz]"
