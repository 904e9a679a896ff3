#!/usr/bin/env bash
# Creates the small Python environment the tests use as independent readers (numpy, plyfile). Idempotent.
# It never installs torch: the body-model converter (scripts/convert_anny.py) has its own one-off env.
set -euo pipefail
ENV=${1:-.venv}
if [ ! -x "$ENV/bin/python" ]; then
  python3 -m venv "$ENV"
fi
"$ENV/bin/python" -m pip install -q --disable-pip-version-check -r scripts/requirements-test.txt
echo "setup-python: $ENV ready"
