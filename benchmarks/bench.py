"""Run the benchmarks behind benchmarks/README.md and print their markdown tables.

    python benchmarks/bench.py [--quick] [--out benchmarks/results] [--cases GROUP ...]

The same as ``pcs-sym bench --out DIR``: writes DIR/bench.json (every number),
DIR/bench.md (the tables) and DIR/scaling.png. The optional peers are used when present:

* PyElastica: ``pip install -e '.[bench]'`` (the ``pyelastica`` package);
* the paper's code (robotsorcerer/DCM, PyTorch): a checkout kept outside this repository,
  with ``PCS_SYM_DCM_PATH`` set to its ``python/`` folder and ``PCS_SYM_DCM_PYTHON`` to an
  interpreter that has ``torch`` and ``absl-py`` (see benchmarks/README.md).

Missing peers give "skipped: …" cases; a failure of pcs-sym's own case or of the
comparison code stops the run with exit status 1 (the tables of what was measured are
printed and written all the same).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

from pcs_sym.bench import CASE_GROUPS, BenchSettings, markdown_report, run_benchmarks
from pcs_sym.errors import SolverError


def main() -> int:
    """Parse the arguments, run, print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", default=str(Path(__file__).resolve().parent / "results"))
    parser.add_argument("--cases", nargs="+", default=list(CASE_GROUPS), choices=CASE_GROUPS)
    args = parser.parse_args()
    settings = BenchSettings.quick_settings() if args.quick else BenchSettings.full()
    settings = replace(settings, cases=tuple(args.cases))
    command = "python benchmarks/bench.py " + " ".join(sys.argv[1:])
    try:
        result = run_benchmarks(settings, out=args.out, progress=True, command=command.strip())
    except SolverError as exc:
        print(markdown_report(exc.state))
        print(f"bench.py: failed: {exc}", file=sys.stderr)
        return 1
    print(markdown_report(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
