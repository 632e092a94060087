"""A small line chart in braille dots: a few series against the training cycle, plus limit lines."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

from rich.text import Text
from textual.widget import Widget

# dot (x, y) inside a 2 x 4 braille cell -> its bit
_BITS = {(0, 0): 0x01, (0, 1): 0x02, (0, 2): 0x04, (1, 0): 0x08, (1, 1): 0x10, (1, 2): 0x20, (0, 3): 0x40, (1, 3): 0x80}
_LABEL_WIDTH = 6


@dataclass(frozen=True)
class Series:
    """One line of the chart.

    Attributes:
        name: Legend text.
        xs: Cycles.
        ys: Values.
        color: A Rich colour.
    """

    name: str
    xs: tuple[float, ...]
    ys: tuple[float, ...]
    color: str


@dataclass(frozen=True)
class HLine:
    """A horizontal reference line (a constraint limit).

    Attributes:
        name: Legend text.
        y: Its value.
        color: A Rich colour.
    """

    name: str
    y: float
    color: str


class LineChart(Widget):
    """Series of (cycle, value) points drawn as braille lines, with y labels and a legend row."""

    DEFAULT_CSS = """
    LineChart { height: 12; min-height: 6; }
    """

    def __init__(self, title: str, y_range: tuple[float, float] | None = None, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self.title = title
        self.y_range = y_range
        self.series: list[Series] = []
        self.hlines: list[HLine] = []

    def set_data(self, series: list[Series], hlines: list[HLine] | None = None) -> None:
        """Replace what the chart shows."""
        self.series = series
        self.hlines = hlines or []
        self.refresh()

    def _bounds(self) -> tuple[float, float, float, float]:
        xs = [x for s in self.series for x in s.xs]
        ys = [y for s in self.series for y in s.ys] + [h.y for h in self.hlines]
        x0, x1 = (min(xs), max(xs)) if xs else (0.0, 1.0)
        if self.y_range is not None:
            y0, y1 = self.y_range
            y0, y1 = min([y0, *ys]), max([y1, *ys])
        else:
            y0, y1 = min([0.0, *ys]), max([1.0, *ys]) * 1.1
        return x0, x1, y0, y1

    def render(self) -> Text:
        """The chart as text, sized to the widget."""
        width, height = self.size.width, self.size.height
        legend = Text()
        for s in self.series:
            legend.append(" ━ ", style=s.color).append(s.name + " ")
        for h in self.hlines:
            legend.append(" ╌ ", style=h.color).append(h.name)
        legend.truncate(width, overflow="ellipsis")
        cols, rows = width - _LABEL_WIDTH - 1, height - 2
        if cols < 4 or rows < 2:
            return legend
        if not any(s.xs for s in self.series):
            return legend.append(f"\n  {self.title}: no evaluation yet", style="dim")
        x0, x1, y0, y1 = self._bounds()
        dw, dh = cols * 2, rows * 4
        bits = [[0] * cols for _ in range(rows)]
        colors: list[list[str | None]] = [[None] * cols for _ in range(rows)]

        def px(x: float) -> int:
            return round((x - x0) / (x1 - x0) * (dw - 1)) if x1 > x0 else dw // 2

        def py(y: float) -> int:
            return round((1 - (y - y0) / (y1 - y0)) * (dh - 1)) if y1 > y0 else dh // 2

        def dot(x: int, y: int, color: str) -> None:
            if 0 <= x < dw and 0 <= y < dh:
                bits[y // 4][x // 2] |= _BITS[(x % 2, y % 4)]
                colors[y // 4][x // 2] = color

        for s in self.series:
            pts = [(px(x), py(y)) for x, y in zip(s.xs, s.ys, strict=True)]
            for (ax, ay), (bx, by) in itertools.pairwise(pts):
                steps = max(abs(bx - ax), abs(by - ay), 1)
                for i in range(steps + 1):
                    dot(round(ax + (bx - ax) * i / steps), round(ay + (by - ay) * i / steps), s.color)
            for ax, ay in pts:  # each evaluation as a 2 x 2 block, visible on its own
                for ddx in (0, 1):
                    for ddy in (0, 1):
                        dot(ax + ddx - (ax == dw - 1), ay + ddy - (ay == dh - 1), s.color)
        hrows = {py(h.y) // 4: h for h in self.hlines}
        out = Text()
        out.append_text(legend)
        out.append("\n")
        for r in range(rows):
            label = ""
            if r == 0:
                label = f"{y1:.3g}"
            elif r == rows - 1:
                label = f"{y0:.3g}"
            elif r in hrows:
                label = f"{hrows[r].y:.3g}"
            out.append(f"{label:>{_LABEL_WIDTH}}┤", style="dim")
            # cells of one style in one span: a few per row instead of one per cell (the chart is
            # re-rendered whenever the run screen changes size or data; spans are what costs)
            run: list[str] = []
            run_style = ""
            for c in range(cols):
                if bits[r][c]:
                    char, style = chr(0x2800 + bits[r][c]), colors[r][c] or ""
                elif r in hrows:
                    char, style = "╌", hrows[r].color
                else:
                    char, style = " ", ""
                if style != run_style and run:
                    out.append("".join(run), style=run_style)
                    run = []
                run_style = style
                run.append(char)
            out.append("".join(run), style=run_style)
            out.append("\n")
        left, right = f"cycle {x0:g}", f"{x1:g}"
        gap = max(1, cols - len(left) - len(right))
        out.append(" " * _LABEL_WIDTH + "└" + left + " " * gap + right, style="dim")
        return out
