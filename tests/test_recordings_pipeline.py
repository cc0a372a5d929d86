"""A recording from a folder, end to end: frames, poses and masks of the analytic tube written as a user
would, reconstructed from the command line's config, meshed because masks exist, and scored on its
held-out frames against compounding."""

from __future__ import annotations

import numpy as np

from inrjax.app import config as config_lib
from inrjax.app.run import run
from inrjax.data import synthetic


def test_a_frame_folder_with_masks_is_meshed_and_scored_without_truth(tmp_path):
    geom = synthetic.default_geometry(32, 32)
    sweep, _ = synthetic.tube_sweep(num_frames=24, length_mm=46.0, geometry=geom)
    folder = tmp_path / "rec"
    folder.mkdir()
    np.save(folder / "frames.npy", np.rint(sweep.frames * 255).astype(np.uint8))
    np.save(folder / "masks.npy", sweep.labels.astype(np.uint8))
    np.savetxt(folder / "poses.csv", sweep.W_T_P.reshape(-1, 16), delimiter=",")
    (folder / "probe.yaml").write_text(
        "probe: {kind: convex, radius_mm: 40.0, opening_angle_deg: 60.0, depth_mm: 70.0}\n"
        "poses: {maps: probe_to_world, units: mm, layout: row_major, lateral_axis: x, depth_axis: z}\n")
    cfg = config_lib.compose_typed(["data=frames", f"data.path={folder}", "breathing=none", "debug=tiny",
                                    "mesh=cubes", "progress=false", "train.steps=200"])
    m = run(cfg, tmp_path / "out")
    inr, comp = m["methods"]["inr"], m["methods"]["compounding"]
    assert "mesh_skipped" not in m and "laplacian_mean_mm" in inr and "laplacian_mean_mm" in comp
    assert (tmp_path / "out" / "mesh.ply").exists() and (tmp_path / "out" / "report.html").exists()
    for method in (inr, comp):  # both predicted the held-out frames, on the same pixels
        assert 0 < method["holdout_ssim"] <= 1 and method["holdout_psnr_db"] > 10
    assert inr["holdout_pixels"] == comp["holdout_pixels"] > 0
    assert m["holdout_frames"] == 6 and 0 <= m["holdout_dice"] <= 1
