#!/usr/bin/env bash
# Install the Debian/Ubuntu packages ThermoTeach needs, only those that are missing.
#   libusb-1.0-0           open3d's native library links it
#   libgl1 libegl1         VTK (pyvista) rendering
#   libxkbcommon-x11-0 libxcb-*  Qt's xcb platform plugin (the app window)
#   libfontconfig1 libdbus-1-3  Qt
#   xvfb xauth             virtual X server for the 3D widget tests and headless screenshots
#   python3-venv           the virtual environment
# Uses sudo when not root. Set THERMOTEACH_SKIP_APT=1 to skip (e.g. a machine you manage yourself).
set -euo pipefail

PKGS=(
  libusb-1.0-0 libgl1 libegl1 libglib2.0-0 libfontconfig1 libdbus-1-3
  libxkbcommon0 libxkbcommon-x11-0 libxcb-cursor0 libxcb-icccm4 libxcb-image0 libxcb-keysyms1
  libxcb-randr0 libxcb-render-util0 libxcb-shape0 libxcb-xfixes0 libxcb-xinerama0 libxcb-xkb1
  libx11-xcb1 xvfb xauth
)

if [[ "${THERMOTEACH_SKIP_APT:-0}" == "1" ]]; then
  exit 0
fi
if ! command -v dpkg-query >/dev/null 2>&1 || ! command -v apt-get >/dev/null 2>&1; then
  echo "install-system-deps: not a Debian/Ubuntu system; install the equivalents of: ${PKGS[*]}" >&2
  exit 0
fi

missing=()
for p in "${PKGS[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
# python3 -m venv needs ensurepip; Debian ships it in python3-venv / python3.X-venv.
PY="${PYTHON:-python3.11}"
if command -v "$PY" >/dev/null 2>&1 && ! "$PY" -c "import ensurepip, venv" >/dev/null 2>&1; then
  missing+=("python3-venv")
fi
if ((${#missing[@]} == 0)); then
  exit 0
fi

SUDO=""
if [[ "$(id -u)" != "0" ]]; then
  SUDO="sudo"
fi
echo "install-system-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
