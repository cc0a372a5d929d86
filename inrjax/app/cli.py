"""The command line: ``python -m inrjax [overrides]`` or the ``inrjax`` console script.

Exit status: 0 done; 2 refused input (a setting out of range, an unknown key, unreadable data,
an output folder that holds a finished run, a ``resume_from`` with nothing to resume); 3 the run
went bad (a non-finite loss, a collapsed label head): the message says where.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import hydra
from hydra import compose
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from inrjax.app import cohort
from inrjax.app import config as config_lib
from inrjax.app import run as run_lib
from inrjax.app.summary import cohort_table, summary_table
from inrjax.inr.loop import NonFiniteLossError
from inrjax.io.checkpoints import CheckpointMismatchError
from inrjax.io.compile_cache import enable_compilation_cache
from inrjax.report import write_report
from inrjax.settings import SettingError
from inrjax.types import SweepError

config_lib.register()
CONFIG_DIR = str(Path(__file__).resolve().parents[2] / "configs")
log = logging.getLogger(__name__)


def _fail(code: int, error: Exception) -> None:
    log.error("%s", error)
    print(f"error: {error}", file=sys.stderr)
    raise SystemExit(code)  # not an Exception: Hydra passes it through as the exit status


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="config")
def _main(cfg: DictConfig) -> float | None:
    try:
        typed = config_lib.to_typed(cfg)
    except (SettingError, TypeError) as e:
        _fail(2, e)
    enable_compilation_cache(typed.cache_dir)
    out_dir = HydraConfig.get().runtime.output_dir
    try:
        if typed.volunteers:
            names = list(typed.volunteers)
            cfgs = cohort.single_configs(typed, names, _volunteer_config)
            per = cohort.run_cohort(cfgs, names, out_dir)
            print(f"\ninrjax cohort '{typed.experiment}' -> {out_dir}\n{cohort_table(per)}")
            print(f"report: {write_report(out_dir)}")
            return None
        metrics = run_lib.run(typed, out_dir)
    except (SettingError, SweepError, run_lib.RunRefusedError, CheckpointMismatchError) as e:
        _fail(2, e)
    except (NonFiniteLossError, run_lib.LabelCollapsedError) as e:
        _fail(3, e)
    print(f"\ninrjax run '{typed.experiment}' -> {out_dir}\n{summary_table(metrics)}")
    if (Path(out_dir) / "report.html").exists():  # not where plotly is missing (the run logged why)
        print(f"report: {Path(out_dir) / 'report.html'}")
    log.info("outputs in %s", out_dir)
    return metrics.get("radius_error_mm")


def _volunteer_config(name: str) -> config_lib.Config:
    """The config a single run of this job with ``volunteer=name`` would have."""
    task = [o for o in HydraConfig.get().overrides.task
            if not o.lstrip("+~").startswith(("volunteers=", "volunteer="))]
    return config_lib.to_typed(compose(config_name="config", overrides=[*task, f"volunteer={name}"]))


def refuse_used_run_dir(argv: list[str]) -> str | None:
    """The error for ``hydra.run.dir=DIR`` naming a folder that holds an earlier run (its
    ``.hydra/``, ``config.json`` or ``metrics.json``) without ``overwrite=true``, else None.
    Checked before Hydra starts, because Hydra rewrites ``DIR/.hydra/`` before the job runs
    (to continue a killed run, give ``resume_from=DIR`` and a new output folder)."""
    args = dict(a.split("=", 1) for a in argv if "=" in a and not a.startswith("-"))
    run_dir = args.get("hydra.run.dir")
    if run_dir is None or args.get("overwrite", "false").lower() == "true":
        return None
    if any(a in ("-m", "--multirun") for a in argv):
        return None
    used = [n for n in ("metrics.json", "config.json", ".hydra") if (Path(run_dir) / n).exists()]
    if not used:
        return None
    return (f"{run_dir} already holds a {'finished' if 'metrics.json' in used else 'started'} run ({used[0]}); "
            "use another output folder, resume_from=<it> to continue it, or overwrite=true to replace it")


def main() -> None:
    refused = refuse_used_run_dir(sys.argv[1:])
    if refused:
        print(f"error: {refused}", file=sys.stderr)
        raise SystemExit(2)
    _main()


if __name__ == "__main__":
    main()
