"""Evaluate run folders, model files and baselines on the same seeded episodes.

    python evaluate.py POLICY [POLICY ...] --env Exoped-v2 --episodes 10 --out results/eval
    python evaluate.py runs/Exoped-v2_ppo_s0_20250101-120000 experiment1 experiment2 constant \\
        --env Exoped-v2 --episodes 5 --out results/compare --video

A POLICY is a run folder of train.py (its best model; --which final for the final one), a
model file (.zip; VecNormalize statistics from <stem>_vecnormalize.pkl beside it), a shipped
policy pretrained:<env id> (e.g. pretrained:Exoped-v2) or a baseline: experiment1,
experiment2, constant[:step_length=..,clearance=..,step_time=..], gait_library,
speed_matched_library, scaling,
obstacle_aware[:over=gait_library|speed_matched_library|scaling|constant,...]. Episode i of
every policy starts
from reset(seed=SEED + i); the episodes run side by side in one batched vector env.

Prints the table (return, distance, speed, speed error, falls, trips, jerk, energy, the
hardware audit, length) and writes
results.json, summary.csv, episodes.csv, table.txt, report.md and plots/ (gait parameters,
x and y of the joints, per joint reference/measured angle, control signal and current, as
the paper's Figs. 14-21) into --out; --video adds videos/<policy>.mp4 of episode 0 (set
MUJOCO_GL=egl on a headless machine).

Clinical walk tests instead of episodes (exoped_rl/evaluate/walk_tests.py, docs/walk_tests.md):
--protocol 10mwt (10-metre walk test: speed over 2-12 m of a walk from standing) or 6mwt
(six-minute walk test: distance, per minute, peak winding, time above 100 C, falls), for
every patient of --heights x --bmis side by side in one vector env, at a constant speed
command (--speed-command; default the top of the id's range). Writes <protocol>.csv,
<protocol>.txt, <protocol>.md (with the clinical reference figures) and plots/ into --out
and prints the table and the wall-clock. --episodes, --max-episode-steps and --video do not
apply; --seed seeds patient i with SEED + i.

    python evaluate.py gait_library constant --env Exoped-v2 --protocol 6mwt --out results/6mwt

Env kwargs: --env-kwargs FILE (flat YAML mapping) and --set-env KEY=VALUE; without them the
runs' own training kwargs (which must agree), else the env's defaults.

Exit codes: 0 done, 1 bad input (missing or corrupt model, run of another env, bad kwargs),
2 bad command line.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_episode_arguments(parser: argparse.ArgumentParser, episodes: int, what: str) -> None:
    """``--episodes`` (default ``episodes``), ``--seed`` and ``--max-episode-steps``: the
    seeded episodes of evaluate.py and of the grid search (``exoped-gaits grid``)."""
    parser.add_argument("--episodes", type=int, default=episodes, help=what)
    parser.add_argument("--seed", type=int, default=0, help="seed of episode 0")
    parser.add_argument(
        "--max-episode-steps",
        type=int,
        default=None,
        metavar="N",
        help="shorter episodes than the registered 1000 ticks",
    )


def check_episode_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Exit through ``parser.error`` (code 2) unless the episode arguments are >= 1."""
    for name in ("episodes", "max_episode_steps"):
        value = getattr(args, name)
        if value is not None and value < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1, got {value}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="\n\n".join(__doc__.split("\n\n")[2:]),
    )
    parser.add_argument("policies", nargs="+", metavar="POLICY", help="run, model or baseline")
    parser.add_argument("--env", required=True, help="env id, e.g. Exoped-v2")
    add_episode_arguments(parser, 5, "episodes per policy")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument(
        "--which", choices=("best", "final"), default="best", help="model of a run folder"
    )
    parser.add_argument("--stochastic", action="store_true", help="sample the models' actions")
    parser.add_argument(
        "--env-kwargs",
        type=Path,
        default=None,
        metavar="FILE",
        help="YAML mapping of env constructor kwargs",
    )
    parser.add_argument(
        "--set-env",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="one env kwarg (repeatable; after --env-kwargs)",
    )
    parser.add_argument("--video", action="store_true", help="MP4 of episode 0 per policy")
    parser.add_argument(
        "--video-every",
        type=int,
        default=2,
        metavar="K",
        help="render every K-th tick (default 2: 25 frames/s)",
    )
    parser.add_argument("--no-plots", action="store_true", help="skip the figures")
    add_protocol_arguments(parser)
    args = parser.parse_args(argv)
    check_episode_arguments(parser, args)
    if args.video_every < 1:
        parser.error(f"--video-every must be >= 1, got {args.video_every}")
    if args.protocol != "episodes" and args.video:
        parser.error(f"--video does not apply to --protocol {args.protocol}")

    from exoped_rl.config.sources import load_yaml, parse_override
    from exoped_rl.config.validation import ConfigError

    try:
        kwargs = None
        if args.env_kwargs is not None:
            kwargs = load_yaml(args.env_kwargs) or {}
            if not isinstance(kwargs, dict):
                raise ConfigError(f"{args.env_kwargs} must hold a mapping of env kwargs")
        for item in args.set_env:
            key, value = parse_override(item)
            kwargs = {} if kwargs is None else kwargs
            kwargs[key] = value
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1

    from exoped_rl.agents.loading import EvaluationError
    from exoped_rl.evaluate.evaluation import evaluate

    if args.protocol != "episodes":
        return _protocol(args, kwargs)
    try:
        result = evaluate(
            args.policies,
            args.env,
            args.episodes,
            args.out,
            seed=args.seed,
            env_kwargs=kwargs,
            which=args.which,
            deterministic=not args.stochastic,
            max_episode_steps=args.max_episode_steps,
            video=args.video,
            video_every=args.video_every,
            plots=not args.no_plots,
        )
    except (ConfigError, EvaluationError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(result.table)
    print(f"results in {args.out}")
    return 0


def add_protocol_arguments(parser: argparse.ArgumentParser) -> None:
    """``--protocol`` and the walk tests' patients and settings."""
    from exoped_rl.evaluate import walk_tests as w

    parser.add_argument(
        "--protocol",
        choices=("episodes", *w.PROTOCOLS),
        default="episodes",
        help="seeded episodes (default) or a clinical walk test",
    )
    parser.add_argument(
        "--heights",
        type=float,
        nargs="+",
        default=list(w.DEFAULT_HEIGHTS),
        metavar="M",
        help="walk tests: patient heights (m), within the env's pilot_height_range",
    )
    parser.add_argument(
        "--bmis",
        type=float,
        nargs="+",
        default=list(w.DEFAULT_BMIS),
        metavar="KG_M2",
        help="walk tests: body mass indices (kg/m^2), each with every height",
    )
    parser.add_argument(
        "--speed-command",
        type=float,
        default=None,
        metavar="M_S",
        help="walk tests: the constant command (m/s; default the top of the id's range)",
    )
    parser.add_argument(
        "--duration",
        type=float,
        default=w.SIX_MINUTES,
        metavar="S",
        help=f"6mwt: test duration (s, default {w.SIX_MINUTES:g})",
    )
    parser.add_argument(
        "--time-cap",
        type=float,
        default=w.TEN_METRE_TIME_CAP,
        metavar="S",
        help=f"10mwt: give up at this time (s, default {w.TEN_METRE_TIME_CAP:g})",
    )
    parser.add_argument(
        "--marks",
        type=float,
        nargs=2,
        default=list(w.TEN_METRE_MARKS),
        metavar=("START", "END"),
        help="10mwt: the timed section (m from the start, default 2 12)",
    )


def _protocol(args: argparse.Namespace, kwargs: dict | None) -> int:
    """Run ``args.protocol`` for the policies; print the table and the wall-clock."""
    from exoped_rl.agents.loading import EvaluationError
    from exoped_rl.config.validation import ConfigError
    from exoped_rl.evaluate.walk_report import evaluate_protocol

    if args.protocol == "6mwt":
        settings = {"duration": args.duration}
    else:
        settings = {"time_cap": args.time_cap, "marks": tuple(args.marks)}
    try:
        result = evaluate_protocol(
            args.protocol,
            args.policies,
            args.env,
            args.out,
            heights=args.heights,
            bmis=args.bmis,
            env_kwargs=kwargs,
            which=args.which,
            plots=not args.no_plots,
            speed_command=args.speed_command,
            seed=args.seed,
            deterministic=not args.stochastic,
            **settings,
        )
    except (ConfigError, EvaluationError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(result.table)
    n = len(args.heights) * len(args.bmis)
    for label, seconds in result.wall_clock.items():
        print(f"wall-clock {label}: {seconds:.1f} s ({n} patients side by side)")
    print(f"results in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
