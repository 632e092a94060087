"""``interact``: a function of plain values wired to ipywidgets controls (imported lazily)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


def interact(function: Callable[..., Any], **controls: Any) -> None:
    """Show ``function``'s result under controls and redraw it when they change.

    A thin wrapper over ``ipywidgets.interact`` so notebooks never import ipywidgets
    themselves: ``controls`` are what it accepts (``(lo, hi, step)`` tuples give sliders,
    lists give drop-downs, booleans check boxes, ``fixed(x)`` a constant). The function is
    called once at once with the controls' initial values, so a notebook run without a front
    end (fast mode, the grader) still shows and tests the default view.

    Returns nothing, so a notebook cell ending in ``interact(...)`` shows only the controls
    and the result.
    """
    import ipywidgets

    ipywidgets.interact(function, **controls)


def fixed(value: Any) -> Any:
    """A value passed through to an ``interact`` callback unchanged (``ipywidgets.fixed``)."""
    import ipywidgets

    return ipywidgets.fixed(value)
