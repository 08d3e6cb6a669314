"""memory/ stays pure: no simulator, no perception, no tasks (docs/ARCHITECTURE.md, package borders)."""
import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = ("tasks", "perception", "policies", "mani_skill", "sapien", "torch", "gymnasium")


def test_memory_sources_import_nothing_forbidden():
    for path in (ROOT / "memory").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            for n in names:
                assert n.split(".")[0] not in FORBIDDEN, f"{path.name} imports {n}"


def test_importing_memory_and_search_loads_no_simulator():
    code = ("import sys, memory, policies.robot.search, policies.evaluation.search_experiment; "
            f"bad = [m for m in {FORBIDDEN[:2] + FORBIDDEN[3:]!r} if m in sys.modules]; print(bad)")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
