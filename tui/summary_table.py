"""Table I for the summary screen: :mod:`rbsl_lab.table_formats` (shared with ``rbsl-lab table``)."""

from rbsl_lab.table_formats import (
    HEADERS,
    SummaryRow,
    finished_runs,
    headers,
    notes,
    summary_rows,
    title,
    to_csv,
    to_markdown,
)

__all__ = [
    "HEADERS",
    "SummaryRow",
    "finished_runs",
    "headers",
    "notes",
    "summary_rows",
    "title",
    "to_csv",
    "to_markdown",
]
