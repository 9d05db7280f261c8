"""The robot cell as a PettingZoo `ParallelEnv`: one agent per robot.

Agents `"scara"` and `"six_axis"` each choose one of 10 moves
(`Discrete(10)`) and see the same 29-number observation.  The rules, rewards
and arguments are `RobotCellEnv`'s; each agent's reward is its entry of
`reward_per_robot` (the team reward unless `shared_reward=False`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import logger, spaces
from pettingzoo import ParallelEnv

from gmrl_lite.envs.cell_rules import N_ACTIONS, RESET_OPTIONS, ROBOTS
from gmrl_lite.envs.robot_cell import RobotCellEnv


class RobotCellParallelEnv(ParallelEnv):
    """Two robots, one cell; see `gmrl_lite.envs.robot_cell.RobotCellEnv`."""

    metadata = {
        **RobotCellEnv.metadata,
        "name": "robot_cell_v0",
        "is_parallelizable": True,
    }
    possible_agents = list(ROBOTS)

    def __init__(self, render_mode: str | None = None, **kwargs: Any):
        self.cell = RobotCellEnv(render_mode=render_mode, **kwargs)
        self.render_mode = render_mode
        self.agents: list[str] = []
        self._action_space = spaces.Discrete(N_ACTIONS)

    def observation_space(self, agent: str) -> spaces.Box:
        return self.cell.observation_space

    def action_space(self, agent: str) -> spaces.Discrete:
        return self._action_space

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
        options = dict(options or {})
        if unknown := sorted(set(options) - set(RESET_OPTIONS)):
            logger.warn(f"ignoring unknown reset options {unknown}")  # PettingZoo's
            options = {k: v for k, v in options.items() if k in RESET_OPTIONS}
        obs, info = self.cell.reset(seed=seed, options=options)
        self.agents = list(self.possible_agents)
        return {a: obs.copy() for a in self.agents}, {a: dict(info) for a in ROBOTS}

    def step(self, actions: dict[str, Any]):
        missing = [a for a in self.agents if a not in actions]
        extra = [a for a in actions if a not in self.agents]
        if missing or extra:
            raise ValueError(
                f"actions must name exactly the live agents {self.agents}; "
                f"missing {missing}, unknown {extra}"
            )
        obs, _, term, trunc, info = self.cell.step([actions[a] for a in ROBOTS])
        rewards = zip(ROBOTS, info["reward_per_robot"], strict=True)
        result = (
            {a: obs.copy() for a in ROBOTS},
            {a: float(r) for a, r in rewards},
            {a: term for a in ROBOTS},
            {a: trunc for a in ROBOTS},
            {a: dict(info) for a in ROBOTS},
        )
        if term or trunc:
            self.agents = []
        return result

    def render(self) -> str | np.ndarray | None:
        return self.cell.render()

    def state(self) -> np.ndarray:
        """The global state: the same 29 numbers each robot sees."""
        return self.cell.tables.obs[self.cell.state_index].copy()
