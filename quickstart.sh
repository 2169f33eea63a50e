#!/usr/bin/env bash
# One-command setup for a fresh Debian machine with Python 3.11 and a fresh clone.
#   ./quickstart.sh demo   set up, then run the EffiNav demo episode (writes a Rerun recording)
#   ./quickstart.sh test   set up, then run the whole test suite (what .ci/run runs)
# Setup is idempotent: system libraries open3d needs (apt), a virtualenv in .venv, the project
# with the extras the chosen target needs.
set -euo pipefail
cd "$(dirname "$0")"
target="${1:-}"
case "$target" in
  demo|test) ;;
  *) echo "usage: ./quickstart.sh demo|test" >&2; exit 2 ;;
esac

# System libraries: open3d links libusb, libGL and libEGL; venv needs python3-venv on Debian.
apt_needed=()
for pkg in libusb-1.0-0 libgl1 libegl1 libgomp1; do
  dpkg -s "$pkg" >/dev/null 2>&1 || apt_needed+=("$pkg")
done
python3 -c 'import venv, ensurepip' 2>/dev/null || apt_needed+=(python3-venv)
if [ "$target" = test ] && ! command -v chromium >/dev/null 2>&1; then
  apt_needed+=(chromium)   # the browser test screenshots the Rerun web viewer
fi
if [ "${#apt_needed[@]}" -gt 0 ]; then
  sudo_cmd=""
  [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq "${apt_needed[@]}"
fi

[ -x .venv/bin/python ] || python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
if [ "$target" = test ]; then
  # scripts/test-extras.txt names the optional extras the test suite exercises.
  extras="dev,$(grep -v '^#' scripts/test-extras.txt | paste -sd, -)"
else
  extras="dev"
fi
.venv/bin/python -m pip install -q -e ".[${extras}]"

if [ "$target" = test ]; then
  # The Azure Kinect tests play a real recording through a worker in its own numpy < 2 venv.
  ./scripts/setup-kinect-venv.sh
fi

if [ "$target" = demo ]; then
  exec .venv/bin/effinav demo
else
  exec .venv/bin/python -m pytest -q
fi
