#!/usr/bin/env bash
# Print an interpreter in 3.10-3.12: mani-skill 3.0.1 needs mplib 0.1.1, which has no wheel for 3.13.
for cand in python3.12 python3.11 python3.10 python3 python; do
  command -v "$cand" >/dev/null 2>&1 || continue
  if "$cand" -c 'import sys; sys.exit(0 if (3, 10) <= sys.version_info[:2] <= (3, 12) else 1)' 2>/dev/null; then
    command -v "$cand"; exit 0
  fi
done
echo "hideseek needs Python 3.10, 3.11 or 3.12 (mani-skill 3.0.1 depends on mplib 0.1.1, which has no" >&2
echo "wheels for newer Pythons). Install one (e.g. apt-get install python3.11, or pyenv) and rerun make." >&2
exit 1
