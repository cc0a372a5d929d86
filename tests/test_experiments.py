"""Every experiment runs at debug=tiny; tables and figures are built from the results files alone.

``table1`` runs as a real Hydra multirun (subprocess, all four cells); every other experiment
runs its first grid point in-process on the same cached sweeps, or, when it needs sweeps of its
own (``OWN_SWEEPS``), in a second xdist group that runs beside the first.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from experiments import correct_tables, motion_tables, tables
from experiments.results import find_runs
from inrjax.app import config as config_lib
from inrjax.app import run as run_lib

# One xdist worker takes this whole file (``--dist loadgroup``), so the tiny table1 multirun
# below is built once, not once per worker.
pytestmark = pytest.mark.xdist_group("experiments")

REPO = Path(__file__).resolve().parents[1]
CONFIGS = REPO / "configs"
EXPERIMENTS = sorted(p.stem for p in (CONFIGS / "experiment").glob("*.yaml"))
config_lib.register()
# The smoke runs test the plumbing, not the fit: a 60-step tiny fit (the paper preset's lr 3e-5
# above all) may leave the label head at the class prior, which a real run reports by exit 3.
TINY = ["debug=tiny", "progress=false", "sampling.write_nifti=false", "sampling.write_mha=false",
        "data.save_sweep=false", "allow_label_collapse=true"]


@pytest.fixture(scope="module")
def table1_dir(tmp_path_factory):
    """The table1 multirun at debug=tiny (4 jobs), its sweeps cached for the other experiments."""
    root = tmp_path_factory.mktemp("exp")
    env = {**os.environ, "JAX_PLATFORMS": "cpu", "PYTHONPATH": str(REPO)}
    r = subprocess.run([sys.executable, "-m", "inrjax", "-m", "experiment=table1", *TINY,
                        f"cache_dir={root}/cache", f"hydra.sweep.dir={root}/table1"],
                       cwd=root, env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-4000:]
    return root


def first_grid_point(experiment: str) -> list[str]:
    """Overrides for the first value of each key the experiment's sweeper varies."""
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[f"experiment={experiment}"], return_hydra_config=True)
    params = cfg.hydra.sweeper.params or {}
    return [f"{k}={str(v).split(',')[0]}" for k, v in params.items()]


def test_table1_multirun_gives_every_cell(table1_dir):
    runs = find_runs(table1_dir / "table1")
    assert sorted((r.volunteer, r.scan) for r in runs) == [
        ("v1", "breath_hold"), ("v1", "free"), ("v2", "breath_hold"), ("v2", "free")]
    for r in runs:
        assert r.filter == ("button" if r.scan == "breath_hold" else "exhale")
        with np.load(r.path / "selection.npz") as z:
            kept = z["train_mask"]
        assert kept.sum() == r.metrics["train_frames"] > 0
        assert set(r.metrics["methods"]) == {"inr", "compounding", "inr_ensemble"}  # seeds: 3
    # breath-hold: every third kept frame trains
    hold = [r for r in runs if r.scan == "breath_hold"][0]
    assert hold.metrics["train_frames"] == int(np.ceil(hold.metrics["frames"] / 3))
    body = tables.table1(runs)
    assert body.count("\n") == 1 + 3 * len(runs)  # header, rule, one row per (cell, method)
    for r in runs:  # the table shows what metrics.json holds, not retyped numbers
        v = r.method("inr").get("laplacian_mean_mm")
        assert v is None or f"{v:.3f}" in body
    assert len(tables.findings(runs)) >= len(runs)


# Experiments whose first grid point simulates a sweep table1 does not have (another volunteer
# or another segmenter): they run in their own xdist group, beside the table1 group, on their
# own cache, so the two slowest chains of this file share the two workers.
# ablate_budget and ablate_slab after perfect_masks, select_slab after select_encoding: each
# reuses that sweep from the cache (same volunteer and segmenter), not simulating it again.
OWN_SWEEPS = ("perfect_masks", "ablate_budget", "ablate_slab", "select_encoding", "select_slab",
              "table1_learned")


@pytest.fixture(scope="module")
def own_cache(tmp_path_factory):
    return tmp_path_factory.mktemp("own_sweeps") / "cache"


