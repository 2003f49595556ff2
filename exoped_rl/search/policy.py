"""The searched policy: a linear residual with bias over chosen observation columns, with the
observation statistics it normalises by."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy

_VAR_FLOOR = 1e-8


def residual_actions(x: np.ndarray, weights: np.ndarray, bias: np.ndarray) -> np.ndarray:
    """``clip(W x + b, -1, 1)`` row by row: ``x`` (n, d) normalised observations, ``weights``
    (n, 3, d) or (3, d), ``bias`` (n, 3) or (3,).

    Elementwise products summed along the observation axis (no matrix product), so a row's
    action is the same bits whatever the other rows are.
    """
    return np.clip((weights * x[:, None, :]).sum(axis=-1) + bias, -1.0, 1.0)


class LinearResidualPolicy(BasePolicy):
    """``clip(W x + b, -1, 1)`` of the normalised observation columns ``columns`` (all if
    None), clipped to ``+- obs_clip``; zero ``W`` and ``b`` (the start) is the zero residual.

    ``predict`` runs in numpy, the same function the learners run their candidates with; the
    parameters and statistics are torch tensors only so that SB3 saves and loads them.
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        lr_schedule: Any = None,
        obs_clip: float = 5.0,
        columns: list[int] | None = None,
        **_: Any,
    ) -> None:
        super().__init__(observation_space, action_space)
        n_obs = int(np.prod(observation_space.shape))
        self.columns = None if columns is None else [int(c) for c in columns]
        if self.columns is not None and not all(0 <= c < n_obs for c in self.columns):
            raise ValueError(f"columns must lie in [0, {n_obs}), got {self.columns}")
        d = n_obs if self.columns is None else len(self.columns)
        m = int(np.prod(action_space.shape))
        self.obs_clip = float(obs_clip)
        self.weights = torch.nn.Parameter(torch.zeros(m, d, dtype=torch.float64), False)
        self.bias = torch.nn.Parameter(torch.zeros(m, dtype=torch.float64), False)
        self.register_buffer("obs_mean", torch.zeros(d, dtype=torch.float64))
        self.register_buffer("obs_var", torch.ones(d, dtype=torch.float64))
        self.register_buffer("obs_count", torch.zeros((), dtype=torch.float64))

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return super()._get_constructor_parameters() | {
            "obs_clip": self.obs_clip,
            "columns": self.columns,
        }

    # the flat parameters the search moves: W row by row, then b
    @property
    def n_params(self) -> int:
        return self.weights.numel() + self.bias.numel()

    def flat(self) -> np.ndarray:
        return np.concatenate([self.weights.detach().numpy().ravel(), self.bias.detach().numpy()])

    def set_flat(self, theta: np.ndarray) -> None:
        w = self.weights.numel()
        theta = np.asarray(theta, dtype=np.float64)
        with torch.no_grad():
            self.weights.copy_(torch.from_numpy(theta[:w].reshape(self.weights.shape).copy()))
            self.bias.copy_(torch.from_numpy(theta[w:].copy()))

    def split(self, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flat parameters (n, n_params) as weights (n, 3, d) and biases (n, 3)."""
        w = self.weights.numel()
        return thetas[:, :w].reshape(-1, *self.weights.shape), thetas[:, w:]

    def features(self, obs: np.ndarray) -> np.ndarray:
        """The columns the policy reads of observations (n, n_obs), as float64 (n, d)."""
        obs = np.asarray(obs, dtype=np.float64)
        return obs if self.columns is None else obs[:, self.columns]

    def normalise(self, obs: np.ndarray) -> np.ndarray:
        """Observations (n, n_obs) as the policy's normalised, clipped inputs (n, d)."""
        return self.normalise_features(self.features(obs))

    def normalise_features(self, x: np.ndarray) -> np.ndarray:
        """Feature rows (n, d) normalised by the statistics and clipped."""
        mean = self.obs_mean.numpy()
        scale = np.sqrt(np.maximum(self.obs_var.numpy(), _VAR_FLOOR))
        return np.clip((x - mean) / scale, -self.obs_clip, self.obs_clip)

    def update_statistics(self, total: np.ndarray, squares: np.ndarray, count: float) -> None:
        """Merge the sums of ``count`` feature rows (Chan et al.'s parallel variance)."""
        if count <= 0:
            return
        n0, mean0, var0 = float(self.obs_count), self.obs_mean.numpy(), self.obs_var.numpy()
        mean1 = total / count
        var1 = np.maximum(squares / count - mean1 * mean1, 0.0)
        n = n0 + count
        delta = mean1 - mean0
        mean = mean0 + delta * (count / n)
        var = (var0 * n0 + var1 * count + delta * delta * (n0 * count / n)) / n
        with torch.no_grad():
            self.obs_mean.copy_(torch.from_numpy(mean))
            self.obs_var.copy_(torch.from_numpy(var if n0 > 0 else var1))
            self.obs_count.fill_(n)

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        rows = obs.reshape(-1, obs.shape[-1])
        w, b = self.weights.detach().numpy(), self.bias.detach().numpy()
        action = residual_actions(self.normalise(rows), w, b).astype(np.float32)
        return (action[0] if single else action), state

    def _predict(self, observation: torch.Tensor, deterministic: bool = True) -> torch.Tensor:
        action, _ = self.predict(observation.detach().cpu().numpy())
        return torch.as_tensor(action)

    def forward(self, obs: torch.Tensor, deterministic: bool = True) -> torch.Tensor:
        return self._predict(obs, deterministic)
