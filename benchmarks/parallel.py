"""Wall time of one embedded A-EQA run: sequential, in local worker processes, and as Ray tasks.

Usage: ``python benchmarks/parallel.py [--houses N] [--workers W] [--no-ray] [--keep DIR]``

Runs ``obsgraph bench a-eqa --suite embedded --houses N --seed 3000 --method obsgraph,E2`` (the
development houses; 2 questions a house, a 20-step budget, the 320 × 240 rig) three times into
fresh run folders, each as its own ``obsgraph`` process, so start-up (imports, the MiniLM model)
is counted: sequentially, with ``--workers W``, and with ``--ray`` on a Ray instance the command
starts on this machine (skipped without ``pip install 'obsgraph[ray]'`` or with ``--no-ray``).
It prints a table of wall times and the speed-up over the sequential run, and checks that every
run wrote the same records: each record file, without the fields that measure time
(``latency_s``) and the checksum over them, must equal the sequential run's. Exits 1 if not.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: Fields of a record that measure time, not behaviour.
TIMING_FIELDS = frozenset({"latency_s", "sha256"})


def records(folder: Path) -> dict[str, dict[str, object]]:
    """Every record of a run folder without its timing fields, by ``method/question``."""
    found = {}
    for path in sorted(folder.glob("*/*.json")):
        data = json.loads(path.read_text(encoding="utf-8"))
        found[f"{path.parent.name}/{path.stem}"] = {k: v for k, v in data.items() if k not in TIMING_FIELDS}
    return found


def run(args: list[str], out: Path) -> float:
    """Wall seconds of one ``obsgraph bench a-eqa`` process writing into ``out``."""
    command = [sys.executable, "-m", "obsgraph.cli.main", "bench", "a-eqa", *args, "--out", str(out)]
    started = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, env={**os.environ, "OMP_NUM_THREADS": "1"})
    return time.perf_counter() - started


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--houses", type=int, default=4)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--no-ray", action="store_true")
    parser.add_argument("--keep", type=Path, default=None, help="write the run folders here instead of a temporary one")
    options = parser.parse_args()
    common = [
        "--suite",
        "embedded",
        "--houses",
        str(options.houses),
        "--seed",
        "3000",
        "--method",
        "obsgraph,E2",
        "--questions-per-house",
        "2",
        "--max-steps",
        "20",
        "--no-progress",
    ]
    variants = [("sequential", []), (f"--workers {options.workers}", ["--workers", str(options.workers)])]
    if not options.no_ray and importlib.util.find_spec("ray") is not None:
        variants.append(("--ray (local instance)", ["--ray"]))
    root = options.keep or Path(tempfile.mkdtemp(prefix="obsgraph-parallel-"))
    rows, reference, same = [], None, True
    for name, extra in variants:
        out = root / name.split()[0].strip("-")
        seconds = run(common + extra, out)
        found = records(out)
        reference = found if reference is None else reference
        identical = found == reference
        same &= identical
        rows.append((name, seconds, len(found), identical))
    base = rows[0][1]
    print(f"A-EQA, {options.houses} development houses, obsgraph and E2, 2 questions a house; {os.cpu_count()} CPUs")
    print(f"{'run':<24} {'wall s':>8} {'speed-up':>9} {'records':>8}  same records")
    for name, seconds, n, identical in rows:
        print(f"{name:<24} {seconds:8.1f} {base / seconds:8.2f}x {n:8d}  {'yes' if identical else 'NO'}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
