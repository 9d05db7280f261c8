"""The robot cell: `gmrl_lite/RobotCell-v0` (single and vector) and its PettingZoo twin.

`import gmrl_lite` registers the env, so

    env = gym.make("gmrl_lite/RobotCell-v0")
    envs = gym.make_vec("gmrl_lite/RobotCell-v0", num_envs=64,
                        vectorization_mode="vector_entry_point")

both work; `make_robot_cell_vec` is the short form of the second.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from gmrl_lite.envs.cell_rules import LOCKED_OCCUPANCIES, MOVES
from gmrl_lite.envs.robot_cell import RobotCellEnv
from gmrl_lite.envs.robot_cell_vector import RobotCellVectorEnv

ENV_ID = "gmrl_lite/RobotCell-v0"

if ENV_ID not in gym.registry:
    gym.register(
        id=ENV_ID,
        entry_point="gmrl_lite.envs.robot_cell:RobotCellEnv",
        vector_entry_point="gmrl_lite.envs.robot_cell_vector:RobotCellVectorEnv",
    )


def make_robot_cell_vec(
    num_envs: int, seed: int | None = None, **kwargs: Any
) -> RobotCellVectorEnv:
    """`num_envs` robot cells in one numpy vector env, reset with `seed`.

    `kwargs` are `RobotCellEnv`'s (rewards, target, max_episode_steps, ...).
    The env is returned already reset, so a trainer may step it at once.
    """
    envs = gym.make_vec(
        ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs
    )
    envs.reset(seed=seed)
    return envs


__all__ = [
    "ENV_ID",
    "LOCKED_OCCUPANCIES",
    "MOVES",
    "RobotCellEnv",
    "RobotCellVectorEnv",
    "make_robot_cell_vec",
]
