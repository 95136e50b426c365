"""Mutation testing, on demand (not in CI): plant each bug of dev/mutants.yaml in a fresh
copy of the tree and run the tests it names; a mutant is killed when they fail.

    python dev/mutation.py                    # every mutant, 2 at a time
    python dev/mutation.py --only stuck-sum fov-not-wrapped --jobs 1
    python dev/mutation.py --check            # only check that every mutant still applies

Each mutant runs in its own copy with its own empty numba cache (numba's cache would
keep a changed callee's old machine code) and ``PYTHONPATH`` pointing at the copy. The
same test selection must pass on the unmutated copy first, or the run stops: a kill by
a test that fails anyway means nothing. Results: a table on stdout and a JSON report
(``--report``, default results/mutation/report.json).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc", ".pytest_cache")


def load_mutants(path: Path) -> list[dict]:
    mutants = yaml.safe_load(path.read_text())
    ids = [m["id"] for m in mutants]
    if len(set(ids)) != len(ids):
        raise SystemExit(f"{path}: duplicate mutant ids")
    for m in mutants:
        text = (ROOT / m["file"]).read_text()
        count = text.count(m["find"])
        if count != 1:
            raise SystemExit(f"mutant {m['id']}: its text occurs {count} times in {m['file']} "
                             "(the list is stale: update dev/mutants.yaml)")
    return mutants


def tracked_files() -> list[str]:
    """The repository's files (tracked, and new ones git does not ignore): tests read
    the README, configs and shipped models too."""
    out = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout.split("\n")
    return [f for f in out if f and (ROOT / f).is_file()]


def make_copy(where: Path, mutant: dict | None, source: Path = ROOT) -> None:
    if source == ROOT:
        for name in tracked_files():
            (where / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, where / name)
    else:
        shutil.copytree(source, where, ignore=IGNORE, dirs_exist_ok=True)
    if mutant is not None:
        path = where / mutant["file"]
        text = path.read_text()
        if text.count(mutant["find"]) != 1:
            raise RuntimeError(f"mutant {mutant['id']} no longer applies")
        path.write_text(text.replace(mutant["find"], mutant["replace"], 1))


def run_tests(where: Path, tests: list[str], timeout: float) -> tuple[int | None, float, str]:
    env = {**os.environ, "PYTHONPATH": str(where / "src"),
           "NUMBA_CACHE_DIR": str(where / ".numba_cache"), "PYTHONDONTWRITEBYTECODE": "1"}
    # -n 0: one process per mutant; --jobs runs mutants side by side instead
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-n", "0", "-p", "no:cacheprovider",
           *tests]
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=where, env=env, capture_output=True, text=True,
                              timeout=timeout)
    except subprocess.TimeoutExpired:
        return None, time.perf_counter() - t0, "timeout"
    tail = (proc.stdout + proc.stderr).strip().splitlines()
    return proc.returncode, time.perf_counter() - t0, tail[-1] if tail else ""


def one(mutant: dict | None, tests: list[str], timeout: float, source: Path) -> dict:
    with tempfile.TemporaryDirectory(prefix="heightnav-mutant-") as tmp:
        where = Path(tmp)
        make_copy(where, mutant, source)
        rc, seconds, last = run_tests(where, tests, timeout)
    status = ("timeout" if rc is None else "survived" if rc == 0 else
              "killed" if rc == 1 else f"error (pytest exit {rc})")
    return {"id": mutant["id"] if mutant else "baseline", "status": status,
            "seconds": round(seconds, 1), "last_line": last}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mutants", default=str(ROOT / "dev" / "mutants.yaml"))
    ap.add_argument("--only", nargs="*", default=None, metavar="ID")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=1200.0, help="seconds per mutant")
    ap.add_argument("--report", default=str(ROOT / "results" / "mutation" / "report.json"))
    ap.add_argument("--check", action="store_true", help="only check that mutants apply")
    ap.add_argument("--skip-baseline", action="store_true")
    ap.add_argument("--merge", action="store_true",
                    help="update the mutants run now in an existing report, keep the rest")
    args = ap.parse_args()
    mutants = load_mutants(Path(args.mutants))
    if args.only:
        unknown = set(args.only) - {m["id"] for m in mutants}
        if unknown:
            raise SystemExit(f"unknown mutant ids: {sorted(unknown)}")
        mutants = [m for m in mutants if m["id"] in args.only]
    if args.check:
        print(f"{len(mutants)} mutants apply")
        return 0
    # one snapshot of the tree at the start: edits made while the run goes on do not
    # leak into later mutants
    snapshot_dir = tempfile.TemporaryDirectory(prefix="heightnav-mutation-snapshot-")
    snapshot = Path(snapshot_dir.name)
    make_copy(snapshot, None)
    if not args.skip_baseline:
        selection = sorted({t for m in mutants for t in m["tests"]})
        base = one(None, selection, args.timeout * 2, snapshot)
        print(f"baseline ({len(selection)} test files): {base['status']} in "
              f"{base['seconds']} s")
        if base["status"] != "survived":  # "survived" = the tests pass
            print(f"the unmutated tree fails its tests: {base['last_line']}")
            return 2
    t0 = time.perf_counter()
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        futures = [pool.submit(one, m, m["tests"], args.timeout, snapshot) for m in mutants]
        results = []
        for m, fut in zip(mutants, futures, strict=True):
            res = fut.result()
            res["file"], res["tests"] = m["file"], m["tests"]
            results.append(res)
            print(f"{res['status']:>10s}  {res['seconds']:7.1f} s  {m['id']}  ({m['file']})",
                  flush=True)
    snapshot_dir.cleanup()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    for r, m in zip(results, mutants, strict=True):
        r["commit"] = commit  # the tree it ran on (uncommitted edits included)
        r["equivalent"] = bool(m.get("equivalent", False))
    out = Path(args.report)
    if args.merge and out.exists():
        old = {r["id"]: r for r in json.loads(out.read_text())["results"]}
        old.update({r["id"]: r for r in results})
        order = [m["id"] for m in load_mutants(Path(args.mutants))]
        results = [old[i] for i in order if i in old]
    judged = [r for r in results if not r.get("equivalent")]
    killed = sum(r["status"] == "killed" for r in judged)
    report = {"mutants": len(results), "equivalent": [r["id"] for r in results
                                                      if r.get("equivalent")],
              "killed": killed, "kill_rate": killed / len(judged) if judged else float("nan"),
              "survivors": [r["id"] for r in judged if r["status"] != "killed"],
              "wall_seconds": round(time.perf_counter() - t0, 1), "results": results}
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=1))
    print(f"killed {killed} of {len(judged)} non-equivalent mutants "
          f"({report['kill_rate']:.0%}; {len(report['equivalent'])} equivalent); "
          f"survivors: {report['survivors'] or 'none'} -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