# correct_world's first grid point (V1, gating) is ablate_world's; its own test below runs its
# other modes instead
COVERED_ELSEWHERE = ("correct_world",)
# experiments on the reference recordings beside the checkout (../shared/data)
NEEDS_SHARED_DATA = ("real_recordings",)
SHARED_DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"


@pytest.mark.parametrize("experiment", [e for e in EXPERIMENTS if e not in ("table1", *OWN_SWEEPS, *COVERED_ELSEWHERE)])
def test_experiment_runs_at_debug_tiny(experiment, table1_dir, tmp_path):
    if experiment in NEEDS_SHARED_DATA and not SHARED_DATA.is_dir():
        pytest.skip(f"{experiment} reads the reference recordings, not found at {SHARED_DATA}")
    run_first_grid_point(experiment, table1_dir / "cache", tmp_path)


# perfect_masks simulates its own sweeps with a second robot loop to compile (~50 s alone on a
# quiet 2-core machine): `slow`, to keep the default suite short; so are ablate_budget and
# ablate_slab, which share its perfect-mask sweep (without it each simulates it: 119 s for
# ablate_budget in the 2026-12-24 suite) and vary knobs the default tests cover (train.steps, slab_mm)
SLOW_OWN_SWEEPS = ("perfect_masks", "ablate_budget", "ablate_slab")


@pytest.mark.xdist_group("experiments_own_sweeps")
@pytest.mark.parametrize("experiment", [pytest.param(e, marks=pytest.mark.slow) if e in SLOW_OWN_SWEEPS else e
                                        for e in OWN_SWEEPS])
def test_experiment_with_its_own_sweeps_runs_at_debug_tiny(experiment, own_cache, tmp_path):
    assert experiment in EXPERIMENTS
    run_first_grid_point(experiment, own_cache, tmp_path)


# The smoke runs fit one seed: the seed axis doubles a tiny job's time (each seed is meshed and
# scored), and the vmapped seeds are exercised by the table1 multirun and by this experiment,
# which keeps its own.
KEEPS_ITS_SEEDS = "no_compensation"


@pytest.mark.parametrize("experiment", [e for e in EXPERIMENTS if e.startswith("ablate_")])
def test_ablations_vmap_seeds_inside_each_job(experiment):
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[f"experiment={experiment}"])
    assert cfg.seeds >= 3


def run_first_grid_point(experiment: str, cache: Path, out: Path) -> None:
    """Run the experiment's first grid point at debug=tiny in-process and check its metrics."""
    seeds = [] if experiment == KEEPS_ITS_SEEDS else ["seeds=1"]
    overrides = [f"experiment={experiment}", *first_grid_point(experiment), *TINY, *seeds, f"cache_dir={cache}"]
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        cfg = config_lib.to_typed(compose(config_name="config", overrides=overrides))
    assert cfg.experiment == experiment
    m = run_lib.run(cfg, out)
    assert m["train_frames"] > 0 and "inr" in m["methods"]
    if cfg.seeds > 1:  # seeds vmapped in one job: the INR's numbers are a mean with a spread
        assert len(m["inr_seeds"]) == cfg.seeds and m["methods"]["inr"]["seeds"] == cfg.seeds
        vals = [s["laplacian_mean_mm"] for s in m["inr_seeds"] if "laplacian_mean_mm" in s]
        if vals:  # a tiny fit may not reach p = 0.5 anywhere (then its seeds report mesh errors)
            assert m["methods"]["inr"]["laplacian_mean_mm"] == pytest.approx(np.mean(vals))
        assert m["methods"]["inr"]["failed_seeds"] == cfg.seeds - len(vals)
    saved = json.loads((out / "metrics.json").read_text())
    assert saved["methods"].keys() == m["methods"].keys()


