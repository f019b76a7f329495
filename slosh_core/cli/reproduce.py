"""CLI command ``slosh reproduce``: the paper's figures (PNG + CSV) and the comparison report REPORT.md."""

from __future__ import annotations

import sys

from .common import add_command, check_output_dir, check_output_file, emit


def cmd_reproduce(args) -> int:
    """Regenerate the paper's figures and the comparison report into ``--out``."""
    from ..reproduce import reproduce

    check_output_dir("--out", args.out)
    check_output_file("--report", args.report, create_folder=True)

    def progress(done, total, message):
        if not args.json:
            print(f"[{done}/{total}] {message}", file=sys.stderr)

    report = reproduce(args.out, fast=args.fast, progress=progress, report_path=args.report)
    payload = {"out": str(report.out), "files": [str(p) for p in report.files], "rows": len(report.rows),
               "timings": report.timings}
    emit(args, payload, f"wrote {len(report.files)} files and REPORT.md to {report.out}")
    return 0


def register(sub) -> None:
    """Add ``reproduce`` to the subparsers ``sub``."""
    sp = add_command(sub, "reproduce", cmd_reproduce, "regenerate the paper's figures and REPORT.md",
                     description="regenerate the paper's figures (PNG + CSV) and the comparison report REPORT.md",
                     param_flags=False)
    sp.add_argument("--out", default="reproduction", help="output folder (default ./reproduction)")
    sp.add_argument("--fast", action="store_true", help="coarser grids and shorter runs (CI smoke test)")
    sp.add_argument("--report", default=None, metavar="FILE", help="where to write the report (default OUT/REPORT.md)")
