"""The new-run form's fields checked with the command line's own rules, and the runs they make.

Pure Python (no Textual). Each field is checked on its own, so every wrong one gets its own
message; then ``rbsl_lab.sweep.plan`` names the run directories exactly as ``rbsl-lab sweep``
does, and each planned run is classified against what is on disk (new, resume, finished,
running, or in the way).
"""

from __future__ import annotations

import json
import shlex
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rbsl_lab.errors import RbslError
from rbsl_lab.run_state import read_state

#: The form's fields, then ``plan`` for a message about the grid as a whole.
FIELDS: tuple[str, ...] = ("algos", "tasks", "mixes", "seeds", "preset", "variant", "sets", "plan")


@dataclass(frozen=True)
class FormValues:
    """The raw text of the new-run form.

    Attributes:
        algos: Comma-separated algorithms.
        tasks: Comma-separated tasks (or ``all``).
        mixes: Comma-separated expert-random mixtures.
        seeds: Comma-separated seeds.
        preset: ``smoke``, ``tiny``, ``small`` or ``paper``.
        variant: ``paper`` or ``release``.
        sets: ``FIELD=VALUE`` overrides separated by spaces (as ``--set`` takes them).
    """

    algos: str = "rbsl"
    tasks: str = "reach"
    mixes: str = "0.1-0.9"
    seeds: str = "0"
    preset: str = "tiny"
    variant: str = "paper"
    sets: str = ""


@dataclass(frozen=True)
class PlannedRun:
    """One run the form would launch.

    Attributes:
        run_dir: Its run directory.
        action: ``train`` (new), ``resume``, ``skip-done`` or ``skip-running``.
        argv: Its ``rbsl-lab train`` arguments (``train --resume DIR`` for a resume).
        cfg: ``(algo, task, mix, seed)``.
    """

    run_dir: Path
    action: str
    argv: list[str]
    cfg: tuple[str, str, str, int]


@dataclass
class Checked:
    """The form's verdict.

    Attributes:
        errors: Field name -> its message (empty when the form is valid).
        runs: The planned runs (empty with errors).
    """

    errors: dict[str, str] = field(default_factory=dict)
    runs: list[PlannedRun] = field(default_factory=list)

    def counts(self) -> dict[str, int]:
        """Planned runs per action."""
        out: dict[str, int] = {}
        for r in self.runs:
            out[r.action] = out.get(r.action, 0) + 1
        return out


def _split(text: str) -> list[str]:
    from rbsl_lab.cli.common import split_list

    return split_list(text)


def check_form(values: FormValues, root: Path, data_dir: Path | None = None) -> Checked:
    """Check every field with the CLI's rules and plan the grid (nothing is started or written).

    Args:
        values: The form's text.
        root: Where the run directories go.
        data_dir: ``--data-dir`` for the training runs.
    """
    from rbsl_lab.algos.config import ALGOS, PRESETS, VARIANTS, resolve_config
    from rbsl_lab.cli.common import parse_overrides, task_list
    from rbsl_lab.data.mixtures import parse_mixture
    from rbsl_lab.sweep import plan

    out = Checked()
    algos = _split(values.algos)
    for a in algos:
        if a not in ALGOS:
            out.errors["algos"] = f"unknown algorithm {a!r}; valid: {', '.join(ALGOS)}"
    if not algos:
        out.errors["algos"] = f"name at least one algorithm ({', '.join(ALGOS)})"
    tasks: list[str] = []
    try:
        tasks = task_list(values.tasks)
        if not tasks:
            out.errors["tasks"] = "name at least one task (reach, push, pickandplace, slide or all)"
    except RbslError as exc:
        out.errors["tasks"] = str(exc)
    mixes = _split(values.mixes)
    for m in mixes:
        try:
            parse_mixture(m)
        except RbslError as exc:
            out.errors["mixes"] = str(exc)
    if not mixes:
        out.errors["mixes"] = "name at least one mixture, e.g. 0.5-0.5"
    seeds: list[int] = []
    try:
        seeds = [int(s) for s in _split(values.seeds)]
        if not seeds:
            out.errors["seeds"] = "name at least one seed, e.g. 0,1,2"
        elif min(seeds) < 0:
            out.errors["seeds"] = f"seed must be >= 0, got {min(seeds)}"
    except ValueError:
        out.errors["seeds"] = f"--seeds expects comma-separated whole numbers, got {values.seeds!r}"
    if values.preset not in PRESETS:
        out.errors["preset"] = f"unknown preset {values.preset!r}; valid: {', '.join(PRESETS)}"
    if values.variant not in VARIANTS:
        out.errors["variant"] = f"unknown variant {values.variant!r}; valid: {', '.join(VARIANTS)}"
    overrides: dict[str, Any] = {}
    sets: list[str] = []
    try:
        sets = shlex.split(values.sets)
        overrides = parse_overrides(sets)
        resolve_config("rbsl", "reach", "0.5-0.5", 0, "smoke", "paper", **overrides)
    except ValueError as exc:  # RbslError subclasses and shlex's unbalanced quotes
        out.errors["sets"] = str(exc)
    if out.errors:
        return out
    try:
        items = plan(algos, tasks, mixes, seeds, values.preset, values.variant, root, overrides)
    except RbslError as exc:
        out.errors["sets"] = str(exc)
        return out
    if values.preset == "small" and data_dir is None:
        from rbsl_lab.data.cache import cache_dir, missing_datasets
        from rbsl_lab.train import mixture_files

        need = {name for it in items for name in mixture_files(it.cfg.task, it.cfg.expert_share)}
        missing = [name for name in missing_datasets(tasks) if name in need]
        if missing:
            short = ",".join(dict.fromkeys(name.split("_")[0] for name in missing))
            out.errors["preset"] = (
                f"small reads its larger datasets from the local cache {cache_dir()}, which lacks "
                f"{', '.join(missing)}: build them with 'rbsl-lab datasets cache --tasks {short}' "
                "(minutes per dataset)"
            )
            return out
    for it in items:
        c = it.cfg
        argv = ["train", "--algo", c.algo, "--task", c.task, "--mix", c.mix, "--seed", str(c.seed)]
        argv += ["--preset", c.preset, "--variant", c.variant]
        for s in sets:
            argv += ["--set", s]
        argv += ["--out", str(it.run_dir)]
        if data_dir is not None:
            argv += ["--data-dir", str(data_dir)]
        ident = (c.algo, c.task, c.mix, c.seed)
        if not it.run_dir.exists() or not any(it.run_dir.iterdir()):
            out.runs.append(PlannedRun(it.run_dir, "train", argv, ident))
            continue
        state = read_state(it.run_dir).state
        try:
            on_disk = json.loads((it.run_dir / "config.json").read_text())
        except (OSError, ValueError):
            on_disk = None
        if on_disk is None:
            out.errors["plan"] = (
                f"{it.run_dir}: holds files but no readable config.json ({state}); "
                "delete that directory or change the seed"
            )
            return Checked(errors=out.errors)
        if on_disk != c.to_dict():
            out.errors["plan"] = (
                f"{it.run_dir}: already holds a run with another config ({state}); "
                "change the seed or the overrides, or delete that directory"
            )
            return Checked(errors=out.errors)
        action = {"done": "skip-done", "running": "skip-running"}.get(state, "resume")
        resume_argv = ["train", "--resume", str(it.run_dir)]
        if data_dir is not None:
            resume_argv += ["--data-dir", str(data_dir)]
        out.runs.append(PlannedRun(it.run_dir, action, resume_argv if action == "resume" else argv, ident))
    return out