def test_page_block_and_figures_from_results(table1_dir, tmp_path, monkeypatch):
    from experiments.figures import bars, renders, trajectory

    page = tmp_path / "table1.md"
    page.write_text("# table1\n\nintro\n\n<!-- BEGIN table1 -->\nSTALE-BLOCK\n<!-- END table1 -->\n\ntail\n")
    assert tables.main(["table1", str(table1_dir / "table1"), "--page", str(page)]) == 0
    text = page.read_text()
    assert "STALE-BLOCK" not in text and "intro" in text and "tail" in text and "| V1 |" in text
    # without --page: the experiment's own page under results/experiments/, created with its title
    monkeypatch.chdir(tmp_path)
    assert tables.main(["table1", str(table1_dir / "table1"), "--name", "table1_variant"]) == 0
    text = (tmp_path / "results" / "experiments" / "table1.md").read_text()
    assert text.startswith("# table1\n") and "<!-- BEGIN table1_variant -->" in text and "| V1 |" in text
    assert tables.main(["table1", str(table1_dir / "table1"), "--no-page", "--pages", str(tmp_path / "p")]) == 0
    assert not (tmp_path / "p").exists()
    for mod, name in ((trajectory, "traj.png"), (renders, "renders.png"), (bars, "bars.png")):
        mod.main([str(table1_dir / "table1"), "--out", str(tmp_path / name)])
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_missing_results_are_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such results directory"):
        find_runs(tmp_path / "nope")
    with pytest.raises(FileNotFoundError, match="no finished run"):
        find_runs(tmp_path)


def test_rescore_remeshes_from_saved_fields(table1_dir, tmp_path):
    import shutil

    from experiments import rescore

    run = find_runs(table1_dir / "table1")[0]
    d = tmp_path / "run"
    shutil.copytree(run.path, d)
    before = json.loads((d / "metrics.json").read_text())
    after = rescore.rescore(d, ["mesh.method=cubes", "baseline.mesh_method=cubes"])
    assert after["methods_before_rescore"] == before["methods"]
    assert after["methods"]["compounding"]["mesh_method"] == "cubes"
    # compounding was meshed by cubes before too: the same volume gives the same numbers
    assert after["methods"]["compounding"]["laplacian_mean_mm"] == pytest.approx(
        before["methods"]["compounding"]["laplacian_mean_mm"], rel=1e-6)
    assert json.loads((d / "config.json").read_text())["mesh"]["method"] == "cubes"
    with pytest.raises(ValueError, match="unknown key"):
        rescore.rescore(d, ["mesh.not_a_key=1"])
    written = (d / "config.json").read_text()
    for key in ("sampling.supersample=3", "train.lr=1", "baseline.fill_holes=false"):
        with pytest.raises(ValueError, match="only re-meshes"):  # the saved volumes cannot show these
            rescore.rescore(d, [key])
    assert (d / "config.json").read_text() == written


def test_report_rebuilds_pages_and_figures(table1_dir, tmp_path):
    from experiments import report

    import shutil

    shutil.copytree(table1_dir / "table1", tmp_path / "mr" / "table1" / "run")
    pages = tmp_path / "pages"
    assert report.main(["--root", str(tmp_path / "mr"), "--pages", str(pages),
                        "--figures", str(tmp_path / "fig")]) == 0
    assert sorted(p.name for p in pages.iterdir()) == ["table1.md"]
    assert "<!-- BEGIN table1 -->" in (pages / "table1.md").read_text()
    assert sorted(p.name for p in (tmp_path / "fig").iterdir()) == [
        "table1_bars.png", "table1_renders.png", "table1_trajectory.png"]


def _fake_run(root: Path, vol: str, mode: str, assd: float, diam_err: float, rough: float) -> None:
    d = root / f"{vol}_{mode}"
    d.mkdir(parents=True)
    inr = {"assd_mm": assd, "hd95_mm": 2 * assd, "dice": 0.9, "laplacian_mean_mm": rough,
           "diameter_error_mm": diam_err, "volume_change": -0.05}
    extra = {"motion_w": [0.0, -0.1, 0.55], "motion_w_true": [0.0, -0.8, 0.6]} if mode.startswith("motion") else {}
    (d / "metrics.json").write_text(json.dumps({"train_frames": 400, "methods": {"inr": inr}, **extra}))
    breathing = {"mode": "motion" if mode.startswith("motion") else mode}
    motion = {"w_from_truth": mode == "motion_oracle"}
    (d / "config.json").write_text(json.dumps({"volunteer": {"name": vol, "breathing": {"mode": "free"}},
                                               "data": {"kind": "sim"}, "breathing": breathing, "motion": motion}))


