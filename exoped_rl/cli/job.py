"""The main job: train the default config on a short budget, evaluate it against the
baselines and write the report with plots.

    exoped-job --config configs/main.yaml [--out results/main] [--set KEY=VALUE]

--set changes the training config (e.g. --set total_timesteps=20000 for a quick look). The
run folder goes to <out>/runs/, the report (report.md, table, JSON, CSV, plots, videos) to
<out>/report/. See exoped_rl.studies.job for the job file. ``bash scripts/main.sh`` runs it
after the paper's figures.

Exit codes: 0 done, 1 bad input, 2 bad command line, 130 interrupted (resume the run with
train.py --resume, then run evaluate.py on it).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="\n\n".join(__doc__.split("\n\n")[1:]),
    )
    parser.add_argument("--config", type=Path, required=True, help="job file (configs/main.yaml)")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: job's)")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a training config key",
    )
    args = parser.parse_args(argv)
    command = [sys.executable, *sys.argv] if argv is None else ["exoped-job", *argv]

    from exoped_rl.agents.loading import EvaluationError
    from exoped_rl.config.validation import ConfigError
    from exoped_rl.studies.job import run_job
    from exoped_rl.train.training import TrainingError, TrainingInterrupted, interrupt_on_sigterm

    interrupt_on_sigterm()
    try:
        result = run_job(args.config, out=args.out, overrides=args.overrides, command=command)
    except (ConfigError, EvaluationError, TrainingError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except TrainingInterrupted as e:
        print(f"stopped: {e}", file=sys.stderr)
        return 130 if e.reason == "interrupted" else 1
    print(result.table)
    print(f"run: {result.run_dir}")
    print(f"report: {result.report_dir / 'report.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
