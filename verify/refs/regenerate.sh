#!/usr/bin/env bash
# Regenerates the committed fixtures (verify/fixtures) from the pinned tools: `verify/refs/regenerate.sh`.
# Extra arguments go to make_fixtures.py (`--out DIR` to write elsewhere, `--only VIEW...` for some views).
# Reads the lego poses from $NSR_DATA, default ../shared/data beside the repository.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
"$here/setup.sh"
exec "$here/.venv/bin/python" "$here/make_fixtures.py" "$@"
