"""``interact``: a function of plain values wired to ipywidgets controls (imported lazily).

Set ``RBSL_LAB_NO_WIDGETS=1`` where no front end will ever draw the controls (the grader, the
notebook tests, the benchmark set it): the callback then runs once with the controls' initial
values and its result is displayed directly, with no ipywidgets Output widget. nbclient
occasionally deadlocks on an Output widget's messages (jupyter/nbclient issue 312); measured
here, a notebook's ``interact`` cell hung for the full timeout in about one run in ten.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any


def widgets_off() -> bool:
    """Whether ``RBSL_LAB_NO_WIDGETS`` is set to something other than ``""`` or ``0``."""
    return os.environ.get("RBSL_LAB_NO_WIDGETS", "").strip().lower() not in ("", "0", "false", "no")


def initial_values(function: Callable[..., Any], **controls: Any) -> dict[str, Any]:
    """The keyword arguments ipywidgets would first call ``function`` with for these controls."""
    import ipywidgets

    inter = ipywidgets.interactive(function, {"manual": True}, **controls)
    values = {w._kwarg: w.get_interact_value() for w in inter.kwargs_widgets}
    inter.close()
    return values


def interact(function: Callable[..., Any], **controls: Any) -> None:
    """Show ``function``'s result under controls and redraw it when they change.

    A thin wrapper over ``ipywidgets.interact`` so notebooks never import ipywidgets
    themselves: ``controls`` are what it accepts (``(lo, hi, step)`` tuples give sliders,
    lists give drop-downs, booleans check boxes, :func:`fixed` a constant). The function is
    called at once with the controls' initial values, so a notebook run without a front end
    still shows and tests the default view (see the module's note on ``RBSL_LAB_NO_WIDGETS``).
    Returns nothing, so a cell ending in ``interact(...)`` shows only the controls and result.
    """
    import ipywidgets

    if widgets_off():
        from IPython.display import display

        result = function(**initial_values(function, **controls))
        if result is not None:
            display(result)  # type: ignore[no-untyped-call]
        return
    ipywidgets.interact(function, **controls)


def fixed(value: Any) -> Any:
    """A value passed through to an ``interact`` callback unchanged (``ipywidgets.fixed``)."""
    import ipywidgets

    return ipywidgets.fixed(value)
