"""The real_recordings table (issue 36): per recording, the held-out frames' PSNR and SSIM of the INR and of
compounding resliced at their poses, on the same pixels, and which wins on each. Every number is read
from the runs' ``metrics.json``."""

from __future__ import annotations

from experiments.results import Run
from experiments.table_format import markdown

NAMES = {"plus": "PLUS SpinePhantom (21 frames, 820 x 616)", "frames": "Ultra-NeRF synthetic l2 (200 frames, 256 x 512)"}


def _pm(m: dict, key: str, f: str) -> str:
    if key not in m:
        return "-"
    sd = m.get(f"{key}_std")
    return f.format(m[key]) + ("" if sd is None else " ± " + f.format(sd))


def real_recordings_table(runs: list[Run]) -> str:
    """One row per recording: frames, held-out frames, INR and compounding PSNR / SSIM, the winners."""
    head = ["recording", "INR steps (fast preset)", "train / held-out frames", "INR PSNR (dB)", "compounding PSNR (dB)", "INR SSIM",
            "compounding SSIM", "PSNR winner", "SSIM winner"]
    rows = []
    for r in sorted(runs, key=lambda r: (r.config["data"]["kind"] != "plus", r.config["train"]["steps"])):
        inr, comp = r.method("inr"), r.method("compounding")
        if "holdout_psnr_db" not in inr or "holdout_psnr_db" not in comp:
            continue
        win = lambda k: "INR" if inr[k] > comp[k] else "compounding"  # noqa: E731
        rows.append([NAMES.get(r.config["data"]["kind"], r.config["data"].get("path") or "?"),
                     f"{r.config['train']['steps']:,}",
                     f"{r.metrics.get('train_frames')} / {int(r.metrics.get('holdout_frames', 0))}",
                     _pm(inr, "holdout_psnr_db", "{:.2f}"), _pm(comp, "holdout_psnr_db", "{:.2f}"),
                     _pm(inr, "holdout_ssim", "{:.3f}"), _pm(comp, "holdout_ssim", "{:.3f}"),
                     win("holdout_psnr_db"), win("holdout_ssim")])
    return markdown(head, rows)
