"""``exoped-study``: learning studies, their sweeps and their held-out report.

    exoped-study run STUDY.yaml [--address auto|ray://HOST:PORT] [--num-cpus N] [--out DIR]
    exoped-study report STUDY.yaml [--out DIR] [--fresh]
    exoped-study tune SWEEP.yaml [--address ...] [--num-cpus N] [--out DIR]
    exoped-study report --runs RUNS --out REPORT [--episodes N ...]   (exoped_rl.study)
    exoped-study node --head|--address=HEAD:PORT [ray start's options]

``run`` trains the study's unfinished runs as Ray Tune trials (a local Ray instance of this
machine's cores without ``--address``), then writes its report; ``report STUDY.yaml`` writes
the report alone; ``tune`` runs a sweep and writes its best config; ``report --runs`` (or
the arguments without a subcommand, as before) is ``python -m exoped_rl.study`` over a folder
of run folders; ``node`` is ``ray start`` (a cluster's head or worker) once this machine's
token for the cluster is found. ``--out`` replaces the file's ``out`` (the study or sweep
folder). Studies and sweeps need the ``cluster`` extra (Ray Tune, Optuna); see
``docs/cluster.md``.

Exit codes: 0 done, 1 bad input, a failed trial or a missing or refused Ray token (the message
says which and how to fix it), 2 bad command line.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="exoped-study",
        description="Learning studies and sweeps on Ray Tune, and the study's held-out report.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="\n\n".join(__doc__.split("\n\n")[1:]),
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for name, what in (("run", "study"), ("tune", "sweep")):
        p = sub.add_parser(name, help=f"run a {what} file on Ray Tune")
        p.add_argument("file", type=Path, help=f"the {what} YAML (configs/studies/)")
        p.add_argument("--address", help="Ray cluster: auto, HOST:PORT or ray://HOST:PORT")
        p.add_argument("--num-cpus", type=int, help="CPUs of a local Ray instance")
        p.add_argument("--out", type=Path, help=f"the {what} folder (default: the file's out)")
        if name == "run":
            p.add_argument("--no-report", action="store_true", help="train only")
    p = sub.add_parser(
        "report",
        help="the study's report (or exoped_rl.study's with --runs)",
        description="The report of a study file; with --runs RUNS --out REPORT instead of a "
        "file, exoped_rl.study's report over a folder of run folders (its --help: "
        "python -m exoped_rl.study --help).",
    )
    p.add_argument("file", type=Path, help="the study YAML")
    p.add_argument("--out", type=Path, help="the study folder (default: the file's out)")
    p.add_argument(
        "--fresh",
        action="store_true",
        help="walk every test episode again (default: a task whose runs, baselines and test "
        "seeds are unchanged takes its episodes from the last report)",
    )
    sub.add_parser(
        "node",
        help="start a cluster's head or worker: ray start, once the token is found",
        description="exoped-study node --head [--port=6379 ...] or exoped-study node "
        "--address=HEAD:PORT [...]: every argument goes to `ray start` (its --help: ray start "
        "--help), after checking that this machine has the cluster's token (docs/cluster.md).",
    )
    return parser


def _node(args: Sequence[str]) -> int:
    """``ray start args``, the token checked first; 1 with one line if it is missing or
    refused, or if ``ray start`` fails."""
    import click

    from exoped_rl.cluster.connection import ClusterAuthError, start_node

    try:
        start_node(args)
    except ClusterAuthError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except click.ClickException as e:  # ray start's own refusals (bad options, a port in use)
        print(f"error: ray start: {e.format_message()}", file=sys.stderr)
        return 1
    except click.exceptions.Exit as e:
        return e.exit_code
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0].startswith("-") and args[0] not in ("-h", "--help"):
        args = ["report", *args]
    if args[0] == "report" and any(a == "--runs" or a.startswith("--runs=") for a in args):
        from exoped_rl.study import main as report_runs

        return report_runs(args[1:])
    if args[0] == "node" and not {"-h", "--help"} & set(args[1:]):
        return _node(args[1:])  # ray start's options, not parsed here
    parsed = _parser().parse_args(args)

    from exoped_rl.cluster.connection import ClusterAuthError
    from exoped_rl.config.validation import ConfigError

    try:
        if parsed.command == "tune":
            return _tune(parsed)
        return _study(parsed)
    except (ConfigError, ClusterAuthError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1


def _study(args: argparse.Namespace) -> int:
    from exoped_rl.cluster.config import load_study

    study = load_study(args.file, args.out)
    if args.command == "run":
        from exoped_rl.cluster.run import run_study

        outcome = run_study(study, args.address, args.num_cpus)
        print(
            f"{study.name}: {len(outcome.trained)} trained, {len(outcome.skipped)} finished "
            f"before, {len(outcome.failed)} failed"
        )
        if outcome.failed:
            print(f"error: failed trials: {', '.join(outcome.failed)}", file=sys.stderr)
            return 1
        if args.no_report:
            return 0
    from exoped_rl.cluster.run import report_study

    report_study(study, fresh=getattr(args, "fresh", False))
    print((Path(study.out) / "report" / "results.md").read_text())
    return 0


def _tune(args: argparse.Namespace) -> int:
    from exoped_rl.cluster.config import load_sweep
    from exoped_rl.cluster.tune import run_sweep

    outcome = run_sweep(load_sweep(args.file, args.out), args.address, args.num_cpus)
    values = ", ".join(f"{k}={v}" for k, v in outcome.params.items())
    print(
        f"best of {outcome.trials} trials: {values}; best validation return "
        f"{outcome.best_validation_return:.2f} ({outcome.run_dir})"
    )
    print(outcome.config_path)
    return 0 if outcome.errors < outcome.trials else 1


if __name__ == "__main__":
    sys.exit(main())
