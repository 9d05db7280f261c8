"""Gradient monitoring inside Stable-Baselines3's PPO.

GM is an optimizer, so it plugs into any trainer that lets you choose one.
SB3 builds its optimizer as ``optimizer_class(params, lr=..., **optimizer_kwargs)``
from ``policy_kwargs``; the only other thing GM needs is to be told when a
training iteration (a rollout) ends and what its mean reward was, which is
what :class:`GMCallback` does::

    from stable_baselines3 import PPO
    from gmrl_lite.sb3 import GMCallback, gm_ppo_kwargs

    model = PPO("MlpPolicy", "CartPole-v1", **gm_ppo_kwargs("am-wgm"))
    model.learn(100_000, callback=GMCallback())

:func:`gm_ppo_kwargs` also turns SB3's global gradient clipping off
(``max_grad_norm=inf``, a no-op of ``clip_grad_norm_``) for the GM methods,
as the paper does; for ``"wogm"`` it keeps SB3's clipping and GMAdam is
exactly Adam.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gmrl_lite.optim import GMAdam

try:
    from stable_baselines3.common.callbacks import BaseCallback
except ImportError as e:  # pragma: no cover - SB3 is pinned in environment.txt
    raise ImportError(
        "gmrl_lite.sb3 needs stable-baselines3: pip install stable-baselines3 "
        "(pinned in environment.txt)"
    ) from e


def gm_policy_kwargs(method: str = "m-wgm", **gm: Any) -> dict[str, Any]:
    """``policy_kwargs`` entries that make SB3 build a :class:`GMAdam`.

    `gm` are GMAdam's arguments (lam, zeta, alpha, eta_start, eta_repeat,
    mask_init, rule, ...); Adam's eps defaults to 1e-5, SB3's own choice.
    """
    kwargs = {"method": method, "eps": 1e-5, **gm}
    return {"optimizer_class": GMAdam, "optimizer_kwargs": kwargs}


def gm_ppo_kwargs(
    method: str = "m-wgm",
    policy_kwargs: dict[str, Any] | None = None,
    max_grad_norm: float = 0.5,
    **gm: Any,
) -> dict[str, Any]:
    """Keyword arguments for ``stable_baselines3.PPO``: GMAdam as the optimizer
    and, for GM methods, global gradient clipping off."""
    return {
        "policy_kwargs": {**(policy_kwargs or {}), **gm_policy_kwargs(method, **gm)},
        "max_grad_norm": max_grad_norm if method == "wogm" else float("inf"),
    }


class GMCallback(BaseCallback):
    """Tells the policy's GMAdam that a rollout iteration ended, with its mean
    raw reward per step (before VecNormalize's scaling, if any).

    The call is made when the *next* rollout starts (and at the end of
    training), i.e. after SB3's update of that rollout, which is where the
    gmrl_lite trainer makes it too.  `history` keeps (η, λ, mean reward).
    """

    def __init__(self, verbose: int = 0) -> None:
        super().__init__(verbose)
        self._reward = 0.0
        self._steps = 0
        self.history: list[tuple[int, float, float]] = []

    @property
    def gm(self) -> GMAdam:
        opt = self.model.policy.optimizer
        if not isinstance(opt, GMAdam):
            raise TypeError(
                "GMCallback needs a policy built with GMAdam: pass "
                "policy_kwargs=gm_policy_kwargs(...) (or **gm_ppo_kwargs(...)) to PPO"
            )
        return opt

    def _on_training_start(self) -> None:
        self.gm  # noqa: B018 - fail at once on a policy without GMAdam

    def _flush(self) -> None:
        if self._steps == 0:
            return
        mean = self._reward / self._steps
        opt = self.gm
        opt.end_iteration(mean_reward=mean, steps=self._steps)
        state = opt.run_state()
        self.history.append((state["eta"], state["lam"], mean))
        self._reward, self._steps = 0.0, 0

    def _on_rollout_start(self) -> None:
        self._flush()

    def _on_step(self) -> bool:
        venv = self.model.get_vec_normalize_env()
        rewards = (
            venv.get_original_reward() if venv is not None else self.locals["rewards"]
        )
        self._reward += float(np.sum(rewards))
        self._steps += int(np.size(rewards))
        return True

    def _on_training_end(self) -> None:
        self._flush()
