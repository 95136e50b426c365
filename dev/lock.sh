#!/usr/bin/env bash
# Regenerate constraints/ci.txt, the pinned versions of every package .ci/run installs.
#
#   bash dev/lock.sh            # resolve the newest versions that pyproject.toml allows
#
# Tool: uv (`pip install uv`), `uv pip compile`, for the Python of this machine kind.
# Refresh it when `bash dev/fresh_ci.sh --newest` passes with newer releases (commit the
# new lock with that run's test count in the message), or when pyproject.toml's
# dependencies change. CI never resolves: it installs exactly these versions.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v uv >/dev/null || { echo "dev/lock.sh: needs uv (pip install uv)" >&2; exit 2; }
python_version="${HEIGHTNAV_LOCK_PYTHON:-$(python -c 'import sys; print("%d.%d" % sys.version_info[:2])')}"
uv pip compile pyproject.toml constraints/ci.in \
  --extra test --extra ros --extra export --extra ray \
  --overrides constraints/ci-overrides.txt \
  --python-version "$python_version" \
  --custom-compile-command "bash dev/lock.sh" \
  --quiet -o constraints/ci.txt
echo "constraints/ci.txt: $(grep -c '==' constraints/ci.txt) pins for Python $python_version"
