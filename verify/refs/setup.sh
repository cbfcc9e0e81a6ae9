#!/usr/bin/env bash
# Creates verify/refs/.venv with the pinned reference tools from PyPI (about 0.5 GB, about 20 s; CPython >= 3.11).
# The only install step the references need: no Debian package is required (Mitsuba's scalar_rgb variant works
# on a bare machine; make_fixtures.py switches to llvm_ad_rgb only where Debian's libllvm19 is installed).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
python="${PYTHON:-python3}"
"$python" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "numpy 2.4 needs CPython >= 3.11")'
if [ ! -x "$here/.venv/bin/python" ]; then
    "$python" -m venv "$here/.venv"
fi
"$here/.venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$here/requirements.txt"
"$here/.venv/bin/python" -c 'import mitsuba, drjit, trimesh, embreex, rtree, scipy, numpy'
