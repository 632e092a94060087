"""A DataTable whose drawn cells follow its measured column widths."""

from __future__ import annotations

from typing import Any

from textual import events
from textual.widgets import DataTable


class Table(DataTable[Any]):
    """Textual's DataTable, with its render caches dropped once it has measured new cells.

    A DataTable measures the cells added since the last idle event on the next one, and caches
    every cell and line it draws under a counter that measuring leaves alone. A frame drawn
    between adding rows and that idle event (a busy machine, a worker's rows landing just
    before a repaint) is then kept: the header stays at its label's width, narrower than the
    column under it, until something else clears the caches. Clearing them after a measuring
    idle costs one redraw of the rows in view.
    """

    @property
    def unmeasured(self) -> bool:
        """Whether cells added or changed since the last idle event still wait to be measured."""
        return bool(getattr(self, "_require_update_dimensions", False) or getattr(self, "_updated_cells", ()))

    async def _on_idle(self, event: events.Idle) -> None:
        # Textual calls every class's handler up the MRO, this one before DataTable's (which
        # measures): the caches are dropped just after it, as the next thing this widget does.
        if self.unmeasured:
            self.call_next(self._drop_caches)

    def _drop_caches(self) -> None:
        clear = getattr(self, "_clear_caches", None)
        if clear is not None:  # a Textual without it: its own caches, left alone
            clear()
            self.refresh()
