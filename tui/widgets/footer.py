"""The key bar at the bottom of every screen, rebuilt only when the keys it shows change."""

from __future__ import annotations

from typing import Any

from textual.app import ComposeResult
from textual.binding import Binding
from textual.screen import Screen
from textual.widgets import Footer

_Keys = tuple[tuple[str, Binding, bool, str], ...]


class KeysFooter(Footer):
    """Textual's :class:`~textual.widgets.Footer`, without rebuilding identical keys.

    Textual's footer recomposes its keys (a dozen widgets, each styled anew) whenever the
    screen's bindings may have changed: on every focus change and every time its screen is
    shown or hidden. Opening a run and closing it did that several times per screen, a good
    part of the key press. This one recomposes only when what it would show differs from what
    it shows: another key, description, enabled state or tooltip.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._keys_shown: _Keys | None = None

    def _keys(self, screen: Screen[Any]) -> _Keys:
        palette = self.app.COMMAND_PALETTE_BINDING
        return tuple(
            (key, active.binding, active.enabled, active.tooltip)
            for key, active in screen.active_bindings.items()
            if active.binding.show or key == palette
        )

    def compose(self) -> ComposeResult:
        """Textual's keys, remembering which they are."""
        self._keys_shown = self._keys(self.screen) if getattr(self, "_bindings_ready", True) else None
        yield from super().compose()

    def bindings_changed(self, screen: Screen[Any]) -> None:
        """Recompose, unless the keys to show are the ones shown."""
        if (
            self._keys_shown is not None
            and self.is_attached
            and screen is self.screen
            and self._keys(screen) == self._keys_shown
        ):
            return
        super().bindings_changed(screen)
