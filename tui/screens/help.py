"""The help screen: every key of every screen and what a run's states mean."""

from __future__ import annotations

from typing import ClassVar

from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Markdown

HELP = """\
# rbsl-lab tui

Launch, watch and compare training runs. Runs are `rbsl-lab train` processes that write their
own run directories under the root; the app only reads them, so quitting it leaves runs running
and reopening it finds them again. **ctrl+p** opens the command palette (every action below).

## Runs (home)
| key | action |
|---|---|
| n | new run or grid |
| enter | open the highlighted run |
| c / r | cancel (asks first; SIGTERM, resumable) / resume the highlighted run |
| s / d | summary (Table I) / datasets |
| / | filter by words; the three menus filter by task, algorithm, status; esc clears |
| o / O | sort by the next column / reverse (or click a column's header) |

## A run
| key | action |
|---|---|
| 1 2 3 4 | curves / config / log / evaluations kept |
| c / r | cancel (asks first) / resume |
| e | evaluate its checkpoints (another limit l, pi_g only); each result is kept (tab 4) |
| v | render its final episodes as a 3-D HTML page (`rbsl-lab render`) |
| esc or backspace | back (backspace at once: the terminal's ESC waits 0.1 s for a key sequence) |

## Summary
| key | action |
|---|---|
| b | final or best periodic evaluation |
| m / x | export Markdown / CSV (written under the root) |

## States
| state | meaning |
|---|---|
| queued | waiting in the app's queue (in memory only: not on disk) |
| running | its process is alive and owns the directory (`status.json`) |
| done | finished: `summary.json` holds the final and best evaluations (a damaged log is noted under the table) |
| failed | ended with an error (its line is shown); resume retries |
| cancelled | stopped by SIGTERM (cancel, or quit with *stop*); resumable |
| interrupted | its process died without finishing (killed, Ctrl-C); resumable |
| unreadable | its files do not parse; the app leaves it alone |

**ctrl+q** quits; with runs of its own active (or queued) it asks whether to keep them running or
stop them. Runs that others started (a sweep, another terminal) are never stopped by quitting.
"""


class HelpScreen(ModalScreen[None]):
    """Keys and states."""

    CSS_PATH = "help.tcss"
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("escape", "dismiss(None)", "Close"),
        Binding("q", "dismiss(None)", "Close", show=False),
        Binding("f1", "dismiss(None)", "Close", show=False),
    ]

    def compose(self) -> ComposeResult:
        """The help text, scrollable."""
        with VerticalScroll(id="help"):
            yield Markdown(HELP)
