#!/usr/bin/env bash
# Make sure SAPIEN can find a Vulkan device: a GPU driver if there is one, otherwise Mesa's
# lavapipe (CPU) at version >= 24.3, the first that SAPIEN 3.0.3 accepts.
# Debian 12 ships Mesa 22.3, so there it comes from bookworm-backports, added from the mirror that
# the machine's own apt sources already name (never a hard-coded host).
set -euo pipefail

MIN_MESA="24.3"
have_gpu_icd() {
  ls /usr/share/vulkan/icd.d/nvidia_icd*.json /etc/vulkan/icd.d/nvidia_icd*.json >/dev/null 2>&1
}
mesa_version() {
  dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null | sed -E 's/^[0-9]+://; s/[-+~].*$//'
}
mesa_ok() {
  local v; v=$(mesa_version)
  [ -n "$v" ] && dpkg --compare-versions "$v" ge "$MIN_MESA"
}

if have_gpu_icd; then echo "vulkan: GPU driver found, nothing to install"; exit 0; fi
if mesa_ok; then echo "vulkan: Mesa $(mesa_version) already installed"; exit 0; fi

if ! command -v apt-get >/dev/null; then
  echo "vulkan: no GPU Vulkan driver and no apt-get: install Mesa's Vulkan drivers >= $MIN_MESA by hand" >&2
  exit 1
fi
SUDO=(); [ "$(id -u)" -eq 0 ] || SUDO=(sudo)
. /etc/os-release
APT_INSTALL=("${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends)

if [ "${ID:-}" = "debian" ] && [ "${VERSION_CODENAME:-}" = "bookworm" ]; then
  # The URI of the main Debian archive, as the machine's sources name it (deb822 or one-line).
  uri=$(grep -h -E '^URIs:' /etc/apt/sources.list.d/*.sources 2>/dev/null | awk '{print $2}' | grep -v -- '-security' | head -n1 || true)
  if [ -z "$uri" ]; then
    uri=$(grep -h -E '^deb ' /etc/apt/sources.list /etc/apt/sources.list.d/*.list 2>/dev/null | grep -v -- '-security' | awk '{print $2}' | head -n1 || true)
  fi
  [ -n "$uri" ] || { echo "vulkan: cannot find the Debian mirror in the apt sources" >&2; exit 1; }
  if ! grep -rqs 'bookworm-backports' /etc/apt/sources.list /etc/apt/sources.list.d/; then
    echo "vulkan: adding bookworm-backports from $uri"
    printf 'Types: deb\nURIs: %s\nSuites: bookworm-backports\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' "$uri" \
      | "${SUDO[@]}" tee /etc/apt/sources.list.d/hideseek-backports.sources >/dev/null
  fi
  "${SUDO[@]}" apt-get update -q
  "${APT_INSTALL[@]}" -t bookworm-backports mesa-vulkan-drivers libvulkan1
else
  "${SUDO[@]}" apt-get update -q
  "${APT_INSTALL[@]}" mesa-vulkan-drivers libvulkan1
fi

if ! mesa_ok; then
  echo "vulkan: installed Mesa $(mesa_version), but SAPIEN needs >= $MIN_MESA on a CPU-only machine" >&2
  exit 1
fi
echo "vulkan: Mesa $(mesa_version) installed"
