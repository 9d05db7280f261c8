"""The two-robot cell's rules: its layout, how a joint action moves the
pieces (`step_occupancy`), and the precomputed tables (`cell_tables`) that
the envs, controllers and optimal search all read: one source of truth.
The rules themselves are told in `robot_cell.RobotCellEnv`'s docstring.
"""

from __future__ import annotations

import dataclasses
import functools
import operator
from dataclasses import dataclass
from typing import Any

import numpy as np

# ---------------------------------------------------------------- the layout
EMPTY, WP1, WP2 = 0, 1, 2
ROBOTS = ("scara", "six_axis")
N_ACTIONS = 10
N_OBS = 29
N_OCC = 27  # occupancies (S1, S2, S3) <-> integer code c1 + 3 c2 + 9 c3
LOCKED_OCCUPANCIES = ((WP1, WP1, WP2), (WP1, WP2, WP2))
START_MODES = ("empty", "random")
RESET_OPTIONS = ("occupancy", "delivered")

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
# The moves each robot reaches: by default all of them; with `split_loading`
# the SCARA loads only from IN1 (move 1), the 6-axis only from IN2 (move 5).
REACH = (frozenset(range(N_ACTIONS)), frozenset(range(N_ACTIONS)))
SPLIT_REACH = (REACH[0] - {5}, REACH[1] - {1})


def encode_occupancy(cells: tuple[int, int, int]) -> int:
    """Integer code of the occupancy (S1, S2, S3), each EMPTY, WP1 or WP2."""
    return int(cells[0]) + 3 * int(cells[1]) + 9 * int(cells[2])


def decode_occupancy(code: int) -> tuple[int, int, int]:
    """(S1, S2, S3) of an occupancy code in [0, 27)."""
    return (code % 3, (code // 3) % 3, code // 9)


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
    """The paper's reward table (`RobotCellEnv`'s arguments); all configurable."""

    step_reward: float = -0.1
    locked_reward: float = -100.0
    truncated_reward: float = -100.0
    unequal_reward: float = -30.0
    output_reward: float = 50.0
    target_reward: float = 500.0
    unequal_fraction: float = 0.75


@dataclass(frozen=True, eq=False)
class CellTables:
    """Every transition of the cell, indexed by a compact integer state.

    state `s = occ + 27 * (d1 + (target + 1) * d2)`, with `occ` the occupancy
    code and `d1`, `d2` the pieces delivered towards the target; joint action
    `a = 10 * a_scara + a_six_axis`; flat index `i = 100 * s + a`.
    """

    target: int
    rewards: Rewards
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
    out, load, moved, on = (x[feed, occ] for x in (out, load, moved, occ_next))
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
        rewards.locked_reward * lock_next
        + rewards.unequal_reward * unequal
        + rewards.target_reward * goal
    )
    team = (
        rewards.step_reward
        + rewards.output_reward * (got1.astype(float) + got2)
        + shared
    )
    if shared_reward:
        per_robot = np.repeat(team[..., None], 2, axis=-1)
    else:
        per_robot = (
            rewards.step_reward + rewards.output_reward * by_robot + shared[..., None]
        )
    surplus = np.stack(
        [(o == WP1).any(-1) & ~open1[..., 0], (o == WP2).any(-1) & ~open2[..., 0]], -1
    )

    # A finished cell stays as it is (the vector env resets it on the next step).
    nxt[done] = s[done, None]
    for arr in (team, per_robot, by_robot, surplus, load, moved):  # all copies
        arr[done] = 0

    obs = np.zeros((n, N_OBS), np.float32)
    obs[s, occ] = 1.0
    obs[:, 27] = d1 / target
    obs[:, 28] = d2 / target
    tables = CellTables(
        target=target,
        rewards=rewards,
        n_states=n,
        initial_state=0,
        next_state=nxt.reshape(-1).astype(np.int32),
        reward=team.reshape(-1).astype(np.float32),
        reward_per_robot=per_robot.reshape(-1, 2).astype(np.float32),
        delivered_by_robot=by_robot.reshape(-1, 2).astype(np.int8),
        loaded=load.reshape(-1, 2).astype(np.int8),
        surplus=surplus.reshape(-1, 2).astype(np.int8),
        moved=moved.reshape(-1, 2),
        events=(by_robot.any(-1) | load.any(-1) | surplus.any(-1)).reshape(-1),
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


def make_state(tables: CellTables, occupancy: Any = None, delivered: Any = None) -> int:
    """The integer state of an occupancy (default empty) and delivered counts
    (default none), checked."""
    occupancy = (0, 0, 0) if occupancy is None else occupancy
    delivered = (0, 0) if delivered is None else delivered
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
    not both complete: the "random" start (exploring starts)."""
    t = tables.target
    d = rng.integers(0, t + 1, size=(n, 2))
    d[(d == t).all(axis=1)] = 0
    return d


def check_options(options: dict[str, Any] | None) -> dict[str, Any]:
    """`reset`'s options, checked: only `occupancy` and `delivered` are known."""
    unknown = sorted(set(options or {}) - set(RESET_OPTIONS))
    if unknown:
        raise ValueError(
            f"unknown reset options {unknown}; allowed: occupancy, delivered"
        )
    return options or {}


def check_joint_action(action: Any) -> tuple[int, int]:
    """(a_scara, a_six_axis) from a joint action, or a ValueError saying why not."""
    try:
        a0, a1 = (operator.index(a) for a in action)
    except (TypeError, ValueError):
        a0 = a1 = -1
    if not (0 <= a0 < N_ACTIONS and 0 <= a1 < N_ACTIONS):
        raise ValueError(
            f"action must be two integers in [0, {N_ACTIONS}) (one per robot), got {action!r}"
        )
    return a0, a1


def check_choice(name: str, value: Any, allowed: tuple) -> Any:
    """`value` if it is one of `allowed`, else a ValueError naming it."""
    if value not in allowed:
        raise ValueError(f"{name} must be one of {allowed}, got {value!r}")
    return value


def check_int(name: str, value: Any, low: int, high: int | None = None) -> int:
    """`value` if it is an integer in [low, high], else a ValueError naming it."""
    ok = not isinstance(value, bool) and isinstance(value, int) and value >= low
    if not ok or (high is not None and value > high):
        allowed = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ValueError(f"{name} must be an integer {allowed}, got {value!r}")
    return value


def tables_from_kwargs(
    *,
    target: int = 20,
    shared_reward: bool = True,
    finite_order: bool = False,
    split_loading: bool = False,
    **rewards: float,
) -> CellTables:
    """Check the cell's arguments (`target`, the rule switches and the fields
    of `Rewards`) and return its (cached) tables."""
    check_int("target", target, 1, 200)
    unknown = sorted(set(rewards) - {f.name for f in dataclasses.fields(Rewards)})
    if unknown:
        raise TypeError(f"unknown arguments of the robot cell: {unknown}")
    for name, v in rewards.items():
        if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
            raise ValueError(f"{name} must be a finite number, got {v!r}")
    fraction = rewards.get("unequal_fraction", 0.75)
    if not 0.0 <= fraction <= 1.0:
        raise ValueError(f"unequal_fraction must be in [0, 1], got {fraction!r}")
    rules = Rewards(**{k: float(v) for k, v in rewards.items()})
    return cell_tables(
        target, rules, bool(shared_reward), bool(finite_order), bool(split_loading)
    )
