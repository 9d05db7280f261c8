"""The two-robot manufacturing cell of the GMRL paper, as a Gymnasium env.

This module is the one source of truth for the cell: its layout, its rules
(`step_occupancy`), the precomputed tables every other module (vector env,
PettingZoo env, controllers, optimal search) reads, and `RobotCellEnv`.

The routes: WP1 IN1 -> S1 -> S2 -> S3 -> OUT, WP2 IN2 -> S2 -> S3 -> S1 -> OUT.
They keep the paper's two locked states, (S1, S2, S3) = (WP1, WP1, WP2) and
(WP1, WP2, WP2), and have no dead ends: from every other occupancy the cell
can still be emptied.  The first design, with opposite routes (WP2 S3 -> S2
-> S1), had five dead ends besides the two locks (a WP1 left of a WP2 could
never pass it), and two-robot A2C learners collapsed to delivering one
work-piece type only.
"""

from __future__ import annotations

import functools
import operator
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

# ---------------------------------------------------------------- the layout
EMPTY, WP1, WP2 = 0, 1, 2
PIECE_NAMES = ("empty", "WP1", "WP2")
LOCATIONS = ("IN1", "IN2", "S1", "S2", "S3", "OUT")
STATIONS = ("S1", "S2", "S3")
ROBOTS = ("scara", "six_axis")
N_ACTIONS = 10
N_OBS = 29

# (name, piece, source, destination); None = no work piece moves.
MOVES: tuple[tuple[str, int | None, str | None, str | None], ...] = (
    ("wait", None, None, None),
    ("load WP1: IN1->S1", WP1, "IN1", "S1"),
    ("WP1: S1->S2", WP1, "S1", "S2"),
    ("WP1: S2->S3", WP1, "S2", "S3"),
    ("unload WP1: S3->OUT", WP1, "S3", "OUT"),
    ("load WP2: IN2->S2", WP2, "IN2", "S2"),
    ("WP2: S2->S3", WP2, "S2", "S3"),
    ("WP2: S3->S1", WP2, "S3", "S1"),
    ("unload WP2: S1->OUT", WP2, "S1", "OUT"),
    ("home", None, None, None),
)
# Which moves each robot reaches: both robots reach both input buffers, the
# three stations (the shared area) and the output buffer, so either can
# serve any piece; `split_loading=True` gives the SCARA only IN1 and the
# 6-axis only IN2 (then neither can finish the order alone).
REACH: tuple[frozenset[int], frozenset[int]] = (
    frozenset(range(N_ACTIONS)),
    frozenset(range(N_ACTIONS)),
)
SPLIT_REACH: tuple[frozenset[int], frozenset[int]] = (
    frozenset(range(N_ACTIONS)) - {5},
    frozenset(range(N_ACTIONS)) - {1},
)
START_MODES = ("empty", "random")
# Occupancy (S1, S2, S3) <-> integer code c1 + 3 c2 + 9 c3.
N_OCC = 27


def encode_occupancy(cells: tuple[int, int, int]) -> int:
    """Integer code of the occupancy (S1, S2, S3), each EMPTY, WP1 or WP2."""
    return int(cells[0]) + 3 * int(cells[1]) + 9 * int(cells[2])


