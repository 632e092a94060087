"""What each field of a run config may hold: one table, used everywhere a config comes in.

:data:`FIELD_RULES` maps every :class:`~rbsl_lab.algos.config.TrainConfig` field to its type and
allowed range (or its choices). The same table checks ``--set FIELD=VALUE`` (text parsed to the
field's type, :func:`parse_value`), a config built by ``resolve_config`` (``TrainConfig`` checks
itself on construction, :func:`check_field`) and a ``config.json`` read back for ``--resume`` or
``eval`` (``TrainConfig.from_dict``); the field docstrings quote :meth:`FieldRule.describe`.

The numeric bounds are sanity bounds: a learning rate of ``inf``, a discount of 2, a negative
number of updates or 100,000 torch threads never make a run, so they are refused with one line
naming the field instead of training to NaN, crashing or exhausting memory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from rbsl_lab.envs.tasks import ALL_TASKS, HORIZON
from rbsl_lab.errors import InvalidOptionError


@dataclass(frozen=True)
class FieldRule:
    """The type and allowed values of one config field.

    Attributes:
        kind: ``int``, ``float``, ``bool`` or ``str``.
        low: Smallest allowed value (numbers).
        high: Largest allowed value (numbers).
        low_open: ``low`` itself is not allowed.
        high_open: ``high`` itself is not allowed.
        choices: The allowed strings (``str`` fields with a fixed set).
        mixture: A ``str`` that must parse as an expert-random mixture.
        nan_ok: ``nan`` is allowed (a value not resolved yet).
        meaning: What the field is, in words, for its error message.
    """

    kind: type
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] | None = None
    mixture: bool = False
    nan_ok: bool = False
    meaning: str = ""

    def describe(self) -> str:
        """The allowed values in words, as the field docstrings quote them."""
        if self.kind is bool:
            return "true or false"
        if self.choices is not None:
            return "one of " + ", ".join(self.choices)
        if self.mixture:
            return "an EXPERT-RANDOM mixture summing to 1"
        assert self.low is not None and self.high is not None
        if self.kind is int:
            return f"a whole number from {self.low:,.0f} to {self.high:,.0f}"
        lo = "(" if self.low_open else "["
        hi = ")" if self.high_open else "]"
        return f"in {lo}{self.low:g}, {self.high:g}{hi}"

    def check(self, name: str, value: Any) -> Any:
        """``value`` if it is allowed (an ``int`` for a float field becomes a ``float``).

        Raises:
            InvalidOptionError: naming ``name``, the value and :meth:`describe`.
        """

        def bad(why: str = "") -> InvalidOptionError:
            what = f"{name} ({self.meaning})" if self.meaning else name
            return InvalidOptionError(f"{what} must be {self.describe()}, got {value!r}{why}")

        if self.kind is bool:
            if not isinstance(value, bool):
                raise bad()
            return value
        if self.kind is str:
            if not isinstance(value, str):
                raise bad()
            if self.choices is not None and value not in self.choices:
                raise bad()
            if self.mixture:
                from rbsl_lab.data.mixtures import parse_mixture

                try:
                    parse_mixture(value)
                except InvalidOptionError as exc:
                    raise InvalidOptionError(f"{name}: {exc}") from None
            return value
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise bad()
        if self.kind is int and not isinstance(value, int):
            raise bad()
        if self.kind is float:
            value = float(value)
            if math.isnan(value) and self.nan_ok:
                return value
            if not math.isfinite(value):
                raise bad()
        assert self.low is not None and self.high is not None
        if value < self.low or (self.low_open and value == self.low):
            raise bad()
        if value > self.high or (self.high_open and value == self.high):
            raise bad()
        return value


def _int(low: int, high: int) -> FieldRule:
    return FieldRule(int, low, high)


def _float(low: float, high: float, low_open: bool = False, high_open: bool = False) -> FieldRule:
    return FieldRule(float, low, high, low_open, high_open)


def _choice(*names: str) -> FieldRule:
    return FieldRule(str, choices=names)


_BOOL = FieldRule(bool)
_RATE = _float(0.0, 1.0, low_open=True)
_SHARE = _float(0.0, 1.0)
_WEIGHT = _float(0.0, 1e6)
_SIZE = _int(1, 1024)
_BATCH = _int(1, 16_384)
_COUNT = _int(1, 10_000)
_CYCLES = _int(1, 10_000_000)

#: Every TrainConfig field -> its rule (the docstrings of TrainConfig quote ``describe()``).
FIELD_RULES: dict[str, FieldRule] = {
    "algo": _choice("gcsl", "wgcsl", "gofar", "amlag", "rbsl"),
    "task": _choice(*ALL_TASKS),
    "mix": FieldRule(str, mixture=True),
    "seed": _int(0, 2**32 - 1),
    "preset": _choice("smoke", "tiny", "small", "paper"),
    "variant": _choice("paper", "release"),
    "hidden": _SIZE,
    "layers": _int(1, 8),
    "batch_size": _BATCH,
    "recovery_batch_size": _BATCH,
    "cycles": _CYCLES,
    "goal_updates": _COUNT,
    "recovery_updates": _COUNT,
    "lr_goal": _RATE,
    "lr_recovery": _RATE,
    "gamma": _float(0.0, 1.0, low_open=True, high_open=True),
    "polyak": _SHARE,
    "eval_every": _CYCLES,
    "eval_episodes": _COUNT,
    "final_episodes": _COUNT,
    "log_every": _CYCLES,
    "relabel_prob": _SHARE,
    "critic_original_share": _SHARE,
    "offset_all_rows": _BOOL,
    "unsafe_end_rule": _BOOL,
    "use_eps": _BOOL,
    "adv_clip": _float(0.0, 1e6, low_open=True),
    "eps": _SHARE,
    "baw_delta": _float(0.0, 100.0),
    "baw_max": _float(0.0, 100.0),
    "queue_size": _int(1, 10_000_000),
    "alpha": _WEIGHT,
    "qc_absorbing": _BOOL,
    "neg_penalty": _choice("zero_target", "linear", "none"),
    "neg_actions": _int(1, 1000),
    "shaping": _choice("paper", "release"),
    "filtering": _choice("paper", "release", "none"),
    "lam": _WEIGHT,
    "cost_limit": FieldRule(float, 0.0, float(HORIZON), meaning="the cost limit l, violations per episode"),
    "q_c_limit": FieldRule(float, 0.0, 1e6, nan_ok=True),
    "disc_updates": _COUNT,
    "disc_lr": _RATE,
    "disc_hidden": _SIZE,
    "grad_penalty": _WEIGHT,
    "goal_chaining": _BOOL,
    "pid": _BOOL,
    "pid_kp": _WEIGHT,
    "pid_ki": _WEIGHT,
    "pid_kd": _WEIGHT,
    "lagrange_init": _WEIGHT,
    "threads": _int(1, 256),
    "bf16": _BOOL,
    "onednn": _BOOL,
    "side_threads": _BOOL,
    "tensorboard": _BOOL,
}

#: Fields that name the run; they come from their own flags (``--algo``, ``--seed``...), not ``--set``.
IDENTITY_FIELDS: tuple[str, ...] = ("algo", "task", "mix", "seed", "preset", "variant")

#: Rows times width of the widest activation a config may ask for (2**28 floats: 1 GiB per layer).
MAX_ACTIVATION = 2**28


def check_field(name: str, value: Any) -> Any:
    """``value`` checked against :data:`FIELD_RULES` (numbers coerced to the field's type).

    Raises:
        InvalidOptionError: unknown field, or a value outside its rule.
    """
    rule = FIELD_RULES.get(name)
    if rule is None:
        raise InvalidOptionError(f"unknown config field {name!r}")
    return rule.check(name, value)


def parse_value(name: str, text: str) -> Any:
    """The text of ``--set name=text`` as the field's type, checked against its rule.

    Raises:
        InvalidOptionError: unknown field, text not of the field's type, or a value outside its rule.
    """
    rule = FIELD_RULES.get(name)
    if rule is None:
        raise InvalidOptionError(f"unknown config field {name!r}")
    value: Any
    if rule.kind is bool:
        low = text.strip().lower()
        if low not in ("true", "false", "1", "0"):
            raise InvalidOptionError(f"{name} must be true or false, got {text!r}")
        value = low in ("true", "1")
    elif rule.kind is int:
        try:
            value = int(text.strip().replace("_", ""))
        except ValueError:
            raise InvalidOptionError(f"{name} must be {rule.describe()}, got {text!r}") from None
    elif rule.kind is float:
        try:
            value = float(text)
        except ValueError:
            raise InvalidOptionError(f"{name} must be a number {rule.describe()}, got {text!r}") from None
    else:
        value = text
    return rule.check(name, value)


def check_work_size(batch_size: int, recovery_batch_size: int, neg_actions: int, hidden: int, disc_hidden: int) -> None:
    """Refuse sizes whose widest activation would not fit in memory (rows x width > 2**28).

    The recovery side evaluates Q_r on ``neg_actions`` candidates per state, so its widest
    batch has ``recovery_batch_size * (neg_actions + 1)`` rows.

    Raises:
        InvalidOptionError: naming the product and the fields behind it.
    """
    rows = max(batch_size, recovery_batch_size * (neg_actions + 1))
    width = max(hidden, disc_hidden)
    if rows * width > MAX_ACTIVATION:
        gib = rows * width * 4 / 2**30
        raise InvalidOptionError(
            f"batch_size/recovery_batch_size x (neg_actions + 1) = {rows:,} rows at width {width} "
            f"(hidden/disc_hidden) needs {gib:.1f} GiB per layer; the limit is 1 GiB: lower one of them"
        )
