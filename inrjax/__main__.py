"""Hydra entry point: ``python -m inrjax [overrides]`` or the ``inrjax`` console script."""

from __future__ import annotations

import logging
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from inrjax import config as config_lib

config_lib.register()
CONFIG_DIR = str(Path(__file__).resolve().parent.parent / "configs")


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="config")
def _main(cfg: DictConfig) -> float | None:
    from inrjax import pipeline
    from inrjax.io.compile_cache import enable_compilation_cache

    typed = config_lib.to_typed(cfg)
    enable_compilation_cache(typed.cache_dir)
    out_dir = HydraConfig.get().runtime.output_dir
    metrics = pipeline.run(typed, out_dir)
    print(f"\ninrjax run '{typed.experiment}' -> {out_dir}\n{pipeline.summary_table(metrics)}")
    logging.getLogger(__name__).info("outputs in %s", out_dir)
    return metrics.get("radius_error_mm")


def main() -> None:
    _main()


if __name__ == "__main__":
    main()