def decode_occupancy(code: int) -> tuple[int, int, int]:
    """(S1, S2, S3) of an occupancy code in [0, 27)."""
    return (code % 3, (code // 3) % 3, code // 9)


LOCKED_OCCUPANCIES = ((WP1, WP1, WP2), (WP1, WP2, WP2))


def step_occupancy(
    cells: tuple[int, int, int],
    a0: int,
    a1: int,
    can_load: tuple[bool, bool] = (True, True),
    reach: tuple[frozenset[int], frozenset[int]] = REACH,
) -> tuple[tuple[int, int, int], tuple[bool, bool], tuple[int, int]]:
    """The cell's rules for one step, on the stations only.

    Both robots' moves are checked against the occupancy at the start of the
    step.  A move is *feasible* if the robot reaches it, its source holds the
    right piece (the input buffers never run empty) and its destination is
    free (the output buffer always is).  If both feasible moves touch a common
    station, the supervisory controller serves the SCARA (robot 0) and refuses
    the 6-axis move.  Returns the next occupancy, which robots moved, and the
    piece each robot put into the output buffer (EMPTY if none).
    """
    where = {"S1": 0, "S2": 1, "S3": 2}
    state = list(cells)

    def feasible(robot: int, move: int) -> bool:
        name, piece, src, dst = MOVES[move]
        if piece is None or move not in reach[robot]:
            return False
        if src in where and cells[where[src]] != piece:
            return False
        if src in ("IN1", "IN2") and not can_load[piece - 1]:
            return False
        return not (dst in where and cells[where[dst]] != EMPTY)

    def touched(move: int) -> set[str]:
        return {p for p in MOVES[move][2:] if p in where}

    moved = [feasible(0, a0), feasible(1, a1)]
    if moved[0] and moved[1] and touched(a0) & touched(a1):
        moved[1] = False
    out = [EMPTY, EMPTY]
    for robot, move in ((0, a0), (1, a1)):
        if not moved[robot]:
            continue
        _, piece, src, dst = MOVES[move]
        if src in where:
            state[where[src]] = EMPTY
        if dst in where:
            state[where[dst]] = piece
        else:
            out[robot] = piece
    return (state[0], state[1], state[2]), (moved[0], moved[1]), (out[0], out[1])


# ---------------------------------------------------------------- the tables
@dataclass(frozen=True)
class Rewards:
    """The paper's reward table; every value is configurable."""

    step: float = -0.1
    locked: float = -100.0
    truncated: float = -100.0
    unequal: float = -30.0
    output: float = 50.0
    target: float = 500.0
    unequal_fraction: float = 0.75


@dataclass(frozen=True)
class CellTables:
    """Every transition of the cell, indexed by a compact integer state.

    state `s = occ + 27 * (d1 + (target + 1) * d2)`, with `occ` the occupancy
    code and `d1`, `d2` the pieces delivered towards the target; joint action
    `a = 10 * a_scara + a_six_axis`; flat index `i = 100 * s + a`.
    """

    target: int
    n_states: int
    initial_state: int
    next_state: np.ndarray  # (S * 100,) int32
    reward: np.ndarray  # (S * 100,) float32, the team reward
    reward_per_robot: np.ndarray  # (S * 100, 2) float32
    delivered_by_robot: np.ndarray  # (S * 100, 2) int8, counted pieces
    loaded: np.ndarray  # (S * 100, 2) int8, pieces loaded per type
    surplus: np.ndarray  # (S * 100, 2) int8, pieces beyond the target, per type
    moved: np.ndarray  # (S * 100, 2) bool, which robots' moves ran
    events: np.ndarray  # (S * 100,) bool, any of the three counters above changes
    obs: np.ndarray  # (S, 29) float32
    delivered: np.ndarray  # (S, 2) int16, pieces delivered per type
    occupancy: np.ndarray  # (S,) int8, occupancy code
    locked: np.ndarray  # (S,) bool
    done: np.ndarray  # (S,) bool: locked or both targets reached


@functools.lru_cache(maxsize=16)
def cell_tables(
    target: int = 20,
    rewards: Rewards = Rewards(),
    shared_reward: bool = True,
    finite_order: bool = False,
    split_loading: bool = False,
) -> CellTables:
    """Build (once per argument set) the cell's transition and reward tables."""
    reach = SPLIT_REACH if split_loading else REACH
    # the stations' rules, for each of the four feeds (WP1 can be loaded?, WP2?)
    occ_next = np.zeros((4, N_OCC, 100), np.int64)
    moved = np.zeros((4, N_OCC, 100, 2), bool)
    out = np.zeros((4, N_OCC, 100, 2), np.int64)
    load = np.zeros((4, N_OCC, 100, 2), np.int64)
    for v in range(4):
        can = (bool(v & 1), bool(v & 2))
        for o_code in range(N_OCC):
            cells = decode_occupancy(o_code)
            for a in range(100):
                nxt, mv, ot = step_occupancy(cells, a // 10, a % 10, can, reach)
                occ_next[v, o_code, a] = encode_occupancy(nxt)
                moved[v, o_code, a] = mv
                out[v, o_code, a] = ot
                for r, move in enumerate((a // 10, a % 10)):
                    if mv[r] and MOVES[move][2] in ("IN1", "IN2"):
                        load[v, o_code, a, MOVES[move][1] - 1] += 1

    t1 = target + 1
    n = N_OCC * t1 * t1
    s = np.arange(n)
    occ, d1, d2 = s % N_OCC, (s // N_OCC) % t1, s // (N_OCC * t1)
    cells = np.array([decode_occupancy(c) for c in range(N_OCC)])
    if finite_order:  # the buffers hold the work order: no piece beyond the target
        can1 = d1 + (cells[occ] == WP1).sum(1) < target
        can2 = d2 + (cells[occ] == WP2).sum(1) < target
        feed = can1.astype(np.int64) + 2 * can2
    else:
        feed = np.full(n, 3)
    out, load, moved, on = (
        out[feed, occ],
        load[feed, occ],
        moved[feed, occ],
        occ_next[feed, occ],
    )
    locked_occ = np.zeros(N_OCC, bool)
    locked_occ[[encode_occupancy(c) for c in LOCKED_OCCUPANCIES]] = True
    goal_now = (d1 == target) & (d2 == target)

    o = out  # (S, 100, 2): piece each robot delivered
    open1, open2 = (d1 < target)[:, None, None], (d2 < target)[:, None, None]
    by_robot = ((o == WP1) & open1) | ((o == WP2) & open2)  # counted pieces
    got1 = (o == WP1).any(-1) & open1[..., 0]
    got2 = (o == WP2).any(-1) & open2[..., 0]
    n1, n2 = d1[:, None] + got1, d2[:, None] + got2
    nxt = on + N_OCC * (n1 + t1 * n2)
    goal = (n1 == target) & (n2 == target)
    # locked: no move can change the cell (the two deadlocks of the stations;
    # with a finite order also a deadlock at the last piece of a type)
    stuck = (nxt == s[:, None]).all(axis=1) & ~goal_now
    locked = locked_occ[occ] | stuck
    done = locked | goal_now
    lock_next = locked[nxt]
    low = rewards.unequal_fraction * target
    unequal = ~goal & (
        (got1 & (n1 == target) & (n2 < low)) | (got2 & (n2 == target) & (n1 < low))
    )
    shared = (
        rewards.locked * lock_next + rewards.unequal * unequal + rewards.target * goal
    )
    team = rewards.step + rewards.output * (got1.astype(float) + got2) + shared
    if shared_reward:
        per_robot = np.repeat(team[..., None], 2, axis=-1)
    else:
        per_robot = rewards.step + rewards.output * by_robot + shared[..., None]
    surplus = np.stack(
        [(o == WP1).any(-1) & ~open1[..., 0], (o == WP2).any(-1) & ~open2[..., 0]], -1
    )

    # A finished cell stays as it is (the vector env resets it on the next step).
    nxt[done] = s[done, None]
    for arr in (team, per_robot, by_robot, surplus):
        arr[done] = 0
    load_s = load.copy()
    moved_s = moved.copy()
    load_s[done] = 0
    moved_s[done] = False

    obs = np.zeros((n, N_OBS), np.float32)
    obs[s, occ] = 1.0
    obs[:, 27] = d1 / target
    obs[:, 28] = d2 / target
    tables = CellTables(
        target=target,
        n_states=n,
        initial_state=0,
        next_state=nxt.reshape(-1).astype(np.int32),
        reward=team.reshape(-1).astype(np.float32),
        reward_per_robot=per_robot.reshape(-1, 2).astype(np.float32),
        delivered_by_robot=by_robot.reshape(-1, 2).astype(np.int8),
        loaded=load_s.reshape(-1, 2).astype(np.int8),
        surplus=surplus.reshape(-1, 2).astype(np.int8),
        moved=moved_s.reshape(-1, 2),
        events=(by_robot.any(-1) | load_s.any(-1) | surplus.any(-1)).reshape(-1),
        obs=obs,
        delivered=np.stack([d1, d2], -1).astype(np.int16),
        occupancy=occ.astype(np.int8),
        locked=locked,
        done=done,
    )
    for value in vars(tables).values():  # shared by every env: read-only
        if isinstance(value, np.ndarray):
            value.flags.writeable = False
    return tables


def make_state(tables: CellTables, occupancy=(0, 0, 0), delivered=(0, 0)) -> int:
    """The integer state of a given occupancy and delivered counts, checked."""
    cells = tuple(int(c) for c in occupancy)
    if len(cells) != 3 or any(c not in (EMPTY, WP1, WP2) for c in cells):
        raise ValueError(
            f"occupancy must be three values of 0 (empty), 1 (WP1), 2 (WP2), got {occupancy!r}"
        )
    d = tuple(int(x) for x in delivered)
    if len(d) != 2 or not all(0 <= x <= tables.target for x in d):
        raise ValueError(
            f"delivered must be two counts in [0, {tables.target}], got {delivered!r}"
        )
    t1 = tables.target + 1
    state = encode_occupancy(cells) + N_OCC * (d[0] + t1 * d[1])
    if tables.done[state]:
        raise ValueError(
            f"cannot start in a finished cell (occupancy {cells}, delivered {d}): "
            "it is locked or both targets are reached"
        )
    return state


def random_delivered(
    tables: CellTables, rng: np.random.Generator, n: int
) -> np.ndarray:
    """`n` random starting counts (WP1, WP2) delivered, each in [0, target],
    not both complete: the "random" start, a training aid (exploring
    starts) that lets the robots practise every stage of the order."""
    t = tables.target
    d = rng.integers(0, t + 1, size=(n, 2))
    d[(d == t).all(axis=1)] = 0
    return d


def check_joint_action(action: Any) -> tuple[int, int]:
    """(a_scara, a_six_axis) from a joint action, or a ValueError saying why not."""
    try:
        a0, a1 = action
        a0, a1 = operator.index(a0), operator.index(a1)
    except (TypeError, ValueError):
        raise ValueError(
            f"action must be two integers in [0, {N_ACTIONS}) (one per robot), got {action!r}"
        ) from None
    if not (0 <= a0 < N_ACTIONS and 0 <= a1 < N_ACTIONS):
        raise ValueError(
            f"action must be two integers in [0, {N_ACTIONS}) (one per robot), got {action!r}"
        )
    return a0, a1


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


def tables_from_kwargs(
    *,
    target: int = 20,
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
) -> CellTables:
    """Check the cell's arguments and return its (cached) tables."""
    if (
        isinstance(target, bool)
        or not isinstance(target, int)
        or not 1 <= target <= 200
    ):
        raise ValueError(f"target must be an integer in [1, 200], got {target!r}")
    values = dict(
        step_reward=step_reward,
        locked_reward=locked_reward,
        truncated_reward=truncated_reward,
        unequal_reward=unequal_reward,
        output_reward=output_reward,
        target_reward=target_reward,
    )
    for name, v in values.items():
        if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
            raise ValueError(f"{name} must be a finite number, got {v!r}")
    if (
        not isinstance(unequal_fraction, int | float)
        or not 0.0 <= unequal_fraction <= 1.0
    ):
        raise ValueError(
            f"unequal_fraction must be in [0, 1], got {unequal_fraction!r}"
        )
    rewards = Rewards(
        step=float(step_reward),
        locked=float(locked_reward),
        truncated=float(truncated_reward),
        unequal=float(unequal_reward),
        output=float(output_reward),
        target=float(target_reward),
        unequal_fraction=float(unequal_fraction),
    )
    return cell_tables(
        target, rewards, bool(shared_reward), bool(finite_order), bool(split_loading)
    )
