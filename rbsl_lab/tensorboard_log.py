"""TensorBoard event files beside ``metrics.jsonl``, so TensorBoard, W&B and Aim read a run.

With ``TrainConfig.tensorboard`` (``rbsl-lab train ... --tensorboard``) every line a run appends
to ``metrics.jsonl`` is also written as TensorBoard scalars to an event file beside it
(``<run>/events.out.tfevents.*``) under the same names (``loss/critic``, ``eval/success``, ...),
at step ``updates`` (the gradient updates so far); ``tensorboard --logdir`` on a sweep's folder
shows each run under its directory's name.
Periodic and final evaluations share the ``eval/...`` names, so the final one is the last point
of each ``eval/`` curve. ``metrics.jsonl`` stays the record: a resumed run deletes the event
files and writes them again from the lines it kept, then goes on, so the events always match
the file.

Needs the ``tensorboard`` package (``pip install rbsl_lab[tensorboard]``); it is imported only
when a run asks for event files. Point ``tensorboard --logdir ROOT --host 127.0.0.1`` at a run or
a sweep's folder; ``wandb sync --sync-tensorboard`` and Aim's TensorBoard converter read the same
files.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rbsl_lab.errors import RbslError
from rbsl_lab.runs import append_metrics, read_metrics

#: Glob of the event files in a run directory.
EVENTS_GLOB = "events.out.tfevents.*"

#: Keys of a metric line that are not scalars to plot.
_NOT_SCALARS = frozenset({"kind", "cycle", "updates"})


class TensorBoardMissingError(RbslError):
    """A run asked for event files but the ``tensorboard`` package is not installed."""


class MetricsLog:
    """Appends metric lines to ``metrics.jsonl`` and, if asked, to TensorBoard event files.

    Args:
        run_dir: The run directory.
        tensorboard: Also write event files under ``run_dir/tensorboard``.

    Raises:
        TensorBoardMissingError: ``tensorboard`` is asked for and not installed.
    """

    @staticmethod
    def check_available(tensorboard: bool) -> None:
        """Fail (before anything is written) if ``tensorboard`` is asked for and not installed.

        Raises:
            TensorBoardMissingError: naming the extra to install.
        """
        if tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter  # noqa: F401
            except ImportError as e:
                raise TensorBoardMissingError(
                    f"--tensorboard needs the tensorboard package ({e}); "
                    "install it with: pip install 'rbsl_lab[tensorboard]'"
                ) from None

    def __init__(self, run_dir: Path, tensorboard: bool) -> None:
        self.run_dir = run_dir
        self._writer: Any = None
        self.check_available(tensorboard)
        if tensorboard:
            from torch.utils.tensorboard import SummaryWriter

            for old in run_dir.glob(EVENTS_GLOB):  # a resumed run: the events are rebuilt from metrics.jsonl
                old.unlink()
            self._writer = SummaryWriter(log_dir=str(run_dir), flush_secs=10)
            for record in read_metrics(run_dir):
                self._scalars(record)
            self._writer.flush()

    def _scalars(self, record: dict[str, Any]) -> None:
        step = int(record["updates"])
        for name, value in record.items():
            if name not in _NOT_SCALARS and isinstance(value, int | float) and not isinstance(value, bool):
                self._writer.add_scalar(name, float(value), global_step=step)

    def __call__(self, record: dict[str, Any]) -> None:
        """Append ``record`` (a metric line with ``kind``, ``cycle`` and ``updates``)."""
        append_metrics(self.run_dir, record)
        if self._writer is not None:
            self._scalars(record)
            self._writer.flush()

    def close(self) -> None:
        """Flush and close the event file (a no-op without TensorBoard)."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None


def read_scalars(run_dir: Path) -> dict[str, list[tuple[int, float]]]:
    """Every scalar in a run's event files: ``{name: [(step, value), ...]}`` in step order.

    Raises:
        TensorBoardMissingError: ``tensorboard`` is not installed.
    """
    try:
        from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    except ImportError as e:
        raise TensorBoardMissingError(f"reading event files needs the tensorboard package ({e})") from None
    acc = EventAccumulator(str(run_dir), size_guidance={"scalars": 0})
    acc.Reload()
    return {tag: [(int(e.step), float(e.value)) for e in acc.Scalars(tag)] for tag in acc.Tags()["scalars"]}
