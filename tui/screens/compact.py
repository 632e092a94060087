"""Small terminals (80 x 24): inputs and menus lose their borders so every field still fits."""

from __future__ import annotations

from typing import Any

from textual.screen import Screen
from textual.widgets import Button, Input, Select

#: Below this many rows, screens switch to compact inputs, menus and buttons.
COMPACT_BELOW = 34


def apply_compact(screen: Screen[Any], height: int) -> None:
    """Set the ``compact`` class on ``screen`` and ``compact`` on its inputs, menus and buttons."""
    compact = height < COMPACT_BELOW
    screen.set_class(compact, "compact")
    for widget in screen.query("Input, Select, Button"):
        if isinstance(widget, Input | Select | Button):
            widget.compact = compact
