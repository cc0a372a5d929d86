"""The HTML report: built from a run's files alone, offline (no network address in it), every section
present for a full run, and a clear note, never a traceback, for a folder with files missing."""

from __future__ import annotations

import json
import re
import shutil

import pytest

from inrjax.app import config as config_lib
from inrjax.app.run import run
from inrjax.report import write_report
from inrjax.report.__main__ import main as report_main


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    cfg = config_lib.compose_typed(["data=synthetic", "breathing=none", "debug=tiny", "progress=false",
                                    "mesh=cubes"])
    run(cfg, out)
    return out


def test_every_run_writes_an_offline_report_with_every_section(tiny_run):
    page = (tiny_run / "report.html").read_text()
    for div in ("meshes", "slices", "loss"):
        assert f'id="{div}"' in page, div
    assert "distance to truth (mm)" in page and "holdout" not in page.split("<h2>Metrics</h2>")[0]
    # self-contained: plotly's bundle inline, no script or stylesheet fetched from anywhere
    assert not re.search(r"<script[^>]+src=|<link[^>]+href=[\"']?https?:", page)
    assert len(page) < 15e6  # (that nothing is fetched is checked in a browser: tests/test_report_browser.py)


def test_a_run_folder_with_files_missing_gets_a_report_that_says_so(tiny_run, tmp_path, capsys):
    part = tmp_path / "part"
    shutil.copytree(tiny_run, part, ignore=shutil.ignore_patterns("checkpoints", "report.html"))
    (part / "fields.npz").unlink()
    (part / "mesh.ply").write_bytes(b"ply\ngarbage")
    (part / "history.json").write_text("{not json")
    assert report_main([str(part)]) == 0
    page = (part / "report.html").read_text()
    assert "fields.npz: missing" in page and "history.json: unreadable" in page and "mesh.ply" in page
    assert 'id="slices"' not in page and 'id="loss"' not in page and "<h2>Metrics</h2>" in page
    assert report_main([str(tmp_path / "nowhere")]) == 2 and "no such run" in capsys.readouterr().err


def test_a_multirun_page_links_every_job(tiny_run, tmp_path):
    root = tmp_path / "multi"
    for i in (0, 1):
        shutil.copytree(tiny_run, root / str(i), ignore=shutil.ignore_patterns("checkpoints"))
    (root / "2").mkdir()
    (root / "2" / "config.json").write_text(json.dumps({"experiment": "x"}))  # a job that never finished
    out = write_report(root)
    page = out.read_text()
    for i in (0, 1, 2):
        assert f"href='{i}/report.html'" in page
        assert (root / str(i) / "report.html").exists()
    assert "2: no metrics.json" in page and page.count("<img class='thumb'") == 2


def test_the_multirun_callback_writes_the_comparison_page(tiny_run, tmp_path, capsys):
    from omegaconf import OmegaConf

    from inrjax.app.report_callback import MultirunReport

    root = tmp_path / "sweep"
    shutil.copytree(tiny_run, root / "0", ignore=shutil.ignore_patterns("checkpoints"))
    MultirunReport().on_multirun_end(OmegaConf.create({"hydra": {"sweep": {"dir": str(root)}}}))
    assert (root / "report.html").exists() and f"report: {root / 'report.html'}" in capsys.readouterr().out
