"""The output choices by name, cheap to import (no writer, numpy or pyarrow), so the
command line can offer ``--format-out`` and ``--report`` at start-up; the writers
themselves are :data:`yawq.outputs.files.OUTPUTS`."""

from __future__ import annotations

from dataclasses import dataclass

#: the annotated outputs (``--format-out``): name → file suffix
ANNOTATED: dict[str, str] = {"parquet": ".yawq.parquet", "mcap": ".yawq.mcap"}
#: the report pages (``--report``): name → file suffix
REPORTS: dict[str, str] = {"html": ".report.html"}


@dataclass(frozen=True)
class OutputChoice:
    """Which outputs one log gets beside its summary JSON and Markdown."""

    formats_out: tuple[str, ...] = ("parquet",)  # of catalog.ANNOTATED
    plot: bool = False  # <stem>.png
    report: str | None = None  # of catalog.REPORTS
    mcap_copy_input: bool = False  # an MCAP input's own records into <stem>.yawq.mcap
