"""``exoped-study``: learning studies, their sweeps, their held-out test and what they keep.

    exoped-study run STUDY.yaml [--address auto|ray://HOST:PORT] [--num-cpus N] [--out DIR]
    exoped-study report STUDY.yaml [--out DIR] [--fresh]
    exoped-study tune SWEEP.yaml [--address ...] [--num-cpus N] [--out DIR]
    exoped-study node --head|--address=HEAD:PORT [ray start's options]
    exoped-study keep STUDY.yaml --into DIR [--commit]
    exoped-study heldout --runs RUNS --out REPORT [--episodes N ...] | --restate --out REPORT
    exoped-study pretrained --runs RUNS [--study REPORT ...] [--env ID ...]
    exoped-study reward-terms POLICY [POLICY ...] --env ID [--episodes N ...]

``run`` trains the study's unfinished runs as Ray Tune trials (a local Ray instance of this
machine's cores without ``--address``; the pilots of ``docs/learning_protocol.md`` are study
files too, ``configs/studies/``), then writes its report; ``report STUDY.yaml`` writes the
report alone; ``tune`` runs a sweep and writes its best config; ``node`` is ``ray start`` (a
cluster's head or worker) once this machine's token for the cluster is found; ``keep``
copies the finished runs' small outputs into the repository (``exoped_rl.studies.keep``);
``heldout`` is the test of a folder of run folders against the baselines
(``exoped_rl.studies.heldout``); ``pretrained`` ships each task's selected run into
``policies/pretrained/``; ``reward-terms`` prints each reward term's mean episode sum per
policy. ``--out`` replaces the file's ``out`` (the study or sweep folder). Studies and
sweeps need the ``cluster`` extra (Ray Tune, Optuna); see ``docs/cluster.md``.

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
        description="Learning studies and sweeps on Ray Tune, their held-out test and runs.",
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
    p = sub.add_parser("report", help="the report of a study file")
    p.add_argument("file", type=Path, help="the study YAML")
    p.add_argument("--out", type=Path, help="the study folder (default: the file's out)")
    p.add_argument(
        "--fresh",
        action="store_true",
        help="walk every test episode again (default: a task whose runs, baselines and test "
        "seeds are unchanged takes its episodes from the last report)",
    )
    p = sub.add_parser("keep", help="copy a study's finished runs' small outputs into DIR")
    p.add_argument("file", type=Path, help="the study YAML")
    p.add_argument("--out", type=Path, help="the study folder (default: the file's out)")
    p.add_argument("--into", type=Path, required=True, help="DIR/<env id>/<label>_s<seed>/")
    p.add_argument("--commit", action="store_true", help="git-commit each kept run")
    _heldout_parser(sub)
    p = sub.add_parser("pretrained", help="ship each task's selected run: policies/pretrained/")
    p.add_argument("--runs", type=Path, required=True, help="folder of run folders")
    p.add_argument(
        "--study", type=Path, action="append", default=[], help="a heldout report folder"
    )
    p.add_argument("--env", action="append", help="only this task (repeatable)")
    p.add_argument("--out", type=Path, default=Path("policies/pretrained"), help="output folder")
    _reward_terms_parser(sub)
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

    from exoped_rl.studies.cluster.connection import ClusterAuthError, start_node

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


def _heldout_parser(sub: argparse._SubParsersAction) -> None:
    from exoped_rl.studies.heldout import N_TEST, TEST_SEED

    p = sub.add_parser(
        "heldout",
        help="the test of a folder of run folders against the baselines",
        description=(
            "The selected model of every run of RUNS and the baselines on the same test "
            "episodes, with rliable statistics (exoped_rl.studies.heldout); --restate "
            "recomputes the statistics of --out from the episodes its study.json recorded."
        ),
    )
    p.add_argument("--runs", type=Path, help="folder of run folders")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--episodes", type=int, default=N_TEST, help="test episodes")
    p.add_argument("--seed", type=int, default=TEST_SEED, help="seed of test episode 0")
    p.add_argument("--env", action="append", help="only this task (repeatable)")
    p.add_argument("--baseline", action="append", default=[], help="another baseline (repeatable)")
    p.add_argument(
        "--restate",
        action="store_true",
        help="recompute the statistics of --out from the episodes its study.json recorded",
    )


def _reward_terms_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reward-terms",
        help="each reward term's mean episode sum per policy",
        description="Mean over seeded episodes of each reward term's episode sum, per policy "
        "(exoped_rl.evaluate.reward_terms); zero is the zero action.",
    )
    p.add_argument("policies", nargs="+", metavar="POLICY")
    p.add_argument("--env", default="Exoped-v2")
    p.add_argument("--seed", type=int, default=5_000_000)
    p.add_argument("--episodes", type=int, default=32)
    p.add_argument("--noise", type=float, default=0.0, help="action noise std")
    p.add_argument("--hold", type=int, default=1, help="ticks between noise draws")
    p.add_argument("--noise-on", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument(
        "--kwarg", action="append", default=[], metavar="KEY=VALUE", help="env keyword (YAML)"
    )


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] == "node" and not {"-h", "--help"} & set(args[1:]):
        return _node(args[1:])  # ray start's options, not parsed here
    parser = _parser()
    parsed = parser.parse_args(args)
    if parsed.command == "heldout":
        return _heldout(parser, parsed)
    if parsed.command == "pretrained":
        from exoped_rl.studies.pretrained import package_pretrained

        package_pretrained(parsed.runs, parsed.study, parsed.env, parsed.out)
        return 0
    if parsed.command == "reward-terms":
        return _reward_terms(parser, parsed)

    from exoped_rl.config.validation import ConfigError
    from exoped_rl.studies.cluster.connection import ClusterAuthError

    try:
        if parsed.command == "tune":
            return _tune(parsed)
        if parsed.command == "keep":
            from exoped_rl.studies.cluster.config import load_study
            from exoped_rl.studies.keep import keep_study

            keep_study(load_study(parsed.file, parsed.out), parsed.into, parsed.commit)
            return 0
        return _study(parsed)
    except (ConfigError, ClusterAuthError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1


def _heldout(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    from exoped_rl.studies.heldout import report_runs, restate

    if args.restate:
        restate(args.out)
    elif args.runs is None:
        parser.error("heldout: --runs is required (or --restate)")
    else:
        report_runs(args.runs, args.out, args.episodes, args.seed, args.env, args.baseline)
    print((args.out / "results.md").read_text())
    return 0


def _reward_terms(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    import yaml

    env_kwargs = {}
    for item in args.kwarg:
        key, sep, value = item.partition("=")
        if not sep:
            parser.error(f"--kwarg must be KEY=VALUE, got {item!r}")
        env_kwargs[key] = yaml.safe_load(value)
    if args.noise < 0 or args.hold < 1 or not set(args.noise_on) <= {0, 1, 2}:
        parser.error("--noise must be >= 0, --hold >= 1, --noise-on indices in {0, 1, 2}")
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")

    from exoped_rl.evaluate.reward_terms import Noise, reward_terms

    seeds = list(range(args.seed, args.seed + args.episodes))
    noise = Noise(args.noise, args.hold, tuple(args.noise_on))
    for spec in args.policies:
        terms = reward_terms(args.env, spec, seeds, noise, env_kwargs)
        print(spec, " ".join(f"{k.removeprefix('reward_')} {v:.1f}" for k, v in terms.items()))
    return 0


def _study(args: argparse.Namespace) -> int:
    from exoped_rl.studies.cluster.config import load_study

    study = load_study(args.file, args.out)
    if args.command == "run":
        from exoped_rl.studies.cluster.run import run_study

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
    from exoped_rl.studies.cluster.run import report_study

    report_study(study, fresh=getattr(args, "fresh", False))
    print((Path(study.out) / "report" / "results.md").read_text())
    return 0


def _tune(args: argparse.Namespace) -> int:
    from exoped_rl.studies.cluster.config import load_sweep
    from exoped_rl.studies.cluster.tune import run_sweep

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
