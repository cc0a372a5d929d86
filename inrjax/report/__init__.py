"""The HTML report of a run or a multirun: ``report.html``, self-contained and offline (:mod:`.page`),
built from the run's files alone (:mod:`.run_files`) with plotly figures (:mod:`.figures`).

    python -m inrjax.report RUN_OR_MULTIRUN_DIR
"""

from inrjax.report.page import write_report, write_run_report

__all__ = ["write_report", "write_run_report"]
