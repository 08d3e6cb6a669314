"""perception/ never imports the simulator or tasks, and of memory only the shared Box
(docs/ARCHITECTURE.md, package borders)."""
import subprocess
import sys
from pathlib import Path

FORBIDDEN = ("tasks", "policies", "mani_skill", "sapien")


def test_importing_perception_pulls_in_no_simulator():
    code = (
        "import sys, perception, perception.bench, perception.synthetic\n"
        "from perception.relevancy import get_backend\n"
        "get_backend('groundtruth')\n"
        f"bad = [m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r}]\n"
        "assert not bad, bad\n"
        "assert 'torch' not in sys.modules, 'torch is only for the clip backend'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=Path(__file__).resolve().parents[1])


def test_no_forbidden_import_statements():
    root = Path(__file__).resolve().parents[1] / "perception"
    for path in root.rglob("*.py"):
        for line in path.read_text().splitlines():
            s = line.strip()
            for mod in FORBIDDEN:
                assert not s.startswith((f"import {mod}", f"from {mod}")), f"{path}: {s}"
            if s.startswith(("import memory", "from memory")):
                assert s.startswith(("from memory.boxes import ", "from memory.jsonfiles import ")), f"{path}: {s}"
