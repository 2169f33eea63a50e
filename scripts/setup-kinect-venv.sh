#!/usr/bin/env bash
# Make .venv-kinect: the Azure Kinect worker's venv (numpy < 2 + pyk4a-bundle + OpenCV).
# Idempotent; the worker finds the project through PYTHONPATH, so effinav is not installed
# here. Override the interpreter the bridge uses with EFFINAV_KINECT_PYTHON.
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x .venv-kinect/bin/python ] || python3 -m venv .venv-kinect
.venv-kinect/bin/python -m pip install -q -r scripts/kinect-requirements.txt
.venv-kinect/bin/python -c 'import pyk4a, cv2, numpy; print("kinect venv: pyk4a ok, numpy",
numpy.__version__, "opencv", cv2.__version__)'
