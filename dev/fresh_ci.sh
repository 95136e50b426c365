#!/usr/bin/env bash
# CI as a new machine runs it: the committed HEAD cloned into a temp folder, a fresh
# venv, empty pip and numba caches, then .ci/run.
#
#   bash dev/fresh_ci.sh             # the locked versions (constraints/ci.txt), as CI
#   bash dev/fresh_ci.sh --newest    # today's newest releases within pyproject.toml
#
# --newest is how the next breaking release is met on purpose, by a developer, rather
# than by a fresh CI machine by accident (CI only ever installs the lock). Run it before
# refreshing the lock (bash dev/lock.sh), after changing pyproject.toml's dependencies,
# and when torch, numpy, numba, gymnasium, onnx*, ray or the ROS wheels publish a
# release (about monthly). It prints the installed versions that differ from the lock.
# Passes: bash dev/lock.sh, commit the new lock with this run's test count. Fails: fix
# the code, or bound the release in pyproject.toml with a comment, before the lock moves.
# Needs ~7 GB of disk (PyPI's torch is the CUDA build) and the package index; installs
# take ~5 min, then the suite's time. Commit first: uncommitted changes are not tested.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
mode=locked
if [[ "${1:-}" == "--newest" ]]; then mode=newest; shift; fi
tmp="${HEIGHTNAV_FRESH_DIR:-$(mktemp -d)}"
git clone -q --no-hardlinks "$repo" "$tmp/heightnav"
python3 -m venv "$tmp/venv"
export PATH="$tmp/venv/bin:$PATH" XDG_CACHE_HOME="$tmp/cache" PIP_NO_CACHE_DIR=1 CI=true
unset NUMBA_CACHE_DIR VIRTUAL_ENV
python -m pip install -q --upgrade pip
if [[ $mode == newest ]]; then export HEIGHTNAV_CONSTRAINTS=""; fi
cd "$tmp/heightnav"
echo "dev/fresh_ci.sh: $mode versions, $(git log -1 --format='%h %s'), in $tmp"
start=$(date +%s)
status=0
bash .ci/run "$@" || status=$?
echo "dev/fresh_ci.sh: .ci/run exited $status after $(( $(date +%s) - start )) s"
python - <<'PY'
import importlib.metadata as md
import re
from pathlib import Path

norm = lambda n: re.sub(r"[-_.]+", "-", n).lower()
pins = re.findall(r"^([A-Za-z0-9_.\-]+)==(\S+)", Path("constraints/ci.txt").read_text(), re.M)
locked = {norm(k): v for k, v in pins}
have = {norm(d.metadata["Name"]): d.version for d in md.distributions()}
diff = [f"{n} {v} -> {have[n]}" for n, v in sorted(locked.items()) if n in have and have[n] != v]
print("versions that differ from constraints/ci.txt:", ", ".join(diff) or "none")
print("torch", have.get("torch"), "numpy", have.get("numpy"), "numba", have.get("numba"))
PY
exit $status
