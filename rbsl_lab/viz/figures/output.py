"""Figures as files (offline HTML, PNG where kaleido finds a Chromium) and ``rbsl-lab plot``."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from rbsl_lab.viz.figures.curves import curve_stats, learning_curves, tradeoff

if TYPE_CHECKING:
    import plotly.graph_objects as go


def responsive_html(fig: go.Figure, div_id: str, plotlyjs: str | bool = True) -> str:
    """A figure's page whose plot follows the window (no fixed pixel width or height).

    The layout's ``width`` and ``height`` (kept for the PNG) are dropped and plotly's
    ``responsive`` option set, so the plot fills the window's width and most of its height and
    resizes with it; a small window stays readable instead of cutting a 1680-pixel figure.
    """
    import plotly.graph_objects as go

    page = go.Figure(fig)
    page.update_layout(width=None, height=None, autosize=True)
    html: str = page.to_html(
        include_plotlyjs=plotlyjs,
        full_html=True,
        div_id=div_id,
        config={"responsive": True},
        default_width="100%",
        default_height="92vh",
    )
    return html


def write_figure(fig: go.Figure, out: Path, plotlyjs: str | bool = True, png: bool = True) -> list[Path]:
    """Write ``out`` (``.html``, responsive) and, where kaleido finds a Chromium, ``out`` with ``.png``.

    The HTML is the same bytes each time for the same figure (its div id comes from the name).
    A page written with ``plotlyjs="directory"`` loads ``plotly.min.js`` from its folder: copied
    alone it shows nothing (:func:`plot_runs` with ``standalone=True`` inlines it instead).

    Args:
        fig: The figure.
        out: The HTML path.
        plotlyjs: plotly's ``include_plotlyjs``: ``True`` inlines it (offline, ~4.7 MB),
            ``"directory"`` writes one ``plotly.min.js`` beside the files (offline, shared).
        png: Also try a PNG.

    Returns:
        The files written.
    """
    from rbsl_lab.paths import atomic_write_bytes

    # a div id of the file's own name, not plotly's random one: the same figure, the same bytes
    html = responsive_html(fig, f"rbsl-{out.stem}", plotlyjs)
    atomic_write_bytes(out, html.encode("utf-8"))
    if plotlyjs == "directory" and not (out.parent / "plotly.min.js").exists():
        from plotly.offline import get_plotlyjs

        atomic_write_bytes(out.parent / "plotly.min.js", get_plotlyjs().encode("utf-8"))
    written = [out]
    if png and png_available():
        path = out.with_suffix(".png")
        atomic_write_bytes(path, fig.to_image(format="png"))
        written.append(path)
    return written


def png_available() -> bool:
    """Whether PNG export can run: kaleido importable and a Chromium for it to drive."""
    import os
    import shutil

    try:
        import kaleido  # noqa: F401
    except ImportError:
        return False
    if os.environ.get("BROWSER_PATH"):
        return True
    for name in ("chromium", "chromium-headless-shell", "google-chrome", "chrome"):
        found = shutil.which(name)
        if found:
            os.environ["BROWSER_PATH"] = found
            return True
    return False


def plot_runs(
    root: Path, out: Path, which: str = "final", png: bool = True, standalone: bool = False, cost_box: str = "paper"
) -> list[Path]:
    """Learning curves of every cell below ``root`` and the trade-off plot of all cells, into ``out``.

    Writes ``curves_<task>_<mix>.html`` per (task, mixture) cell and ``tradeoff.html``, sharing
    one ``plotly.min.js`` beside them (offline), plus PNGs where :func:`png_available`; with
    ``standalone`` each file inlines plotly.js instead (~4.7 MB each), so one copied alone works.

    Args:
        root: A folder holding finished run directories (``summary.json``), e.g. a sweep's.
        out: The output folder (created).
        which: ``"final"`` or ``"best"`` evaluation for the trade-off plot.
        png: Also write PNGs where possible.
        standalone: Inline plotly.js in every file (no shared ``plotly.min.js``).
        cost_box: The box of the costs (``paper`` or ``release``).

    Returns:
        The files written.

    Raises:
        RunDirError: ``root`` is missing or holds no finished run.
    """
    from rbsl_lab.results import aggregate, collect
    from rbsl_lab.runs import RunDirError

    if not root.is_dir():
        raise RunDirError(f"{root}: " + ("not a directory" if root.exists() else "no such directory"))
    rows = collect(root)
    if not rows:
        raise RunDirError(f"{root}: holds no finished run (no summary.json below it)")
    from rbsl_lab.paths import check_folder_target

    check_folder_target(out, "--out")
    out.mkdir(parents=True, exist_ok=True)
    cells: dict[tuple[str, str], list[Path]] = {}
    for r in rows:
        cells.setdefault((r["task"], r["mix"]), []).append(Path(r["run_dir"]))
    written: list[Path] = []
    js: str | bool = True if standalone else "directory"
    for (task, mix), dirs in sorted(cells.items()):
        fig = learning_curves(
            curve_stats(dirs, cost_box),
            title=f"{task} {mix}: learning curves (mean +- std over seeds)",
            cost_box=cost_box,
        )
        written += write_figure(fig, out / f"curves_{task}_{mix}.html", plotlyjs=js, png=png)
    figure = tradeoff(aggregate(rows, which, cost_box))
    written += write_figure(figure, out / "tradeoff.html", plotlyjs=js, png=png)
    return written
