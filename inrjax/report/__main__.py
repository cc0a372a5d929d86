"""``python -m inrjax.report RUN_OR_MULTIRUN_DIR``: (re)build ``report.html`` from a run's files alone."""

from __future__ import annotations

import argparse
import sys

from inrjax.report.page import write_report


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("path", help="a run folder (with metrics.json) or a multirun folder (jobs beneath it)")
    a = ap.parse_args(argv)
    try:
        out = write_report(a.path)
    except FileNotFoundError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"report: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
