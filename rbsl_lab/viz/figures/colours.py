"""Colours shared by every figure: one per algorithm, and rgb/rgba strings for plotly."""

from __future__ import annotations

#: One colour per algorithm, the same in every figure.
ALGO_COLOURS: dict[str, str] = {
    "rbsl": "#d62728",
    "wgcsl": "#1f77b4",
    "gcsl": "#2ca02c",
    "gofar": "#9467bd",
    "amlag": "#ff7f0e",
}


def rgb(c: tuple[float, float, float]) -> str:
    """``"rgb(r, g, b)"`` of an RGB triple in [0, 1]."""
    return "rgb({}, {}, {})".format(*(round(x * 255) for x in c))


def rgba(hex_colour: str, alpha: float) -> str:
    """``"rgba(r, g, b, alpha)"`` of a ``#rrggbb`` colour."""
    h = hex_colour.lstrip("#")
    r, g, b = (int(h[i : i + 2], 16) for i in (0, 2, 4))
    return f"rgba({r}, {g}, {b}, {alpha})"
