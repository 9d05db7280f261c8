"""The two-robot manufacturing cell of the GMRL paper, as a Gymnasium env
(its rules and tables: `gmrl_lite.envs.cell_rules`)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from gmrl_lite.envs import render
from gmrl_lite.envs.cell_rules import (
    N_ACTIONS,
    N_OBS,
    WP1,
    WP2,
    check_choice,
    check_int,
    check_joint_action,
    check_options,
    decode_occupancy,
    make_state,
    random_starts,
    tables_from_kwargs,
)


class RobotCellEnv(gym.Env[np.ndarray, np.ndarray]):
    r"""The cooperative two-robot manufacturing cell of the GMRL paper.

    ## Description

    A SCARA (robot 0) and a 6-axis arm (robot 1) move two kinds of work piece
    through three shared stations: WP1 IN1 -> S1 -> S2 -> S3 -> OUT, WP2
    IN2 -> S2 -> S3 -> S1 -> OUT, until 20 of each are delivered, in as few
    steps as possible and without locking the cell.  The paper's simulator
    was never published; this is the project's reading of it (SPEC §3).

    ## Action Space

    `MultiDiscrete([10, 10])`, `[a_scara, a_six_axis]`: the ten moves of
    `cell_rules.MOVES` (0 wait, 1-4 WP1's route, 5-8 WP2's, 9 home).  Both
    robots reach every move (`split_loading=True`: the SCARA loads only from
    IN1, the 6-axis only from IN2).  A move whose source lacks the piece,
    whose destination is taken or which the robot cannot reach is refused.
    Moves take one step and are checked against the occupancy at the step's
    start; if both touch a common station, the SCARA is served.

    ## Observation Space

    `Box(0, 1, (29,), float32)`, the same for both robots: 0-26 a one-hot of
    the occupancy code `c1 + 3 c2 + 9 c3` (S1..S3: 0 empty, 1 WP1, 2 WP2),
    27 and 28 the WP1 and WP2 completion fractions (delivered / target).

    ## Rewards

    | Event (paper's table)                             | Default | Argument           |
    |---------------------------------------------------|---------|--------------------|
    | each step (the table's -1 would make locking pay) | -0.1    | `step_reward`      |
    | reaching a locked state (episode terminates)      | -100    | `locked_reward`    |
    | not done after 1000 steps (episode truncated)     | -100    | `truncated_reward` |
    | one type reaches its target, the other below 75 % | -30     | `unequal_reward`   |
    | each work piece delivered towards its target      | +50     | `output_reward`    |
    | both targets reached (episode terminates)         | +500    | `target_reward`    |

    A piece beyond its type's target is surplus and earns nothing
    (`finite_order=True`: the buffers hold exactly the order, no surplus).
    Rewards are shared; with `shared_reward=False` each robot gets the step
    penalty, +50 for its own pieces and the shared events.

    ## Starting State

    `start="empty"` (default): empty stations, nothing delivered, no
    randomness.  `start="random"`: delivered counts drawn from
    `self.np_random`, each in [0, target], not both complete (exploring
    starts).  `reset(options={"occupancy": (c1, c2, c3), "delivered": (d1,
    d2)})` starts elsewhere (not in a finished cell).

    ## Episode End

    Termination in a locked state, (S1, S2, S3) = (WP1, WP1, WP2) or (WP1,
    WP2, WP2) (with `finite_order=True` also a blocked last piece), or when
    both targets are reached; truncation after `max_episode_steps` (1000).
    There are no dead ends; the optimal task time is 83 steps
    (`envs.optimal`).  `info`: `reward_per_robot`, `delivered`,
    `delivered_by_robot`, `loaded`, `surplus` (each (2,)), `locked`, `steps`.

    ## Arguments

    `target` (20), `max_episode_steps` (1000), `shared_reward` (True), the
    `*_reward`s above, `unequal_fraction` (0.75), `finite_order` (False),
    `split_loading` (False), `start` ("empty") and `render_mode` (None,
    "ansi" or "rgb_array").

    ```python
    >>> import gymnasium as gym
    >>> import gmrl_lite
    >>> env = gym.make("gmrl_lite/RobotCell-v0")
    >>> obs, info = env.reset(seed=0)
    >>> obs, reward, terminated, truncated, info = env.step([1, 5])  # load both
    >>> env.unwrapped.occupancy, round(float(reward), 2)
    ((1, 2, 0), -0.1)

    ```

    ## Vectorized environment

    `gym.make_vec(..., vectorization_mode="vector_entry_point")`:
    `RobotCellVectorEnv`, numpy, next-step autoreset.

    ## Version History
    * v0: Initial version (routes without dead ends since 2026-12-12).
    """

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 4}

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        max_episode_steps: int = 1000,
        start: str = "empty",
        **rules: Any,
    ):
        check_choice("render_mode", render_mode, (None, *self.metadata["render_modes"]))
        self.start = check_choice("start", start, ("empty", "random"))
        self.max_episode_steps = check_int("max_episode_steps", max_episode_steps, 1)
        self.tables = tables_from_kwargs(**rules)
        self.render_mode = render_mode
        self.action_space = spaces.MultiDiscrete([N_ACTIONS, N_ACTIONS])
        self.observation_space = spaces.Box(0.0, 1.0, (N_OBS,), np.float32)
        self.state_index: int | None = None  # the cell's row in `tables`

    @property
    def occupancy(self) -> tuple[int, int, int]:
        """(S1, S2, S3): 0 empty, 1 WP1, 2 WP2."""
        return decode_occupancy(int(self.tables.occupancy[self.state_index]))

    @property
    def delivered(self) -> tuple[int, int]:
        """Pieces of WP1 and WP2 delivered towards the target."""
        d = self.tables.delivered[self.state_index]
        return int(d[0]), int(d[1])

    def _info(self, reward_per_robot: np.ndarray) -> dict[str, Any]:
        # fresh arrays every call: users keep infos, and the tables are shared
        return {
            "reward_per_robot": reward_per_robot,
            "delivered": self.tables.delivered[self.state_index].copy(),
            "delivered_by_robot": self._by_robot.copy(),
            "loaded": self._loaded.copy(),
            "surplus": self._surplus.copy(),
            "locked": self.tables.locked.item(self.state_index),
            "steps": self._steps,
        }

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        options, t = check_options(options), self.tables
        occupancy, delivered = options.get("occupancy"), options.get("delivered")
        if delivered is None and self.start == "random":
            delivered = t.delivered[random_starts(t, self.np_random, 1)[0]]
        self.state_index = make_state(t, occupancy, delivered)
        self._steps, self._done = 0, False
        occ = self.occupancy  # pieces in the cell or already delivered were loaded
        in_cell = np.array([occ.count(WP1), occ.count(WP2)])
        self._loaded = in_cell + t.delivered[self.state_index]
        self._by_robot, self._surplus = np.zeros((2, 2), np.int64)
        return t.obs[self.state_index].copy(), self._info(np.zeros(2, np.float32))

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.state_index is None or self._done:
            raise gym.error.ResetNeeded(
                "call reset() before step() (and after an episode ends)"
            )
        a0, a1 = check_joint_action(action)
        t = self.tables
        i = 100 * self.state_index + 10 * a0 + a1
        self.state_index = state = t.next_state.item(i)
        self._steps += 1
        reward, reward_per_robot = t.reward.item(i), t.reward_per_robot[i].copy()
        if t.events.item(i):
            self._by_robot += t.delivered_by_robot[i]
            self._loaded += t.loaded[i]
            self._surplus += t.surplus[i]
        terminated = t.done.item(state)
        truncated = not terminated and self._steps >= self.max_episode_steps
        if truncated:
            reward += t.rewards.truncated_reward
            reward_per_robot += np.float32(t.rewards.truncated_reward)
        self._done = terminated or truncated
        obs = t.obs[state].copy()
        return obs, reward, terminated, truncated, self._info(reward_per_robot)

    def render(self) -> str | np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; "
                "pass render_mode='ansi' or 'rgb_array'"
            )
            return None
        return render.frame(
            self.render_mode, self.tables, self.state_index, self._steps
        )
