"""The README's Results section against results/: its generated tables exactly, its other numbers found.

Two checks, one strong and one weak:

- every generated block (``<!-- generated: ... -->``, written by ``scripts/readme_tables.py``) is
  what its source in ``results/`` (or ``datasets/``) gives today, to the character;
- every other decimal number the Results section quotes appears, at the precision quoted, in a
  table under ``results/`` (``*.md``, ``*.txt``, ``*.csv``), in a run's own final evaluation or
  re-evaluation there (a single seed), or in a generated block, unless it is
  listed below with the reason it is not a table's number (a difference of two quoted numbers, a
  constant, a benchmark's output). This catches a number that drifted from its table; it cannot
  tell which table a number was meant to come from.
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]
NUMBER = re.compile(r"(?<![\w.])\d+\.\d+(?![\w.])")

#: Numbers the Results section quotes that are not a table's, and why.
NOT_FROM_A_TABLE: dict[str, str] = {
    "0.559": "the limit l' on the absorbing Q_C's scale (a constant of the config)",
    "0.954": "the limit l' on the release's Q_C scale (a constant of the config)",
    "0.158295": "benchmarks/machine_floats.py's first Q_r loss on this machine (its output, not a study's)",
    "0.158653": "the same loss in results/ablation_reach's metrics.jsonl",
    "0.047": "GCSL's loss in an exploratory run (metrics, not a table)",
    "0.119": "the same, on 2,000 expert episodes",
    "19.56": "the tie under the previous cost and limit (a README of before, no longer in results/)",
    "19.99": "the same",
    "2.93": "a std over seeds of an ablation entry's pi_g alone (its tradeoff/pi_g.json files; ablation.md has means)",
    "3.23": "the same, for another entry",
    "6.0": "the largest of three per-seed differences of two runs (their summary.json)",
    "6.9": "the same, for another pair",
    "0.097": "a difference of two quoted numbers (0.897 - 0.800)",
    "0.52": "a difference of two quoted numbers (9.52 - 9.00)",
    "0.54": "a difference of two quoted numbers (5.90 - 5.36)",
    "0.66": "a difference of two quoted numbers (1.52 - 0.86)",
    "9.05": "a difference of two quoted numbers (13.45 - 4.40)",
    "7.32": "a difference of two quoted numbers (8.09 - 0.77)",
    "0.277": "the earlier ReachObstacle 0.1-0.9 runs' GoFAR (replaced in results/readme/reach; in git history)",
    "1.52": "the earlier runs' AM-lag (the same)",
}


def _readme_tables() -> ModuleType:
    spec = importlib.util.spec_from_file_location("readme_tables", ROOT / "scripts" / "readme_tables.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _results_section() -> str:
    text = (ROOT / "README.md").read_text()
    return text[text.index("\n## Results\n") : text.index("\n## See it:")]


def test_the_generated_tables_are_what_results_gives() -> None:
    mod = _readme_tables()
    text = (ROOT / "README.md").read_text()
    blocks = [m["spec"] for m in mod.BLOCK.finditer(text)]
    assert len(blocks) >= 2, "the Results section's generated tables are gone"
    assert mod.check(text) == []


def test_a_generated_block_that_drifted_is_caught(tmp_path: Path) -> None:
    mod = _readme_tables()
    text = (ROOT / "README.md").read_text()
    first = next(mod.BLOCK.finditer(text))
    body = first["body"]
    number = NUMBER.search(body)
    assert number is not None
    changed = body[: number.start()] + "9" + body[number.start() :]
    assert mod.check(text.replace(body, changed, 1)) == [first["spec"]]


def _table_numbers() -> set[str]:
    """Every number of a table under results/, and each run's own success and cost return.

    A run's final evaluation (``summary.json``) and its re-evaluations (``tradeoff/*.json``,
    ``evals_readme_*.json``) count with their success and their cost return on each box: the
    README quotes single seeds from them.
    """
    import json

    found: set[str] = set()
    for path in (ROOT / "results").rglob("*"):
        if not path.is_file():
            continue
        if path.suffix in (".md", ".txt", ".csv"):
            found.update(NUMBER.findall(path.read_text()))
        elif path.suffix == ".json" and path.parent.name != "cards":
            record = json.loads(path.read_text())
            metrics = record.get("final", record.get("metrics")) if isinstance(record, dict) else None
            if isinstance(metrics, dict):
                for key in ("eval/success", "eval/cost_return", "eval/cost_return_paper", "eval/cost_return_release"):
                    if isinstance(metrics.get(key), float):
                        found.add(repr(metrics[key]))
    return found


def _quoted_at(number: str, candidates: set[str]) -> bool:
    digits = len(number.split(".")[1])
    for x in candidates:
        if "." not in x:
            continue
        if x == number or (len(x.split(".")[1]) >= digits and f"{float(x):.{digits}f}" == number):
            return True
    return False


def test_every_number_of_the_results_section_is_found_in_a_results_table() -> None:
    section = _results_section()
    mod = _readme_tables()
    generated = {n for m in mod.BLOCK.finditer(section) for n in NUMBER.findall(m["body"])}
    tables = _table_numbers() | generated
    missing = sorted(
        {n for n in NUMBER.findall(section) if n not in NOT_FROM_A_TABLE and not _quoted_at(n, tables)}, key=float
    )
    assert missing == [], f"quoted in README's Results but in no table under results/: {missing}"
