"""A Hydra callback: at the end of a multirun, its comparison report (``<sweep dir>/report.html``)."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from inrjax.report import write_report

log = logging.getLogger(__name__)


class MultirunReport(Callback):
    """Writes the multirun's ``report.html`` (every job's table row, thumbnail and link) when it ends."""

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = Path(config.hydra.sweep.dir)
        if not sweep_dir.is_dir():
            return
        try:
            out = write_report(sweep_dir)
        except Exception as e:  # the jobs' outputs stand; a report can be rebuilt with python -m inrjax.report
            log.warning("multirun report not written: %s (python -m inrjax.report %s)", e, sweep_dir)
            return
        print(f"report: {out}")
