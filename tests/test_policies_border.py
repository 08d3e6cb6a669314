"""tasks/ is the one door to the simulator: policies/ and scripts/ reach SAPIEN and ManiSkill only
through it (docs/ARCHITECTURE.md, package borders)."""
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("package", ["policies", "scripts"])
def test_no_simulator_import_statements(package):
    for path in (ROOT / package).rglob("*.py"):
        for line in path.read_text().splitlines():
            s = line.strip()
            for mod in ("sapien", "mani_skill"):
                assert not s.startswith((f"import {mod}", f"from {mod}")), f"{path}: {s}"
