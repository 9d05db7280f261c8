"""The robot cell as a PettingZoo `ParallelEnv`: one agent per robot.

Agents `"scara"` and `"six_axis"` each choose one of 10 moves
(`Discrete(10)`) and see the same 29-number observation.  The rules, rewards
and arguments are `RobotCellEnv`'s; each agent's reward is its entry of
`reward_per_robot` (the team reward unless `shared_reward=False`).
`split_loading`, `finite_order` and `start` work as in `RobotCellEnv`.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from gymnasium import logger, spaces
from pettingzoo import ParallelEnv

from gmrl_lite.envs.cell_rules import N_ACTIONS, N_OBS, ROBOTS
from gmrl_lite.envs.robot_cell import RobotCellEnv


class RobotCellParallelEnv(ParallelEnv):
    """Two robots, one cell; see `gmrl_lite.envs.robot_cell.RobotCellEnv`."""

    metadata = {
        "name": "robot_cell_v0",
        "render_modes": ["ansi", "rgb_array"],
        "render_fps": 4,
        "is_parallelizable": True,
    }
    possible_agents = list(ROBOTS)

    def __init__(self, render_mode: str | None = None, **kwargs: Any):
        self.cell = RobotCellEnv(render_mode=render_mode, **kwargs)
        self.render_mode = render_mode
        self.agents: list[str] = []

    @functools.cache  # noqa: B019  (one space object per agent)
    def observation_space(self, agent: str) -> spaces.Box:
        return spaces.Box(0.0, 1.0, (N_OBS,), np.float32)

    @functools.cache  # noqa: B019
    def action_space(self, agent: str) -> spaces.Discrete:
        return spaces.Discrete(N_ACTIONS)

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
        options = dict(options or {})
        unknown = sorted(set(options) - {"occupancy", "delivered"})
        if unknown:  # PettingZoo's API test passes options of its own
            logger.warn(f"ignoring unknown reset options {unknown}")
            options = {k: v for k, v in options.items() if k not in unknown}
        obs, info = self.cell.reset(seed=seed, options=options)
        self.agents = list(self.possible_agents)
        return (
            {a: obs.copy() for a in self.agents},
            {a: dict(info) for a in self.agents},
        )

    def step(self, actions: dict[str, Any]):
        missing = [a for a in self.agents if a not in actions]
        extra = [a for a in actions if a not in self.agents]
        if missing or extra:
            raise ValueError(
                f"actions must name exactly the live agents {self.agents}; "
                f"missing {missing}, unknown {extra}"
            )
        joint = (actions[ROBOTS[0]], actions[ROBOTS[1]])
        obs, _, terminated, truncated, info = self.cell.step(joint)
        per_robot = info["reward_per_robot"]
        agents = self.agents
        result = (
            {a: obs.copy() for a in agents},
            {a: float(per_robot[k]) for k, a in enumerate(agents)},
            {a: terminated for a in agents},
            {a: truncated for a in agents},
            {a: dict(info) for a in agents},
        )
        if terminated or truncated:
            self.agents = []
        return result

    def render(self) -> str | np.ndarray | None:
        return self.cell.render()

    def state(self) -> np.ndarray:
        """The global state: the same 29 numbers each robot sees."""
        return self.cell.tables.obs[self.cell.state_index].copy()

    def close(self) -> None:
        self.cell.close()
