"""The runner of the training recipe (`hideseek train recipe`): each stage is a `hideseek` command
line, run in its own process (its time is its own) so it lives beside the command line, not in
`perception/`, which only reads the recipe (`perception.relevancy.recipe`)."""
from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

from perception.relevancy.recipe import STAGE_BUDGET_MINUTES, stage_argv, stage_env, stage_outputs


class StageFailed(RuntimeError):
    """A stage's process exited with a non-zero status (its own error is above it on stderr)."""


def finished(path: Path) -> bool:
    """An output is there and whole: a JSON an interrupted command left (`"interrupted": true`, the
    partial summary of `eval closed-loop`) is not, nor a folder without the catalogue.json and
    ATTRIBUTION.md an asset build (`assets build`, `assets random`) writes last: the recipe's only
    folder outputs are asset builds (another kind of folder would need its own rule here)."""
    if not path.exists():
        return False
    if path.is_dir():
        return (path / "catalogue.json").is_file() and (path / "ATTRIBUTION.md").is_file()
    if path.suffix != ".json":
        return True
    try:
        return not json.loads(path.read_text()).get("interrupted")
    except (ValueError, AttributeError):
        return False


def run_recipe(recipe: dict, work: str | Path | None = None, start: str | None = None, dry_run: bool = False,
               log: Callable[[str], None] = print, only: list[str] | None = None) -> dict:
    """Run the recipe's stages in order (skipping those whose outputs exist, unless at or after
    `start`; with `only`, just those stages); returns the log: per stage its command, minutes and
    whether it ran. Stage names are checked first (`perception.relevancy.recipe.check_stages`)."""
    work = Path(work or recipe.get("work_dir", "runs/recipe"))
    names = [s["name"] for s in recipe["stages"]]
    first = names.index(start) if start else len(names)
    work.mkdir(parents=True, exist_ok=True)
    done = []
    for k, stage in enumerate(recipe["stages"]):
        if only and stage["name"] not in only:
            continue
        argv = stage_argv(stage, work)
        outs = stage_outputs(argv)
        skip = k < first and outs and all(finished(p) for p in outs)
        env = stage_env(stage, work)
        entry = {"stage": stage["name"], "command": "".join(f"{k}={shlex.quote(v)} " for k, v in env.items())
                 + "hideseek " + shlex.join(argv), "ran": False}
        if skip or dry_run:
            entry["skipped"] = "outputs exist" if skip else "dry run"
            log(f"[{stage['name']}] {'skip (outputs exist)' if skip else 'would run'}: {entry['command']}")
            done.append(entry)
            continue
        log(f"[{stage['name']}] {entry['command']}")
        t = time.time()
        rc = subprocess.call([sys.executable, "-m", "scripts.cli", *argv], env={**os.environ, **env})
        entry.update(ran=True, minutes=round((time.time() - t) / 60, 2), returncode=rc,
                     within_budget=(time.time() - t) / 60 <= STAGE_BUDGET_MINUTES)
        done.append(entry)
        (work / "recipe_log.json").write_text(json.dumps({"recipe": recipe.get("name"), "stages": done}, indent=2))
        if rc != 0:
            raise StageFailed(f"stage {stage['name']} failed with exit status {rc}")
    return {"recipe": recipe.get("name"), "output": recipe.get("output"), "work_dir": str(work), "stages": done}
