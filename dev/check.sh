#!/usr/bin/env bash
# Every check CI runs, in order, on an installed checkout (.ci/run installs, then calls
# this): ruff, the import-layer check (every import, in functions too: no cycle, nothing upward;
# dev/import_graph.py), the README's test command (pytest, with any arguments given
# here), and the light install in a fresh venv without torch (dev/light_install.sh).
#
#   bash dev/check.sh              # all of it
#   bash dev/check.sh -k maps      # pytest arguments pass through
set -euo pipefail
cd "$(dirname "$0")/.."
ruff check .
python dev/import_graph.py --all
python -m pytest "$@"
bash dev/light_install.sh --editable --warm-cache
