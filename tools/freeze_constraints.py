"""Write constraints.txt (`make constraints`): the versions of the packages in the venv, which `make
setup` then installs, so that a fresh machine reproduces the runs in docs/ (newer numpy, scipy,
gymnasium or trimesh change their trajectories).

Left out: torch and everything it requires (the Makefile's TORCH_SPEC, or a GPU machine's own
torch, brings its own), and this project. The Python version the pins were resolved for is the
header's `# python X.Y` line: the Makefile uses the file only under that version (newer pins may
need a newer Python). Written to a temporary file and moved into place, so a failure leaves the
old file."""
from __future__ import annotations

import importlib.metadata as md
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

HEADER = """# The versions the project's measurements (docs/) were made with; `make setup` installs them
# (pip install -c constraints.txt) under the Python below. torch and what it requires are left to
# the Makefile's TORCH_SPEC. Rewritten from the venv by `make constraints`.
# python {python}
"""


def torch_closure() -> set[str]:
    """torch and the packages it requires, recursively (markers evaluated here, extras left out)."""
    seen, todo = set(), ["torch"]
    while todo:
        name = todo.pop()
        if canonicalize_name(name) in seen:
            continue
        seen.add(canonicalize_name(name))
        try:
            reqs = md.requires(name) or []
        except md.PackageNotFoundError:
            continue
        for r in map(Requirement, reqs):
            if r.marker is None or r.marker.evaluate({"extra": ""}):
                todo.append(r.name)
    return seen


def main(out: str = "constraints.txt") -> int:
    frozen = subprocess.run([sys.executable, "-m", "pip", "freeze", "--exclude-editable"], check=True,
                            capture_output=True, text=True).stdout.splitlines()
    skip = torch_closure() | {"hideseek"}
    pins = [ln for ln in frozen if ln and not ln.startswith("#") and canonicalize_name(re.split(r"[=@ ]", ln)[0]) not in skip]
    if not pins:
        raise SystemExit("pip freeze listed no packages: constraints.txt left as it was")
    text = HEADER.format(python="%d.%d" % sys.version_info[:2]) + "\n".join(pins) + "\n"
    fd, tmp = tempfile.mkstemp(dir=Path(out).resolve().parent, prefix=".constraints")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, out)
    print(f"{out}: {len(pins)} packages pinned, torch's {len(skip) - 1} left to TORCH_SPEC")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(*sys.argv[1:]))
