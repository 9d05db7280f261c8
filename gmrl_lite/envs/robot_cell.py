"""The two-robot manufacturing cell of the GMRL paper, as a Gymnasium env
(its rules and tables: `gmrl_lite.envs.cell_rules`)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from gmrl_lite.envs.cell_rules import (
    N_ACTIONS,
    N_OBS,
    START_MODES,
    WP1,
    WP2,
    check_joint_action,
    decode_occupancy,
    make_state,
    random_delivered,
    tables_from_kwargs,
)


# ---------------------------------------------------------------- the env
class RobotCellEnv(gym.Env[np.ndarray, np.ndarray]):
    r"""The cooperative two-robot manufacturing cell of the GMRL paper.

    ## Description

    Two robots, a SCARA (robot 0) and a 6-axis arm (robot 1), move two kinds
    of work piece through three handling stations into an output buffer.
    WP1 goes IN1 -> S1 -> S2 -> S3 -> OUT; WP2 goes IN2 -> S2 -> S3 -> S1 ->
    OUT, so both streams use every station and run the same way through
    S2 -> S3.  The task: deliver 20 WP1 and 20 WP2 in as few steps as possible
    without locking the cell.  The paper's simulator was never published;
    this is the project's reading of it (SPEC §3).

    ```
                IN1 (WP1)      IN2 (WP2)
                    |              |
                    v              v
     SCARA        [S1] --WP1--> [S2] --WP1, WP2--> [S3]      6-axis
    (robot 0)     ^  |      shared handling area    | |    (robot 1)
                  |  +--WP2--> [OUT] <-----WP1------+ |
                  +--------------WP2------------------+
    ```

    ## Action Space

    `MultiDiscrete([10, 10])`: one move per robot, `[a_scara, a_six_axis]`.

    | Num | Move                    | SCARA | 6-axis |
    |-----|-------------------------|-------|--------|
    | 0   | wait                    | yes   | yes    |
    | 1   | load WP1: IN1 -> S1     | yes   | yes (no with `split_loading`) |
    | 2   | WP1: S1 -> S2           | yes   | yes    |
    | 3   | WP1: S2 -> S3           | yes   | yes    |
    | 4   | unload WP1: S3 -> OUT   | yes   | yes    |
    | 5   | load WP2: IN2 -> S2     | yes (no with `split_loading`) | yes |
    | 6   | WP2: S2 -> S3           | yes   | yes    |
    | 7   | WP2: S3 -> S1           | yes   | yes    |
    | 8   | unload WP2: S1 -> OUT   | yes   | yes    |
    | 9   | home (idle)             | yes   | yes    |

    The two routes need eight moves; the paper gives each robot ten, so two
    are idle (wait, home).  **Reach**: by default both robots reach both
    input buffers, the three stations and the output buffer, so either can
    serve any piece; `split_loading=True` lets the SCARA load only from IN1
    and the 6-axis only from IN2, so neither can finish the task alone.  A
    move whose source lacks the right piece, whose destination is taken, or
    which the robot cannot reach is refused by the supervisory controller:
    nothing moves (a wasted step).  **Handling time**: every move takes one
    step; the 29-number observation has no timers, so longer handling would
    make it non-Markov.  **Conflicts**: both moves are checked against the
    occupancy at the start of the step; if both are feasible and touch a
    common station, the SCARA is served and the 6-axis move is refused.

    ## Observation Space

    `Box(0, 1, (29,), float32)`, the same for both robots.

    | Num   | Observation                                              | Min | Max |
    |-------|----------------------------------------------------------|-----|-----|
    | 0-26  | one-hot of the occupancy code `c1 + 3 c2 + 9 c3` (S1..S3: 0 empty, 1 WP1, 2 WP2) | 0 | 1 |
    | 27    | WP1 completion fraction (delivered / target)             | 0   | 1   |
    | 28    | WP2 completion fraction                                  | 0   | 1   |

    ## Rewards

    | Event (paper's table)                                   | Default | Argument           |
    |---------------------------------------------------------|---------|--------------------|
    | each step                                               | -0.1    | `step_reward`      |
    | reaching a locked state (episode terminates)            | -100    | `locked_reward`    |
    | not done after 1000 steps (episode truncated)           | -100    | `truncated_reward` |
    | one type reaches its target, the other below 75 %       | -30     | `unequal_reward`   |
    | each work piece delivered towards its target            | +50     | `output_reward`    |
    | both targets reached (episode terminates)               | +500    | `target_reward`    |

    The step penalty: the paper's table says -1, its prose -0.1.  The default
    is -0.1 because with -1 a 1000-step episode costs -1000, ten times the
    locked penalty, so a poor policy would learn that locking the cell early
    pays; with -0.1 a full episode of waiting costs as much as locking once.
    Pass `step_reward=-1.0` for the table's value.  By default the input
    buffers never run empty (a real cell's feeder refills them), so a piece
    delivered after its type reached the target is surplus: it earns
    nothing.  With `finite_order=True` the buffers hold exactly the work
    order: a type is no longer loaded once delivered plus in-cell pieces
    reach its target, so there is never a surplus.  Rewards are shared by
    default (`shared_reward=True`): the cell is cooperative and both robots
    get the team reward `reward`.  With `shared_reward=False` each robot gets
    the step penalty, +50 for the pieces *it* delivered, and the shared
    events (locked, unequal, target, truncated); `info["reward_per_robot"]`
    always holds the two robots' rewards.

    ## Starting State

    `start="empty"` (default): all stations empty, nothing delivered; there
    is no randomness in the cell.  `start="random"`: the stations are empty
    and the delivered counts are drawn from `self.np_random`, each uniform in
    [0, target], not both complete (`random_delivered`): exploring starts, a
    training aid that lets learners practise every stage of the order (the
    A2C trainer uses it; tests and evaluation start empty).
    `reset(options={"occupancy": (c1, c2, c3), "delivered": (d1, d2)})`
    starts elsewhere (not in a finished cell); a given `delivered` overrides
    the random draw.

    ## Episode End

    1. Termination: a locked state, where no move is possible:
       (S1, S2, S3) = (WP1, WP1, WP2) or (WP1, WP2, WP2) - the only two.
       In both, the pieces in S1, S2 and S3 each wait for the next station,
       which is taken.  With `finite_order=True` a cell where nothing can
       move any more (the last piece of a type blocked) also counts as locked.
    2. Termination: both targets reached.
    3. Truncation: `max_episode_steps` (1000) steps taken (reward -100 added).
       The truncation is the env's own, because it carries a reward.

    There are no dead ends: from every reachable state that is not locked,
    both targets can still be reached.  The routes were chosen for that,
    keeping the paper's two locked states; the first design (WP2 the opposite
    way, S3 -> S2 -> S1) had five dead-end occupancies (a WP1 left of a WP2
    could never pass it), and A2C learners collapsed to delivering one type
    only.  Avoiding the two locks (filling S1 and S2 while S3 holds a WP2) is
    the cell's coordination problem.  The optimal task time is 83 steps
    (`gmrl_lite.envs.optimal`).

    `info` after each step: `reward_per_robot` (2,), `delivered` per type (2,),
    `delivered_by_robot` (2,), `loaded` per type (2,), `surplus` per type
    (2,), `locked` (bool), `steps` (int).

    ## Arguments

    | Parameter           | Type  | Default   | Description                          |
    |---------------------|-------|-----------|--------------------------------------|
    | `target`            | int   | 20        | pieces of each type to deliver       |
    | `max_episode_steps` | int   | 1000      | truncation                           |
    | `shared_reward`     | bool  | True      | team reward for both robots          |
    | `*_reward`          | float | above     | the reward table                     |
    | `unequal_fraction`  | float | 0.75      | "below 75 % of its target"           |
    | `finite_order`      | bool  | False     | buffers hold exactly the order: no surplus is loaded |
    | `split_loading`     | bool  | False     | SCARA loads only IN1, 6-axis only IN2 |
    | `start`             | str   | "empty"   | `"empty"` or `"random"` delivered counts |
    | `render_mode`       | str   | None      | `"ansi"` or `"rgb_array"`            |

    ```python
    >>> import gymnasium as gym
    >>> import gmrl_lite
    >>> env = gym.make("gmrl_lite/RobotCell-v0")
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape, int(obs.argmax())
    ((29,), 0)
    >>> obs, reward, terminated, truncated, info = env.step([1, 5])  # load both
    >>> env.unwrapped.occupancy, round(float(reward), 2)
    ((1, 2, 0), -0.1)
    >>> env = gym.make("gmrl_lite/RobotCell-v0", start="random")
    >>> obs, info = env.reset(seed=0)
    >>> env.unwrapped.occupancy, bool((info["delivered"] <= 20).all())
    ((0, 0, 0), True)

    ```

    ## Vectorized environment

    `gym.make_vec("gmrl_lite/RobotCell-v0", num_envs=N,
    vectorization_mode="vector_entry_point")` gives `RobotCellVectorEnv`,
    numpy-fast, with next-step autoreset (a fresh random start on autoreset
    with `start="random"`).

    ## Version History
    * v0: Initial version (routes without dead ends since 2026-12-12).
    """

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 4}

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        target: int = 20,
        max_episode_steps: int = 1000,
        shared_reward: bool = True,
        step_reward: float = -0.1,
        locked_reward: float = -100.0,
        truncated_reward: float = -100.0,
        unequal_reward: float = -30.0,
        output_reward: float = 50.0,
        target_reward: float = 500.0,
        unequal_fraction: float = 0.75,
        finite_order: bool = False,
        split_loading: bool = False,
        start: str = "empty",
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.tables = tables_from_kwargs(
            target=target,
            shared_reward=shared_reward,
            step_reward=step_reward,
            locked_reward=locked_reward,
            truncated_reward=truncated_reward,
            unequal_reward=unequal_reward,
            output_reward=output_reward,
            target_reward=target_reward,
            unequal_fraction=unequal_fraction,
            finite_order=finite_order,
            split_loading=split_loading,
        )
        if start not in START_MODES:
            raise ValueError(f"start must be one of {START_MODES}, got {start!r}")
        self.start = start
        if (
            isinstance(max_episode_steps, bool)
            or not isinstance(max_episode_steps, int)
            or max_episode_steps < 1
        ):
            raise ValueError(
                f"max_episode_steps must be an integer >= 1, got {max_episode_steps!r}"
            )
        self.max_episode_steps = max_episode_steps
        self.truncated_reward = float(truncated_reward)
        self.action_space = spaces.MultiDiscrete([N_ACTIONS, N_ACTIONS])
        self.observation_space = spaces.Box(0.0, 1.0, (N_OBS,), np.float32)
        self._state = None

    # -- what the cell looks like now
    @property
    def state_index(self) -> int | None:
        """The cell's state: its row in `tables` (None before the first reset)."""
        return self._state

    @property
    def occupancy(self) -> tuple[int, int, int]:
        """(S1, S2, S3): 0 empty, 1 WP1, 2 WP2."""
        return decode_occupancy(int(self.tables.occupancy[self._state]))

    @property
    def delivered(self) -> tuple[int, int]:
        """Pieces of WP1 and WP2 delivered towards the target."""
        d = self.tables.delivered[self._state]
        return int(d[0]), int(d[1])

    def _info(self, reward_per_robot: np.ndarray) -> dict[str, Any]:
        # fresh arrays every call: users keep infos, and the tables are shared
        t, state = self.tables, self._state
        return {
            "reward_per_robot": reward_per_robot.copy(),
            "delivered": t.delivered[state].copy(),
            "delivered_by_robot": self._by_robot.copy(),
            "loaded": self._loaded.copy(),
            "surplus": self._surplus.copy(),
            "locked": t.locked.item(state),
            "steps": self._steps,
        }

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        options = options or {}
        unknown = set(options) - {"occupancy", "delivered"}
        if unknown:
            raise ValueError(
                f"unknown reset options {sorted(unknown)}; allowed: occupancy, delivered"
            )
        t = self.tables
        delivered = options.get("delivered")
        if delivered is None:
            delivered = (
                random_delivered(t, self.np_random, 1)[0]
                if self.start == "random"
                else (0, 0)
            )
        self._state = make_state(t, options.get("occupancy", (0, 0, 0)), delivered)
        self._steps = 0
        self._done = False
        occ = self.occupancy  # pieces in the cell or already delivered were loaded
        self._loaded = (
            np.array([occ.count(WP1), occ.count(WP2)]) + t.delivered[self._state]
        )
        self._by_robot = np.zeros(2, np.int64)
        self._surplus = np.zeros(2, np.int64)
        return t.obs[self._state].copy(), self._info(np.zeros(2, np.float32))

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._state is None or self._done:
            raise gym.error.ResetNeeded(
                "call reset() before step() (and after an episode ends)"
            )
        a0, a1 = check_joint_action(action)
        t = self.tables
        i = 100 * self._state + 10 * a0 + a1
        self._state = state = t.next_state.item(i)
        self._steps += 1
        reward = t.reward.item(i)
        reward_per_robot = t.reward_per_robot[i]
        if t.events.item(i):
            self._by_robot += t.delivered_by_robot[i]
            self._loaded += t.loaded[i]
            self._surplus += t.surplus[i]
        terminated = t.done.item(state)
        truncated = not terminated and self._steps >= self.max_episode_steps
        if truncated:
            reward += self.truncated_reward
            reward_per_robot = reward_per_robot + np.float32(self.truncated_reward)
        self._done = terminated or truncated
        obs = t.obs[state].copy()
        return obs, reward, terminated, truncated, self._info(reward_per_robot)

    def render(self) -> str | np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; pass render_mode='ansi' or 'rgb_array'"
            )
            return None
        from gmrl_lite.envs import render

        args = (self.occupancy, self.delivered, self.tables.target, self._steps)
        if self.render_mode == "ansi":
            return render.render_ansi(*args)
        return render.render_rgb(*args)
