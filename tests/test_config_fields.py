"""The one validation table of run config fields: complete, documented, and used on every way in."""

from __future__ import annotations

import json
import math
import re
from dataclasses import fields, replace
from pathlib import Path

import pytest

from rbsl_lab.algos.config import ALGOS, PRESETS, VARIANTS, TrainConfig, resolve_config
from rbsl_lab.algos.config_fields import FIELD_RULES, IDENTITY_FIELDS, check_field, parse_value
from rbsl_lab.cli.common import parse_overrides
from rbsl_lab.envs import TASKS
from rbsl_lab.errors import InvalidOptionError
from rbsl_lab.sweep import plan


def docstring_entries() -> dict[str, str]:
    doc = TrainConfig.__doc__ or ""
    body = doc[doc.index("Attributes:") :]
    entries: dict[str, str] = {}
    name = None
    for line in body.splitlines()[1:]:
        m = re.match(r"^        (\w+): (.*)", line)
        if m:
            name = m.group(1)
            entries[name] = m.group(2)
        elif name and line.startswith("            "):
            entries[name] += " " + line.strip()
    return entries


def test_every_field_has_a_rule_and_documents_it() -> None:
    names = [f.name for f in fields(TrainConfig)]
    assert sorted(FIELD_RULES) == sorted(names)
    entries = docstring_entries()
    for name in names:
        assert f"Allowed: {FIELD_RULES[name].describe()}." in entries[name], name


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("variant", VARIANTS)
def test_every_resolved_config_is_valid_and_round_trips(preset: str, variant: str) -> None:
    for algo in ALGOS:
        for task in TASKS:
            for mix in ("1-0", "0.5-0.5", "0-1"):
                cfg = resolve_config(algo, task, mix, 3, preset, variant)
                back = TrainConfig.from_dict(json.loads(json.dumps(cfg.to_dict())))
                assert back == cfg


def test_rules_on_the_edges() -> None:
    assert check_field("gamma", 0.5) == 0.5
    assert isinstance(check_field("lr_goal", 1), float)  # an int from JSON becomes a float
    for name, value in [("gamma", 1.0), ("gamma", 0.0), ("lr_goal", 0.0), ("cycles", True), ("use_eps", 1)]:
        with pytest.raises(InvalidOptionError, match=f"^{name} must be"):
            check_field(name, value)
    assert check_field("polyak", 0.0) == 0.0 and check_field("polyak", 1.0) == 1.0
    assert math.isnan(check_field("q_c_limit", float("nan")))  # unresolved, filled in by resolve_config
    assert parse_value("cycles", "1_000") == 1000
    assert parse_value("use_eps", "False") is False
    with pytest.raises(InvalidOptionError, match="cycles must be a whole number"):
        parse_value("cycles", "1e3")


def test_overrides_are_checked_and_identity_fields_refused() -> None:
    assert parse_overrides(["gamma=0.9", "cycles=12"]) == {"gamma": 0.9, "cycles": 12}
    for name in IDENTITY_FIELDS:
        with pytest.raises(InvalidOptionError, match=f"{name} has its own option, --{name}"):
            parse_overrides([f"{name}=x"])
    with pytest.raises(InvalidOptionError, match="algo is set by its own option"):
        plan(["gcsl"], ["reach"], ["0.5-0.5"], [0], "smoke", "paper", Path("x"), {"algo": "rbsl"})
    cfg = resolve_config("rbsl", "reach", "0.5-0.5", preset="smoke")
    with pytest.raises(InvalidOptionError, match="gamma must be in"):
        replace(cfg, gamma=float("nan"))
    with pytest.raises(InvalidOptionError, match="per layer"):
        replace(cfg, hidden=1024, neg_actions=1000, recovery_batch_size=1024)


def test_config_json_from_an_older_version_still_loads() -> None:
    cfg = resolve_config("amlag", "push", "0.5-0.5", preset="smoke").to_dict()
    legacy = {k: v for k, v in cfg.items() if k not in ("q_c_limit", "recovery_batch_size")}
    back = TrainConfig.from_dict(legacy)
    assert back.recovery_batch_size == back.batch_size and math.isfinite(back.q_c_limit)
