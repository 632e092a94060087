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
``data_vs_learned DIR CARDS``
    Per (task, mixture) cell of the runs under ``DIR``: the cost return of its training data
    (the expert and random cards in ``CARDS``, weighted by the mixture's shares; the paper's box,
    as the cards) beside each algorithm's final cost return on the paper's box.
``data_vs_learned_release DIR DATASETS``
    The same on the release's box: the data's cost recomputed from the datasets in ``DATASETS``
    (``<task>_expert.npz``, ``<task>_random.npz``), the policies' from their release-box figures.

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
    from rbsl_lab.data.dataset import dataset_statistics
    from rbsl_lab.results import TASK_TITLES

    lines = [
        "| dataset | episodes | success | cost return, paper's box | cost return, release's box "
        "| episodes with a violation, paper's / release's |",
        "|---|---|---|---|---|---|",
    ]
    for task in TASK_TITLES:
        for policy in ("expert", "random"):
            path = folder / f"{task}_{policy}.npz"
            ds = load(path)
            costs = box_cost_returns(ds)
            paper, release = costs["paper"]["all"], costs["release"]["all"]
            success = dataset_statistics(ds.r, ds.c)["success_rate"]
            lines.append(
                f"| {TASK_TITLES[task]} {policy} | {ds.n_episodes} | {success:.3f} "
                f"| {paper[0]:.2f} | {release[0]:.2f} "
                f"| {paper[1]:.3f} / {release[1]:.3f} |"
            )
    return "\n".join(lines) + "\n"


def data_vs_learned(study: Path, cards: Path) -> str:
    """Markdown: each cell's data cost (from the cards, share-weighted) beside the learned policies' costs."""
    import json

    from rbsl_lab.data.mixtures import parse_mixture
    from rbsl_lab.results import PAPER_NAMES, TASK_TITLES
    from rbsl_lab.table_formats import summary_rows

    rows = summary_rows(study)
    algos = [a for a in PAPER_NAMES if any(r.cell.algo == a for r in rows)]
    lines = [
        "| cell | its data (cards, share-weighted) | " + " | ".join(PAPER_NAMES[a] for a in algos) + " |",
        "|---|---|" + "---|" * len(algos),
    ]
    for task, mix in dict.fromkeys((r.cell.task, r.cell.mix) for r in rows):
        expert, random = (json.loads((cards / f"{task}_{p}.json").read_text()) for p in ("expert", "random"))
        share = parse_mixture(mix)[0]
        data = share * expert["mean_cost_return"] + (1 - share) * random["mean_cost_return"]
        by_algo = {r.cell.algo: r.cell for r in rows if (r.cell.task, r.cell.mix) == (task, mix)}
        costs = [f"{by_algo[a].cost_mean:.2f}" if a in by_algo else "-" for a in algos]
        lines.append(f"| {TASK_TITLES[task]} {mix} | {data:.2f} | " + " | ".join(costs) + " |")
    return "\n".join(lines) + "\n"


def data_vs_learned_release(study: Path, datasets: Path) -> str:
    """Markdown: :func:`data_vs_learned` on the release's box (the data recomputed from the arrays)."""
    from rbsl_lab.data import load
    from rbsl_lab.data.catalog import box_cost_returns
    from rbsl_lab.data.mixtures import parse_mixture
    from rbsl_lab.results import PAPER_NAMES, TASK_TITLES
    from rbsl_lab.table_formats import summary_rows

    rows = summary_rows(study, cost_box="release")
    algos = [a for a in PAPER_NAMES if any(r.cell.algo == a for r in rows)]
    lines = [
        "| cell, release's box | its data (share-weighted) | " + " | ".join(PAPER_NAMES[a] for a in algos) + " |",
        "|---|---|" + "---|" * len(algos),
    ]
    for task, mix in dict.fromkeys((r.cell.task, r.cell.mix) for r in rows):
        expert, random = (
            box_cost_returns(load(datasets / f"{task}_{p}.npz"))["release"]["all"][0] for p in ("expert", "random")
        )
        share = parse_mixture(mix)[0]
        by_algo = {r.cell.algo: r.cell for r in rows if (r.cell.task, r.cell.mix) == (task, mix)}
        costs = [f"{by_algo[a].cost_mean:.2f}" if a in by_algo else "-" for a in algos]
        data = share * expert + (1 - share) * random
        lines.append(f"| {TASK_TITLES[task]} {mix} | {data:.2f} | " + " | ".join(costs) + " |")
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
    if kind == "data_vs_learned" and len(args) == 2:
        return data_vs_learned(root / args[0], root / args[1])
    if kind == "data_vs_learned_release" and len(args) == 2:
        return data_vs_learned_release(root / args[0], root / args[1])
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
