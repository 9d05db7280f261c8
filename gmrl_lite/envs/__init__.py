"""The robot cell: `gmrl_lite/RobotCell-v0` (single and vector, registered on
`import gmrl_lite`; `make_robot_cell_vec` is the short form of `gym.make_vec`)
and its PettingZoo twin; `check_env_id` checks any Gymnasium id.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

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
    """`num_envs` robot cells in one numpy vector env, already reset with
    `seed`; `kwargs` are `RobotCellEnv`'s."""
    envs = gym.make_vec(
        ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs
    )
    envs.reset(seed=seed)
    return envs


def check_env_id(env_id: str, examples: tuple[str, ...] = ()) -> None:
    """ValueError unless `env_id` is a registered Gymnasium id; ALE/ ids are
    registered first, through ale-py (an error says how to install it)."""
    try:
        import ale_py

        gym.register_envs(ale_py)
    except ImportError:
        if env_id.startswith("ALE/"):
            raise ValueError(
                f"env_id {env_id!r} needs ale-py: pip install ale-py "
                "(pinned in environment.txt)"
            ) from None
    if env_id not in gym.registry:
        such = f" such as one of {list(examples)}" if examples else ""
        raise ValueError(
            f"env_id must be a registered Gymnasium id{such}, got {env_id!r}"
        )


__all__ = [
    "ENV_ID",
    "RobotCellEnv",
    "RobotCellVectorEnv",
    "check_env_id",
    "make_robot_cell_vec",
]
