#!/usr/bin/env bash
# The light install as a new user makes it: a fresh venv, `pip install` of heightnav with
# no extra (so no torch), then `heightnav demo` twice (the first run compiles the
# simulator's kernels into an empty cache) and one evaluation of a shipped model. Prints
# the install time, the venv's size and each command's time; fails if torch got in or
# a command fails.
#
#   bash dev/light_install.sh               # python -m build (wheel + sdist), twine check,
#                                           # then pip install of that wheel
#   bash dev/light_install.sh --editable    # pip install -e .
#   bash dev/light_install.sh --editable --warm-cache   # CI: the kernels the suite compiled
#
# Versions: constraints/ci.txt, as CI (HEIGHTNAV_CONSTRAINTS="" for the newest).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
mode="" warm=""
for arg in "$@"; do
  case "$arg" in
    --editable) mode=--editable ;;
    --warm-cache) warm=1 ;;
    *) echo "dev/light_install.sh: unknown argument $arg" >&2; exit 2 ;;
  esac
done
lockfile=${HEIGHTNAV_CONSTRAINTS-constraints/ci.txt}
lock=()
if [[ -n "$lockfile" ]]; then lock=(-c "$root/$lockfile"); fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
python -m venv "$tmp/venv"
py="$tmp/venv/bin/python"
"$py" -m pip install -q --upgrade pip >/dev/null 2>&1 || true
now() { date +%s.%N; }
secs() { python -c "print(f'{$2 - $1:.1f}')"; }
target=(-e "$root")
if [[ "$mode" != "--editable" ]]; then
  # the release artefacts, built and checked in a venv of their own (not measured)
  python -m venv "$tmp/tools"
  "$tmp/tools/bin/python" -m pip install -q build twine
  "$tmp/tools/bin/python" -m build -q --outdir "$tmp/dist" "$root" >/dev/null
  "$tmp/tools/bin/python" -m twine check --strict "$tmp/dist"/*
  models=$(python -c "import sys, zipfile; print(sum(n.startswith('heightnav/models/') and n.endswith('.npz') for n in zipfile.ZipFile(sys.argv[1]).namelist()))" "$tmp/dist"/*.whl)
  shipped=$(ls "$root"/src/heightnav/models/*.npz | wc -l)
  [[ "$models" == "$shipped" ]] || { echo "the wheel holds $models of $shipped models" >&2; exit 1; }
  target=("$tmp/dist"/*.whl)
fi
t0=$(now)
"$py" -m pip install -q "${lock[@]}" "${target[@]}"
t1=$(now)
if "$py" -c "import torch" >/dev/null 2>&1; then
  echo "dev/light_install.sh: torch was installed by the base install" >&2
  exit 1
fi
size=$(du -sm "$tmp/venv" | cut -f1)
if [[ -z "$warm" ]]; then
  export NUMBA_CACHE_DIR="$tmp/numba"  # an empty kernel cache, as on a new machine
fi
cd "$tmp"
t2=$(now); "$tmp/venv/bin/heightnav" demo --out demo1.gif
t3=$(now); "$tmp/venv/bin/heightnav" demo --out demo2.gif
t4=$(now); "$tmp/venv/bin/heightnav" eval --policy homogat --episodes 5 --no-progress
t5=$(now)
"$tmp/venv/bin/heightnav" train --set total_steps=64 2>train.err && exit 1 || true
grep -q "heightnav\[train\]" train.err || { cat train.err >&2; exit 1; }
echo "light install (${mode:-wheel}): pip install $(secs "$t0" "$t1") s, venv ${size} MB"
echo "first heightnav demo ($([[ -n "$warm" ]] && echo "warm kernel cache" || echo "compiles the kernels")): $(secs "$t2" "$t3") s"
echo "second heightnav demo (cached kernels): $(secs "$t3" "$t4") s"
echo "heightnav eval --policy homogat --episodes 5: $(secs "$t4" "$t5") s"
echo "install + cached demo: $(python -c "print(f'{($t1 - $t0) + ($t4 - $t3):.1f}')") s"
