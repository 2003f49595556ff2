"""Train a learner (PPO, SAC, TD3, TQC, CrossQ, ARS or CMA-ES) on an Exoped env from a YAML
config, or resume a run.

    python train.py --config configs/ppo_exoped.yaml [--set KEY=VALUE ...] [--out runs]
    python train.py --resume runs/Exoped-v2_ppo_s0_20250101-120000 [--set total_timesteps=N]

``--set`` overrides one dotted config key (``--set hyperparams.learning_rate=1e-4``,
``--set env.kwargs.fall_penalty=20``); values are parsed as YAML, never evaluated.
``hyperparams.*`` are keyword arguments of the SB3 algorithm's constructor (SB3's defaults
for the rest; see ``exoped_rl.config.hyperparams``). The run folder (printed last) holds
the resolved config, the command, package versions, checkpoints, TensorBoard logs and the
final and best models; see ``exoped_rl.train.training``.

Exit codes: 0 done, 1 bad input (the message names the key or file), 2 bad command line,
130 interrupted (Ctrl-C or SIGTERM; a checkpoint was saved, resume with --resume).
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
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--config", type=Path, help="YAML training config (configs/*.yaml)")
    source.add_argument("--resume", type=Path, metavar="RUN_DIR", help="run folder to continue")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one config key (repeatable)",
    )
    parser.add_argument("--out", type=Path, default=Path("runs"), help="parent of run folders")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if args.resume is not None and args.out != Path("runs"):
        parser.error("--out applies to new runs, not to --resume")
    overrides = list(args.overrides) + (["train.progress_bar=false"] if args.no_progress else [])
    command = [sys.executable, *sys.argv] if argv is None else ["train.py", *argv]

    from exoped_rl.config import load_config
    from exoped_rl.config.validation import ConfigError

    try:
        config = None if args.config is None else load_config(args.config, overrides)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1

    from exoped_rl.train.training import (
        TrainingError,
        TrainingInterrupted,
        interrupt_on_sigterm,
        resume,
        train,
    )

    interrupt_on_sigterm()
    try:
        if config is not None:
            result = train(config, args.out, command=command)
        else:
            result = resume(args.resume, overrides, command=command)
    except (ConfigError, TrainingError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except TrainingInterrupted as e:
        print(f"stopped: {e}", file=sys.stderr)
        return 130 if e.reason == "interrupted" else 1
    best = "n/a" if result.best_mean_reward is None else f"{result.best_mean_reward:.2f}"
    print(f"trained to step {result.num_timesteps}; best evaluation return {best}")
    print(result.run_dir)
    return 0


if __name__ == "__main__":
    sys.exit(main())
