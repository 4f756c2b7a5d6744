#!/usr/bin/env bash
# One-step setup on Debian 12: installs the missing packages of tools/debian-packages.txt,
# fetches the sample data (data/fetch.sh), then configures and builds into build/.
# Usage: bash tools/setup.sh [extra cmake -D options]   (BUILD_DIR overrides build/)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}

mapfile -t pkgs < <(grep -v '^\s*#' "$root/tools/debian-packages.txt" | grep -v '^\s*$')
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  sudo_cmd=""
  [ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

bash "$root/data/fetch.sh"

# Python tools (Mitsuba 3 for ground truth, matplotlib for reports) in one venv (.venv) that every build shares.
venv=$root/.venv
if ! "$venv/bin/python" -c "import mitsuba, numpy, matplotlib" 2>/dev/null; then
  echo "setup: installing tools/python-requirements.txt into $venv"
  /usr/bin/python3 -m venv "$venv" # Debian's Python, as on a fresh machine
  "$venv/bin/pip" install -q --disable-pip-version-check -r "$root/tools/python-requirements.txt"
fi

cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DWL_PYTHON="$venv/bin/python" "$@"
cmake --build "$build" -j"$(nproc)"
