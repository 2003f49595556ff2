"""SB3 callbacks of a training run: checkpoints, the best model's statistics, evaluation
with the same episodes every time and the learning curve (``eval/curve.csv``)."""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from exoped_rl.train.run_folder import (
    VECNORMALIZE_SUFFIX,
    RunPaths,
    list_checkpoints,
    vecnormalize_path,
    write_json,
)

CURVE_HEADER = "step,wall_clock_s,mean_return,std_return"


class Checkpoints(BaseCallback):
    """Every ``freq`` env steps: model (+ VecNormalize, + replay buffer) into ``step_<N>/``.

    Written into ``step_<N>.tmp`` and renamed, so only complete checkpoints exist. Keeps the
    newest ``keep`` checkpoints, and the replay buffer only in the newest.
    """

    def __init__(self, folder: Path, freq: int, keep: int) -> None:
        super().__init__()
        self.folder, self.freq, self.keep = folder, freq, keep
        self.last_saved = -1

    def _on_training_start(self) -> None:
        self._interval = self.num_timesteps // self.freq

    def _on_step(self) -> bool:
        if self.num_timesteps // self.freq > self._interval:
            self._interval = self.num_timesteps // self.freq
            self.save()
        return True

    def save(self) -> Path:
        """Write a checkpoint of the current step now; return its folder."""
        step = int(self.model.num_timesteps)
        final = self.folder / f"step_{step:012d}"
        if step == self.last_saved and final.is_dir():
            return final
        tmp = final.with_name(final.name + ".tmp")
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
        self.model.save(tmp / "model.zip")
        venv = self.model.get_vec_normalize_env()
        if venv is not None:
            venv.save(str(tmp / f"model{VECNORMALIZE_SUFFIX}"))
        if isinstance(self.model, OffPolicyAlgorithm):
            self.model.save_replay_buffer(tmp / "replay_buffer.pkl")
        shutil.rmtree(final, ignore_errors=True)
        os.replace(tmp, final)
        self.last_saved = step
        self._prune()
        return final

    def _prune(self) -> None:
        found = list_checkpoints(self.folder)
        for _, path in found[: -self.keep]:
            shutil.rmtree(path, ignore_errors=True)
        for _, path in found[-self.keep : -1]:
            (path / "replay_buffer.pkl").unlink(missing_ok=True)


class SaveBestStatistics(BaseCallback):
    """On a new best evaluation: save the VecNormalize statistics and ``best.json``."""

    def __init__(self, paths: RunPaths) -> None:
        super().__init__()
        self.paths = paths

    def _on_step(self) -> bool:
        venv = self.model.get_vec_normalize_env()
        if venv is not None:
            venv.save(str(vecnormalize_path(self.paths.best_model)))
        record = {"mean_reward": float(self.parent.best_mean_reward), "step": self.num_timesteps}
        write_json(self.paths.best, record)
        return True


class WallClockLimit(BaseCallback):
    """Stops training once ``seconds`` of wall-clock have passed since it started."""

    def __init__(self, seconds: float) -> None:
        super().__init__()
        self.seconds = float(seconds)
        self._started = time.monotonic()

    def _on_training_start(self) -> None:
        self._started = time.monotonic()

    def _on_step(self) -> bool:
        return time.monotonic() - self._started < self.seconds


class SeededEvalCallback(EvalCallback):
    """``EvalCallback`` that reseeds the eval env before each evaluation (the same episodes
    every time, so evaluations compare policies, not luck), evaluates once more at the end
    of training, and can continue the history of a resumed run."""

    def __init__(self, *args: Any, eval_seed: int, at_start: bool = False, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.eval_seed = eval_seed
        self.at_start = at_start
        self.last_eval_step = -1
        self._started = time.monotonic()
        self._wall_offset = 0.0  # s of training before a resume

    def _init_callback(self) -> None:
        super()._init_callback()
        self._started = time.monotonic()

    def restore(self, paths: RunPaths, up_to: int) -> None:
        """Continue from a resumed run's best reward and its evaluations up to ``up_to``."""
        if paths.best.is_file():
            self.best_mean_reward = float(json.loads(paths.best.read_text())["mean_reward"])
        history = paths.eval / "evaluations.npz"
        if history.is_file():
            with np.load(history) as data:
                keep = data["timesteps"] <= up_to
                self.evaluations_timesteps = data["timesteps"][keep].tolist()
                self.evaluations_results = data["results"][keep].tolist()
                self.evaluations_length = data["ep_lengths"][keep].tolist()
        curve = paths.eval / "curve.csv"
        if curve.is_file():  # keep the rows up to the checkpoint; wall time continues
            lines = curve.read_text().splitlines()
            kept = [lines[0]] + [ln for ln in lines[1:] if int(ln.split(",")[0]) <= up_to]
            curve.write_text("\n".join(kept) + "\n")
            if len(kept) > 1:
                self._wall_offset = float(kept[-1].split(",")[1])

    def _on_training_start(self) -> None:
        super()._on_training_start()
        if self.at_start and self.num_timesteps == 0:  # not on a resume
            self._evaluate()

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            return self._evaluate()
        return True

    def _evaluate(self) -> bool:
        self.eval_env.seed(self.eval_seed)
        every = self.eval_freq
        self.eval_freq = 1  # EvalCallback._on_step evaluates when n_calls % eval_freq == 0
        wall = self._wall_offset + time.monotonic() - self._started  # before the evaluation
        done_before = len(self.evaluations_results)
        try:
            return super()._on_step()
        finally:
            self.eval_freq = every
            self.last_eval_step = self.num_timesteps
            # a row only for an evaluation that completed (not one a Ctrl-C cut short)
            if self.log_path is not None and len(self.evaluations_results) > done_before:
                self._append_curve_row(wall)

    def _append_curve_row(self, wall: float) -> None:
        """One row of ``curve.csv`` for the evaluation just completed."""
        returns = np.asarray(self.evaluations_results[-1], dtype=np.float64)
        curve = Path(self.log_path).parent / "curve.csv"
        new = not curve.is_file()
        with curve.open("a") as f:
            if new:
                f.write(CURVE_HEADER + "\n")
            f.write(f"{self.num_timesteps},{wall:.2f},{returns.mean():.6g},{returns.std():.6g}\n")

    def _on_training_end(self) -> None:
        if self.last_eval_step != self.num_timesteps:
            self._evaluate()
