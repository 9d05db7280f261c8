"""Many robot cells stepped in one numpy call (Gymnasium 1.x vector env)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from gmrl_lite.envs import render
from gmrl_lite.envs.cell_rules import (
    N_ACTIONS,
    check_int,
    check_options,
    make_state,
    random_starts,
)
from gmrl_lite.envs.robot_cell import RobotCellEnv


class RobotCellVectorEnv(VectorEnv):
    """`num_envs` independent robot cells; see `RobotCellEnv` for the rules.

    Each step is a handful of gathers from the tables of `cell_rules`, so the
    cells follow the single env's rules exactly.  Actions: int array
    `(num_envs, 2)`, `[a_scara, a_six_axis]` per cell; observations float32
    `(num_envs, 29)`; rewards the team reward, float32 `(num_envs,)`.
    `infos`, every step for all cells: `reward_per_robot` (N, 2) float32,
    `delivered` (N, 2) int16, `delivered_by_robot` (N, 2) int64, `locked`
    (N,) bool, `steps` (N,) int32.  Autoreset is *next-step*: the step that
    returns `terminated` or `truncated` still carries the episode's figures;
    on the next step that cell restarts, ignores its action and returns
    reward 0.  With `start="random"` each start draws delivered counts from
    `np_random`, or, after `reset(seed=[s0, s1, ...])`, from one generator
    per equal group of consecutive cells (a run's cells of a batch draw as
    they would alone).  Keyword arguments are those of `RobotCellEnv`.
    """

    metadata = {**RobotCellEnv.metadata, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self, num_envs: int = 1, render_mode: str | None = None, **kwargs: Any
    ):
        self.num_envs = check_int("num_envs", num_envs, 1)
        cell = RobotCellEnv(render_mode, **kwargs)  # checks the arguments
        self.tables, self.start, self.render_mode = cell.tables, cell.start, render_mode
        self.max_episode_steps = cell.max_episode_steps
        self.truncated_reward = np.float32(cell.tables.rewards.truncated_reward)
        self.single_action_space = cell.action_space
        self.action_space = batch_space(cell.action_space, num_envs)
        self.single_observation_space = cell.observation_space
        self.observation_space = batch_space(cell.observation_space, num_envs)
        self._state = None
        self._streams: list[Iterator[int]] | None = None  # one per group of cells

    def _infos(self, rpr: np.ndarray) -> dict[str, Any]:
        return {
            "reward_per_robot": rpr,
            "delivered": self.tables.delivered[self._state],
            "delivered_by_robot": self._by_robot.copy(),
            "locked": self.tables.locked[self._state],
            "steps": self._steps.copy(),
        }

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every cell; `options` as for `RobotCellEnv.reset`, for all cells.
        `seed`: an int (one generator for all cells) or a list of ints, one
        generator per equal group of consecutive cells."""
        if isinstance(seed, list | tuple):
            if not seed or self.num_envs % len(seed):
                raise ValueError(
                    f"a list of seeds must split the {self.num_envs} cells into equal "
                    f"groups; got {len(seed)} seeds"
                )
            super().reset()
            self._streams = [self._starts(np.random.default_rng(s)) for s in seed]
        else:
            super().reset(seed=seed)
            if seed is not None:
                self._streams = None
        options, n = check_options(options), self.num_envs
        start = make_state(
            self.tables, options.get("occupancy"), options.get("delivered")
        )
        self._state = np.full(n, start, np.int64)
        if self.start == "random" and not options:
            self._state[:] = self._random_starts(np.arange(n))
        self._steps = np.zeros(n, np.int32)
        self._by_robot = np.zeros((n, 2), np.int64)
        self._prev_done = np.zeros(n, bool)
        rpr = np.zeros((n, 2), np.float32)
        return self.tables.obs[self._state], self._infos(rpr)

    def _starts(self, rng: np.random.Generator) -> Iterator[int]:
        """Random starting states from `rng`, drawn 1024 at a time."""
        while True:
            yield from random_starts(self.tables, rng, 1024)

    def _random_starts(self, cells: np.ndarray) -> np.ndarray:
        """Random starting states of `cells` (indices).  With one stream per
        group, each group draws from its own, so a group's starts depend only
        on its own cells."""
        if self._streams is None:
            return random_starts(self.tables, self.np_random, len(cells))
        size = self.num_envs // len(self._streams)
        return np.array([next(self._streams[g]) for g in cells // size], np.int64)

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(actions)
        ok = a.shape == (self.num_envs, 2) and a.dtype.kind in "iu"
        if not ok or (a.size and (a.min() < 0 or a.max() >= N_ACTIONS)):
            raise ValueError(
                f"actions must be an integer array of shape ({self.num_envs}, 2), values "
                f"in [0, {N_ACTIONS}); got {a.dtype} {a.shape}: {a.tolist()!r:.60}"
            )
        t = self.tables
        i = self._state * 100 + a[:, 0] * 10 + a[:, 1]
        state, reward, rpr = t.next_state[i], t.reward[i], t.reward_per_robot[i]
        self._by_robot += t.delivered_by_robot[i]
        self._steps += 1
        terminated = t.done[state]
        truncated = (self._steps >= self.max_episode_steps) & ~terminated
        if truncated.any():
            reward[truncated] += self.truncated_reward
            rpr[truncated] += self.truncated_reward
        done = self._prev_done
        if done.any():  # next-step autoreset: these cells ignore their action
            if self.start == "random":
                state[done] = self._random_starts(np.flatnonzero(done))
            else:
                state[done] = 0  # the empty cell
            for arr in (reward, rpr, terminated, truncated, self._by_robot):
                arr[done] = 0
            self._steps[done] = 0
        self._state = state
        self._prev_done = terminated | truncated
        return t.obs[state], reward, terminated, truncated, self._infos(rpr)

    def render(self) -> tuple[Any, ...] | None:
        """One frame per cell (`render_mode` "ansi" or "rgb_array")."""
        if self.render_mode is None:
            return None
        return tuple(
            render.frame(self.render_mode, self.tables, s, n)
            for s, n in zip(self._state, self._steps, strict=True)
        )
