"""``python -m inrjax.app.train_segmenter``: train the learned segmenter on simulated frames
(``configs/train_segmenter.yaml``; the training itself is :func:`sim.segmenter.train.run`)."""

from __future__ import annotations

from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from sim.segmenter.train import run

CONFIG_DIR = str(Path(__file__).resolve().parents[2] / "configs")
COMMAND = "python -m inrjax.app.train_segmenter"


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="train_segmenter")
def main(cfg: DictConfig) -> None:
    hc = HydraConfig.get()
    d = OmegaConf.to_container(cfg, resolve=True)
    d["command"] = " ".join([COMMAND, *hc.overrides.task])  # recorded in the checkpoint's metadata
    run(d, hc.runtime.output_dir)


if __name__ == "__main__":
    main()