def test_motion_vs_gating_table_counts_wins_from_results(tmp_path):
    from experiments.figures import motion

    # motion wins ASSD and diameter on v1, v2, r1; loses the diameter on r2
    for vol, mo, ga in (("v1", (0.5, 0.2), (0.6, 0.5)), ("v2", (0.5, -0.2), (0.7, 1.0)),
                        ("r1", (0.4, 0.1), (0.5, -0.3)), ("r2", (0.4, 0.9), (0.5, 0.3))):
        _fake_run(tmp_path, vol, "motion", *mo, rough=0.2)
        _fake_run(tmp_path, vol, "exhale", *ga, rough=0.2)
        _fake_run(tmp_path, vol, "none", 1.0, 2.0, rough=0.2)
        _fake_run(tmp_path, vol, "motion_oracle", 0.3, 0.0, rough=0.2)  # the true w: wins everywhere
    runs = find_runs(tmp_path)
    body = motion_tables.motion_vs_gating_table(runs)
    assert body.count("\n") == 1 + 4 * 4 and body.index("| V1 |") < body.index("| R1 |")
    assert body.count("motion model with the true w (oracle)") == 4
    assert "(+0.00, -0.10, +0.55)" in body and "(+0.00, -0.80, +0.60)" in body
    found = {s: ok for s, ok, _ in motion_tables.motion_findings(runs)}
    assert found["R2: motion |diameter error| lower than gating's"] is False
    assert found["V1: motion ASSD lower than gating's"] is True
    assert found["motion beats gating on ASSD and diameter error on at least 4 of the 4 volunteers"] is False
    assert found["(oracle, true w) motion beats gating on ASSD and diameter error on at least 4 of the 4"] is True
    motion.main([str(tmp_path), "--out", str(tmp_path / "m.png")])
    assert (tmp_path / "m.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_selection_picks_the_lowest_mean_over_volunteers(tmp_path):
    # L = 4 is best on r1 alone (0.30), but L = 0 has the lowest mean over r1-r3 (0.40 vs 0.50)
    assd = {("r1", "0"): 0.45, ("r2", "0"): 0.35, ("r3", "0"): 0.40,
            ("r1", "4"): 0.30, ("r2", "4"): 0.60, ("r3", "4"): 0.60,
            ("r1", "10"): 0.90, ("r2", "10"): 0.80, ("r3", "10"): 0.70}
    for i, ((vol, L), a) in enumerate(assd.items()):
        d = tmp_path / str(i)
        (d / ".hydra").mkdir(parents=True)
        (d / ".hydra" / "overrides.yaml").write_text(f"- volunteer={vol}\n- inr.num_freqs={L}\n")
        methods = {"inr": {"assd_mm": a, "dice": 1 - a / 10}, "compounding": {"assd_mm": 0.55}}
        (d / "metrics.json").write_text(json.dumps({"train_frames": 100, "methods": methods}))
        (d / "config.json").write_text(json.dumps({"volunteer": {"name": vol}, "data": {"kind": "sim"}}))
    table, chosen = tables.selection(find_runs(tmp_path), "inr.num_freqs")
    assert chosen == "0"
    rows = [r for r in table.splitlines()[2:]]
    assert [r.split(" | ")[0] for r in rows] == ["| 0", "| 4", "| 10"]  # numeric order, not "10" < "4"
    assert "| 0.40 |" in rows[0] and "| 0.50 |" in rows[1] and "| 0.80 |" in rows[2]
    # a value missing a volunteer is not eligible, however low its mean
    import shutil
    for i in (0, 1):
        shutil.rmtree(tmp_path / str(i))
    _, chosen = tables.selection(find_runs(tmp_path), "inr.num_freqs")
    assert chosen == "4"


def test_mask_error_summary_reads_radius_ratios():
    from experiments.mask_error import summarize

    true_px = np.array([100.0, 100.0, 400.0, 400.0, 0.0, 400.0])
    mask_px = np.array([121.0, 81.0, 484.0, 400.0, 5.0, 0.0])  # radius x1.1, x0.9, x1.1, x1.0, no aorta, dropped
    train = np.array([True, True, True, True, True, True])
    qc_kept = np.array([True, True, True, True, True, False])
    s = summarize(mask_px, true_px, train, qc_kept, widest=0.5)
    assert s["trained, QC-kept"]["frames"] == 4
    assert s["trained, QC-kept"]["mean"] == pytest.approx((1.1 + 0.9 + 1.1 + 1.0) / 4)
    assert s["widest, trained, QC-kept"]["frames"] == 2 and s["widest, trained, QC-kept"]["max"] == pytest.approx(1.1)
    assert s["trained, QC-flagged"] == {"frames": 1, "mean": 0.0, "p10": 0.0, "p90": 0.0, "max": 0.0, "over_10pct": 0}


def test_findings_judge_the_seed_ensemble_on_its_own_numbers(tmp_path):
    # per seed the INR loses ASSD (0.26 vs 0.24); the ensemble of the seeds wins it (0.21)
    def m(rough, assd):
        return {"laplacian_mean_mm": rough, "laplacian_median_mm": rough + 0.002, "assd_mm": assd}

    methods = {"compounding": m(0.334, 0.24), "inr": m(0.309, 0.26), "inr_ensemble": m(0.313, 0.21)}
    (tmp_path / "0").mkdir()
    (tmp_path / "0" / "metrics.json").write_text(json.dumps({"train_frames": 206, "methods": methods}))
    (tmp_path / "0" / "config.json").write_text(json.dumps(
        {"volunteer": {"name": "v2", "breathing": {"mode": "breath_hold"}}, "data": {"kind": "sim"},
         "breathing": {"mode": "button"}}))
    found = {s: ok for s, ok, _ in tables.findings(find_runs(tmp_path))}
    cell = "V2 breath-hold button"
    assert found[f"{cell}: INR ASSD no worse than compounding"] is False
    assert found[f"{cell}: INR seed ensemble roughness lower (mean and median) and ASSD no worse than compounding"]
    methods["inr_ensemble"] = m(0.340, 0.21)  # rougher than compounding: fails
    (tmp_path / "0" / "metrics.json").write_text(json.dumps({"train_frames": 206, "methods": methods}))
    found = {s: ok for s, ok, _ in tables.findings(find_runs(tmp_path))}
    assert not found[f"{cell}: INR seed ensemble roughness lower (mean and median) and ASSD no worse than compounding"]


def test_cohort_fits_once_and_equals_each_volunteers_own_run(table1_dir):
    """``volunteers=[v1,v2]``: one fit for both (six vmapped fits: 2 volunteers x 3 seeds), each
    volunteer's outputs in its own folder, equal to its own table1 job to the float rounding of
    a batch padded to the longer sweep (the sweeps are the cached ones, so the data are equal)."""
    env = {**os.environ, "JAX_PLATFORMS": "cpu", "PYTHONPATH": str(REPO)}
    out = table1_dir / "cohort"
    r = subprocess.run([sys.executable, "-m", "inrjax", "experiment=table1", "scan=free", "volunteers=[v1,v2]",
                        *TINY, f"cache_dir={table1_dir}/cache", f"hydra.run.dir={out}"],
                       cwd=table1_dir, env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-4000:]
    cohort = json.loads((out / "cohort.json").read_text())
    assert cohort["volunteers"] == ["v1", "v2"] and cohort["fits"] == 6
    assert (out / "summary.md").read_text().count("\n| v") == 2
    singles = {run.volunteer: run for run in find_runs(table1_dir / "table1") if run.scan == "free"}
    for vol in ("v1", "v2"):
        mine, own = json.loads((out / vol / "config.json").read_text()), singles[vol].config
        assert mine["volunteer"] == own["volunteer"] and mine["train"] == own["train"]
        m = json.loads((out / vol / "metrics.json").read_text())
        assert m["train_frames"] == singles[vol].metrics["train_frames"]
        with np.load(out / vol / "fields.npz") as a, np.load(singles[vol].path / "fields.npz") as b:
            assert a["inr"].shape == b["inr"].shape
            # a probability field of a 60-step fit: equal where both are confident, and the
            # padded batch's rounding moves a voxel's probability by far less than 0.02
            np.testing.assert_allclose(a["inr"], b["inr"], atol=0.02)
    assert not (out / "v1" / "checkpoints").exists()  # the cohort's one fit checkpoints in out/


def test_correct_world_modes_run_at_debug_tiny(table1_dir, tmp_path):
    """The non-rigid model with the pose refinement, and the non-rigid oracle, through the whole job
    (V1's tiny sweep of the table1 cache): the pose error against the truth before and after, the
    field's fold check, the oracle learning nothing."""
    base = ["experiment=correct_world", *TINY, "seeds=1", f"cache_dir={table1_dir / 'cache'}", "volunteer=v1"]
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        both = config_lib.to_typed(compose(config_name="config", overrides=[
            *base, "breathing=motion_nonrigid", "inr.pose_refine.enabled=true"]))
        oracle = config_lib.to_typed(compose(config_name="config", overrides=[*base, "breathing=motion_nonrigid_oracle"]))
    assert both.motion.nonrigid and both.inr.pose_refine.enabled and oracle.motion.field_from_truth
    m = run_lib.run(both, tmp_path / "both")
    assert m["train_frames"] == m["frames"]  # every valid frame trains
    assert m["pose_error_mm_before"] > 0.1 and np.isfinite(m["pose_error_mm_after"])  # the world's tracking error
    assert m["pose_refine_translation_rms_mm"] > 0 and m["motion_field_min_jacobian_det"] > 0
    m = run_lib.run(oracle, tmp_path / "oracle")
    assert "inr" in m["methods"] and m["motion_w"] == [0.0, 0.0, 0.0]
    runs = find_runs(tmp_path)
    assert sorted(correct_tables.method_of(r) for r in runs) == ["motion_nonrigid+pose", "motion_nonrigid_oracle"]


def _fake_correct_run(root: Path, vol: str, method: str, assd: float, diam_err: float, pose=(1.4, 1.3)) -> None:
    d = root / f"{vol}_{method}"
    d.mkdir(parents=True)
    inr = {"assd_mm": assd, "hd95_mm": 2 * assd, "laplacian_mean_mm": 0.3, "diameter_error_mm": diam_err}
    mode, _, refined = method.partition("+")
    extra = {"pose_error_mm_before": pose[0], "pose_error_mm_after": pose[1]} if refined else {}
    (d / "metrics.json").write_text(json.dumps({"train_frames": 100 if mode == "exhale" else 500, "frames": 500,
                                                "methods": {"inr": inr}, **extra}))
    motion = {"nonrigid": mode.startswith("motion_nonrigid"), "field_from_truth": mode.endswith("oracle")}
    (d / "config.json").write_text(json.dumps({
        "volunteer": {"name": vol, "breathing": {"mode": "free"}}, "data": {"kind": "sim"},
        "breathing": {"mode": "exhale" if mode == "exhale" else "motion"}, "motion": motion,
        "inr": {"pose_refine": {"enabled": bool(refined)}}}))


def test_correct_world_findings_count_from_results(tmp_path):
    # the non-rigid model beats gating on h1-h4 (ASSD and diameter), not on h5; the pose refinement
    # halves the pose error on v1 only and makes h1's ASSD worse
    for vol in ("v1", "h1", "h2", "h3", "h4", "h5"):
        _fake_correct_run(tmp_path, vol, "exhale", 0.9, 2.0)
        _fake_correct_run(tmp_path, vol, "motion", 0.8, 1.5)
        _fake_correct_run(tmp_path, vol, "motion_nonrigid", 1.0 if vol == "h5" else 0.7, 1.0)
        _fake_correct_run(tmp_path, vol, "exhale+pose", 0.95 if vol == "h1" else 0.9, 2.0,
                          pose=(1.4, 0.6) if vol == "v1" else (1.4, 1.3))
    runs = find_runs(tmp_path)
    found = {claim: ok for claim, ok, _ in correct_tables.correct_findings(runs)}
    assert found["the non-rigid model beats exhale gating on ASSD and |diameter error| on at least 4 of 5 "
                 "held-out volunteers"] is True
    assert found["the non-rigid model beats all frames, translation model on ASSD and |diameter error| on at "
                 "least 4 of 5 held-out volunteers"] is True
    assert found["pose refinement (exhale gating) removes at least half of the pose error"] is False
    assert found["pose refinement (exhale gating): ASSD no worse on any volunteer"] is False
    body = correct_tables.correct_world_table(runs)
    assert body.count("\n") == 1 + 4 * 6 and "0.95" in body
    assert "1.40 / 0.60" in correct_tables.pose_table(runs)
