"""A sweep's runs as Ray tasks (``rbsl-lab sweep --backend ray [--address ADDR]``), one task per run.

The grid, the run directories and the resume rules are those of :mod:`rbsl_lab.sweep`: finished
runs are skipped, unfinished ones resumed, and each run is the same computation as on the local
pool (one torch thread, the same seed), so it writes the same ``metrics.jsonl``. A run that fails
is reported (:class:`RunFailure`) and the others go on; with shared files, a run that another
process owns (another sweep, ``train``, the terminal app) is skipped, as on the local pool.

Where the run directories live:

* ``files="shared"`` (default): every node sees the sweep's ``out`` folder at the same path (a
  local Ray instance, or a cluster on a shared file system); tasks write their run directories
  in place, as the local pool does.
* ``files="copy"``: no shared file system. A task receives the run directory as the driver has
  it (empty, or a killed run's files), trains or resumes it in a temporary folder on its node,
  and returns the whole directory as a tar archive; the driver unpacks it beside the final
  place and renames it in. A run killed while on a node starts again from what the driver had.

The training data must be on every node: the shipped datasets come with the package; a
``data_dir`` must exist at the same path on each node.

Ray is an optional extra (``pip install 'rbsl_lab[ray]'``), imported only when this backend runs.
A local instance (no address) is started with ``workers`` CPUs on 127.0.0.1 without its
dashboard or usage reporting (``RAY_USAGE_STATS_ENABLED=0`` unless set) and shut down at the
end; with an address, the sweep joins that cluster.
"""

from __future__ import annotations

import io
import os
import shutil
import tarfile
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rbsl_lab.errors import RbslError
from rbsl_lab.sweep import RunFailure, RunOutcome, SweepItem, run_item, run_one

__all__ = ["FILES_MODES", "RayMissingError", "RunFailure", "run_sweep_ray"]

FILES_MODES: tuple[str, ...] = ("shared", "copy")


class RayMissingError(RbslError):
    """``--backend ray`` without Ray installed."""


def _pack(run_dir: Path) -> bytes:
    """``run_dir``'s files as an uncompressed tar (paths relative to ``run_dir``)."""
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w") as tar:
        if run_dir.exists():
            for path in sorted(run_dir.rglob("*")):
                if path.is_file() and not path.name.startswith("."):
                    tar.add(path, arcname=str(path.relative_to(run_dir)), recursive=False)
    return buf.getvalue()


def _unpack(data: bytes, into: Path) -> None:
    with tarfile.open(fileobj=io.BytesIO(data), mode="r") as tar:
        tar.extractall(into, filter="data")


def _run_copied(item: SweepItem, data_dir: Path | None, files: bytes) -> tuple[dict[str, Any], bytes]:
    """Train or resume ``item`` in a temporary folder from the driver's files; return them after."""
    with tempfile.TemporaryDirectory(prefix="rbsl_lab_ray_") as tmp:
        run_dir = Path(tmp) / item.run_dir.name
        run_dir.mkdir()
        _unpack(files, run_dir)
        summary = run_one(SweepItem(item.cfg, run_dir), data_dir)
        return summary, _pack(run_dir)


def _install(item: SweepItem, packed: bytes) -> None:
    """Replace the driver's ``item.run_dir`` by the returned files (unpacked beside it, renamed in)."""
    final = item.run_dir
    final.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{final.name}.", dir=final.parent))
    try:
        _unpack(packed, staging)
        old = final.with_name(f".{final.name}.old")
        if final.exists():
            final.rename(old)
        staging.rename(final)
        shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _last_line(exc: BaseException) -> str:
    lines = [line for line in str(exc).strip().splitlines() if line.strip()]
    return lines[-1] if lines else type(exc).__name__


def run_sweep_ray(
    items: list[SweepItem],
    data_dir: Path | None = None,
    address: str | None = None,
    workers: int = 2,
    files: str = "shared",
    on_done: Callable[[SweepItem, dict[str, Any]], None] | None = None,
    on_fail: Callable[[RunFailure], None] | None = None,
) -> tuple[list[dict[str, Any]], list[RunFailure]]:
    """Run every unfinished item as one Ray task each.

    Args:
        items: The sweep (:func:`rbsl_lab.sweep.plan`).
        data_dir: Dataset folder (default: the shipped datasets), at this path on every node.
        address: A Ray cluster's address (``ray://HOST:10001`` or ``HOST:6379``); ``None``: use
            the Ray instance this process has initialised, else start a local one.
        workers: CPUs of a local instance (one run per CPU; ignored with ``address``).
        files: ``"shared"`` or ``"copy"`` (module docstring).
        on_done: Called with each finished run and its summary.
        on_fail: Called with each failed run.

    Returns:
        ``(summaries of the runs that finished, failures)``.

    Raises:
        RayMissingError: Ray is not installed.
        ValueError: unknown ``files`` mode.
    """
    if files not in FILES_MODES:
        raise ValueError(f"unknown files mode {files!r}; valid: {', '.join(FILES_MODES)}")
    try:
        import ray
    except ImportError as e:
        raise RayMissingError(f"--backend ray needs Ray ({e}); install it with: pip install 'rbsl_lab[ray]'") from None
    todo = [it for it in items if not (it.run_dir / "summary.json").exists()]
    started = False
    if address is not None:
        ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
    elif not ray.is_initialized():
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # a local instance reports nothing anywhere
        ray.init(
            num_cpus=workers, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False
        )  # fmt: skip
        started = True
    results: list[dict[str, Any]] = []
    failures: list[RunFailure] = []
    try:
        pending: dict[Any, SweepItem]
        if files == "shared":
            in_place = ray.remote(num_cpus=1, max_retries=0)(run_item)  # a run another process owns: skipped
            pending = {in_place.remote(it, data_dir): it for it in todo}
        else:
            copied = ray.remote(num_cpus=1, max_retries=0)(_run_copied)
            pending = {copied.remote(it, data_dir, _pack(it.run_dir)): it for it in todo}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                it = pending.pop(ref)
                try:
                    out = ray.get(ref)
                except Exception as exc:  # a run's failure is reported; the sweep goes on
                    out = RunOutcome(it, "failed", message=_last_line(exc))
                if isinstance(out, RunOutcome) and out.status != "done":
                    if out.status == "failed":
                        failure = RunFailure(it, out.message)
                        failures.append(failure)
                        if on_fail:
                            on_fail(failure)
                    continue  # skipped: another process trains it or has finished it
                if files == "copy":
                    summary, packed = out
                    _install(it, packed)
                else:
                    summary = out.summary if isinstance(out, RunOutcome) else out
                results.append(summary)
                if on_done:
                    on_done(it, summary)
    finally:
        if started:
            ray.shutdown()
    return results, failures
