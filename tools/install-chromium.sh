#!/usr/bin/env bash
# Headless Chromium for the report test (tests/test_report.py renders report.html and checks the
# screenshot): Debian's own `chromium` package, from the machine's configured apt sources.
set -euo pipefail

if command -v chromium >/dev/null || command -v chromium-browser >/dev/null; then
  echo "chromium: already installed"; exit 0
fi
if ! command -v apt-get >/dev/null; then
  echo "chromium: not installed and no apt-get: install Chromium by hand for the report test (it is skipped without)" >&2
  exit 0
fi
SUDO=(); [ "$(id -u)" -eq 0 ] || SUDO=(sudo)
"${SUDO[@]}" apt-get update -q
"${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends chromium
echo "chromium: $(chromium --version 2>/dev/null || echo installed)"
