"""The learned model's training recipe: its stages (views datasets, training runs) in one JSON file,
run in order by `hideseek train recipe` (the runner, which starts each stage as a `hideseek`
process, is `scripts/recipe.py`: this package only reads the recipe).

A recipe is {"name", "output", "work_dir", "stages": [{"name", "argv", "env"?, "minutes"?, "note"?}]};
each stage's argv is a `hideseek` command line in which "{work}" stands for the work folder, and
its env the variables set for it (the weights a `bench verify` or a suite loads:
HIDESEEK_LEARNED_WEIGHTS, HIDESEEK_CROP_WEIGHTS), "{work}" filled in likewise. A stage whose
outputs (its `--out`, `--calibrate` and `--json` paths) exist, whole (not an interrupted run's
partial summary), is skipped, so an interrupted recipe resumes where it stopped; `--from STAGE`
reruns from one stage on. Each stage runs in its own process (its time is its own) and the log
records its wall minutes beside the budget of 60 minutes per stage.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from memory.jsonfiles import load_json

RECIPE_PATH = Path(__file__).resolve().parent / "recipe.json"
STAGE_BUDGET_MINUTES = 60.0


def load_recipe(path: str | Path | None = None) -> dict[str, Any]:
    """The recipe at `path` (default: the shipped one), checked for its keys."""
    path = Path(path or RECIPE_PATH)
    recipe = load_json(path, "recipe")
    stages = recipe.get("stages")
    if not isinstance(stages, list) or not stages:
        raise ValueError(f"{path}: 'stages' must be a non-empty list")
    names = [s.get("name") for s in stages]
    for i, s in enumerate(stages):
        if not isinstance(s.get("name"), str) or not isinstance(s.get("argv"), list) or not s["argv"]:
            raise ValueError(f"{path}: stage {i} needs a 'name' and a non-empty 'argv' list")
        env = s.get("env", {})
        if not isinstance(env, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in env.items()):
            raise ValueError(f"{path}: stage {s['name']}'s 'env' must map variable names to strings")
    if len(set(names)) != len(names):
        raise ValueError(f"{path}: stage names repeat")
    return recipe


def stage_argv(stage: dict, work: Path) -> list[str]:
    """The stage's command line with {work} filled in."""
    return [str(a).replace("{work}", str(work)) for a in stage["argv"]]


def stage_env(stage: dict, work: Path) -> dict[str, str]:
    """The variables the stage sets, with {work} filled in."""
    return {k: str(v).replace("{work}", str(work)) for k, v in stage.get("env", {}).items()}


def check_stages(recipe: dict, names: list[str]) -> None:
    """Every name in `names` (a --from or --only stage) is one of the recipe's stages."""
    have = [s["name"] for s in recipe["stages"]]
    for name in names:
        if name not in have:
            raise ValueError(f"unknown stage {name!r}; stages: {', '.join(have)}")


OUTPUT_FLAGS = ("--out", "--calibrate", "--json")


def stage_outputs(argv: list[str]) -> list[Path]:
    """What a stage writes: the paths after its OUTPUT_FLAGS (the stage is done when they all exist)."""
    return [Path(argv[i + 1]) for i, a in enumerate(argv[:-1]) if a in OUTPUT_FLAGS]


__all__ = ["OUTPUT_FLAGS", "RECIPE_PATH", "STAGE_BUDGET_MINUTES", "check_stages", "load_recipe", "stage_argv", "stage_env",
           "stage_outputs"]
