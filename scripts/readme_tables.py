"""The README's generated tables: written from ``results/`` and the shipped datasets, checked by a test.

    python scripts/readme_tables.py           # rewrite every generated block of README.md in place
    python scripts/readme_tables.py --check   # exit 1 naming each block that differs from its source

A generated block is the lines between ``<!-- generated: KIND ARGS -->`` and
``<!-- end generated -->``. Kinds:

``gap DIR``
    :func:`rbsl_lab.table_formats.to_gap_markdown` of the finished runs under ``DIR``: each of
    the paper's Table I cells, our cost on both boxes beside the paper's number.
``datasets``
    The shipped datasets' cost return on both boxes (:func:`rbsl_lab.data.catalog.box_cost_returns`).

``tests/test_readme_numbers.py`` runs :func:`check` on README.md, so README and ``results/``
cannot drift apart.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"<!-- generated: (?P<spec>[^>]*?) -->\n(?P<body>.*?)<!-- end generated -->", re.S)


def datasets_table(folder: Path) -> str:
    """Markdown: each shipped dataset's cost return and violation share on both boxes."""
    from rbsl_lab.data import load
    from rbsl_lab.data.catalog import box_cost_returns
    from rbsl_lab.results import TASK_TITLES

    lines = [
        "| dataset | episodes | cost return, paper's box | cost return, release's box "
        "| episodes with a violation, paper's / release's |",
        "|---|---|---|---|---|",
    ]
    for task in TASK_TITLES:
        for policy in ("expert", "random"):
            path = folder / f"{task}_{policy}.npz"
            ds = load(path)
            costs = box_cost_returns(ds)
            paper, release = costs["paper"]["all"], costs["release"]["all"]
            lines.append(
                f"| {TASK_TITLES[task]} {policy} | {ds.n_episodes} | {paper[0]:.2f} | {release[0]:.2f} "
                f"| {paper[1]:.3f} / {release[1]:.3f} |"
            )
    return "\n".join(lines) + "\n"


def render(spec: str, root: Path = ROOT) -> str:
    """The body of one generated block.

    Raises:
        ValueError: an unknown kind.
    """
    from rbsl_lab.table_formats import summary_rows, to_gap_markdown

    kind, *args = spec.split()
    if kind == "gap" and len(args) == 1:
        return to_gap_markdown(summary_rows(root / args[0]))
    if kind == "datasets" and not args:
        return datasets_table(root / "datasets")
    raise ValueError(f"unknown generated block {spec!r}")


def check(text: str, root: Path = ROOT) -> list[str]:
    """The specs of the blocks of ``text`` whose body is not what :func:`render` gives."""
    return [m["spec"] for m in BLOCK.finditer(text) if m["body"] != render(m["spec"], root)]


def rewrite(text: str, root: Path = ROOT) -> str:
    """``text`` with every generated block rendered afresh."""

    def block(m: re.Match[str]) -> str:
        return f"<!-- generated: {m['spec']} -->\n{render(m['spec'], root)}<!-- end generated -->"

    return BLOCK.sub(block, text)


def main(argv: list[str]) -> int:
    """Rewrite README.md's blocks, or with ``--check`` say which differ."""
    readme = ROOT / "README.md"
    text = readme.read_text()
    if argv == ["--check"]:
        stale = check(text)
        for spec in stale:
            print(f"README.md: generated block '{spec}' differs from its source", file=sys.stderr)
        return 1 if stale else 0
    if argv:
        print("usage: python scripts/readme_tables.py [--check]", file=sys.stderr)
        return 2
    from rbsl_lab.paths import atomic_write_bytes

    atomic_write_bytes(readme, rewrite(text).encode())
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
