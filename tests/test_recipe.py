"""The training recipe: the shipped one reads, stages name their outputs and variables, a stage whose
outputs exist is skipped (no stage is run: dry runs only)."""
import json
from pathlib import Path

import pytest

from perception.relevancy.recipe import load_recipe, stage_argv, stage_env, stage_outputs
from scripts.recipe import run_recipe


def test_the_shipped_recipe_reads_and_every_stage_names_what_it_writes():
    recipe = load_recipe()
    work = Path("w")
    for stage in recipe["stages"]:
        assert stage_outputs(stage_argv(stage, work)), stage["name"]  # resumable: each stage is done once
        assert all(v.startswith("w/") for v in stage_env(stage, work).values()), stage["name"]


def test_outputs_and_variables_of_a_stage():
    stage = {"name": "cal", "env": {"HIDESEEK_CROP_WEIGHTS": "{work}/c.pt"},
             "argv": ["bench", "verify", "--weights", "{work}/s.pt", "--calibrate", "{work}/s-cal.pt",
                      "--json", "{work}/v.json"]}
    work = Path("/tmp/x")
    assert stage_outputs(stage_argv(stage, work)) == [work / "s-cal.pt", work / "v.json"]
    assert stage_env(stage, work) == {"HIDESEEK_CROP_WEIGHTS": "/tmp/x/c.pt"}


def test_a_dry_run_shows_each_command_with_its_variables_and_skips_what_is_done(tmp_path):
    recipe = {"name": "r", "stages": [
        {"name": "a", "argv": ["train", "crops", "--out", "{work}/a.pt"]},
        {"name": "b", "env": {"HIDESEEK_CROP_WEIGHTS": "{work}/a.pt"}, "argv": ["bench", "verify", "--json", "{work}/b.json"]}]}
    (tmp_path / "a.pt").write_text("done")
    lines = []
    out = run_recipe(recipe, tmp_path, dry_run=True, log=lines.append)
    a, b = out["stages"]
    assert a["skipped"] == "outputs exist" and b["skipped"] == "dry run" and not (a["ran"] or b["ran"])
    assert b["command"].startswith(f"HIDESEEK_CROP_WEIGHTS={tmp_path}/a.pt hideseek bench verify")


def test_a_recipe_with_bad_variables_is_refused(tmp_path):
    path = tmp_path / "r.json"
    path.write_text(json.dumps({"stages": [{"name": "a", "argv": ["x"], "env": {"V": 1}}]}))
    with pytest.raises(ValueError, match="'env' must map"):
        load_recipe(path)


def test_an_interrupted_summary_is_not_a_finished_stage(tmp_path):
    """`eval closed-loop` cut short leaves a partial summary at its --json: the stage runs again, and
    `bench verify --loop` refuses to choose thresholds on it."""
    from policies.evaluation.verify_bench import loop_candidates
    from scripts.recipe import finished

    part, whole = tmp_path / "part.json", tmp_path / "whole.json"
    part.write_text(json.dumps({"interrupted": True, "episodes": []}))
    whole.write_text(json.dumps({"episodes": []}))
    assert not finished(part) and finished(whole) and not finished(tmp_path / "none.json")
    recipe = {"name": "r", "stages": [{"name": "loop", "argv": ["eval", "closed-loop", "--json", str(part)]}]}
    assert run_recipe(recipe, tmp_path, dry_run=True, log=lambda s: None)["stages"][0]["skipped"] == "dry run"
    with pytest.raises(ValueError, match="interrupted"):
        loop_candidates([json.loads(part.read_text())], "learned")


def test_an_asset_folder_cut_short_is_not_a_finished_stage(tmp_path):
    """`assets random --out DIR` stopped before its catalogue: the stage runs again."""
    from scripts.recipe import finished

    folder = tmp_path / "assets_random"
    (folder / "apple").mkdir(parents=True)
    assert not finished(folder)
    (folder / "catalogue.json").write_text("{}")
    assert not finished(folder)  # ATTRIBUTION.md comes last
    (folder / "ATTRIBUTION.md").write_text("")
    assert finished(folder)
