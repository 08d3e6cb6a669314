"""The learned model's training recipe: its stages (views datasets, training runs) in one JSON file,
run in order by `hideseek train recipe`.

A recipe is {"name", "output", "work_dir", "stages": [{"name", "argv", "minutes"?, "note"?}]};
each stage's argv is a `hideseek` command line in which "{work}" stands for the work folder. A
stage whose outputs (its `--out`) exist is skipped, so an interrupted recipe resumes where it
stopped; `--from STAGE` reruns from one stage on. Each stage runs in its own process (its time is
its own) and the log records its wall minutes beside the budget of 60 minutes per stage.
"""
from __future__ import annotations

import json
import shlex
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

RECIPE_PATH = Path(__file__).resolve().parent / "recipe.json"
STAGE_BUDGET_MINUTES = 60.0


def load_recipe(path: str | Path | None = None) -> dict[str, Any]:
    """The recipe at `path` (default: the shipped one), checked for its keys."""
    path = Path(path or RECIPE_PATH)
    if not path.exists():
        raise FileNotFoundError(f"recipe not found: {path}")
    try:
        recipe = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not JSON ({e})") from e
    stages = recipe.get("stages")
    if not isinstance(stages, list) or not stages:
        raise ValueError(f"{path}: 'stages' must be a non-empty list")
    names = [s.get("name") for s in stages]
    for i, s in enumerate(stages):
        if not isinstance(s.get("name"), str) or not isinstance(s.get("argv"), list) or not s["argv"]:
            raise ValueError(f"{path}: stage {i} needs a 'name' and a non-empty 'argv' list")
    if len(set(names)) != len(names):
        raise ValueError(f"{path}: stage names repeat")
    return recipe


def stage_argv(stage: dict, work: Path) -> list[str]:
    """The stage's command line with {work} filled in."""
    return [str(a).replace("{work}", str(work)) for a in stage["argv"]]


def _outputs(argv: list[str]) -> list[Path]:
    return [Path(argv[i + 1]) for i, a in enumerate(argv[:-1]) if a == "--out"]


def run_recipe(recipe: dict, work: str | Path | None = None, start: str | None = None, dry_run: bool = False,
               log=print, only: list[str] | None = None) -> dict:
    """Run the recipe's stages in order (skipping those whose outputs exist, unless at or after
    `start`; with `only`, just those stages); returns the log: per stage its command, minutes and
    whether it ran."""
    work = Path(work or recipe.get("work_dir", "runs/recipe"))
    names = [s["name"] for s in recipe["stages"]]
    for name in [start] * (start is not None) + list(only or []):
        if name not in names:
            raise ValueError(f"unknown stage {name!r}; stages: {', '.join(names)}")
    first = names.index(start) if start else len(names)
    work.mkdir(parents=True, exist_ok=True)
    done = []
    for k, stage in enumerate(recipe["stages"]):
        if only and stage["name"] not in only:
            continue
        argv = stage_argv(stage, work)
        outs = _outputs(argv)
        skip = k < first and outs and all(p.exists() for p in outs)
        entry = {"stage": stage["name"], "command": "hideseek " + shlex.join(argv), "ran": False}
        if skip or dry_run:
            entry["skipped"] = "outputs exist" if skip else "dry run"
            log(f"[{stage['name']}] {'skip (outputs exist)' if skip else 'would run'}: {entry['command']}")
            done.append(entry)
            continue
        log(f"[{stage['name']}] {entry['command']}")
        t = time.time()
        rc = subprocess.call([sys.executable, "-m", "scripts.cli", *argv])
        entry.update(ran=True, minutes=round((time.time() - t) / 60, 2), returncode=rc,
                     within_budget=(time.time() - t) / 60 <= STAGE_BUDGET_MINUTES)
        done.append(entry)
        (work / "recipe_log.json").write_text(json.dumps({"recipe": recipe.get("name"), "stages": done}, indent=2))
        if rc != 0:
            raise RuntimeError(f"stage {stage['name']} failed with exit status {rc}")
    return {"recipe": recipe.get("name"), "output": recipe.get("output"), "work_dir": str(work), "stages": done}


__all__ = ["RECIPE_PATH", "load_recipe", "run_recipe", "stage_argv"]
