"""The two-robot cell's rules: its layout, how a joint action moves the
pieces (`step_occupancy`), and the precomputed tables (`cell_tables`) that
the envs, controllers and optimal search all read: one source of truth.
The rules themselves are told in `robot_cell.RobotCellEnv`'s docstring.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import operator
from typing import Any

import numpy as np

from gmrl_lite.config import is_count, is_number

EMPTY, WP1, WP2 = 0, 1, 2
ROBOTS = ("scara", "six_axis")
N_ACTIONS, N_OBS, N_OCC = 10, 29, 27  # occupancy code: c1 + 3 c2 + 9 c3
LOCKED_OCCUPANCIES = ((WP1, WP1, WP2), (WP1, WP2, WP2))
RESET_OPTIONS = ("occupancy", "delivered")
STATIONS = {"S1": 0, "S2": 1, "S3": 2}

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
LOADS = {
    m: piece for m, (_, piece, src, _) in enumerate(MOVES) if src in ("IN1", "IN2")
}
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
    right piece (an input buffer: `can_load` says if it still holds one) and
    its destination is free (the output buffer always is).  If both feasible
    moves touch a common station, the supervisory controller serves the SCARA
    (robot 0) and refuses the 6-axis move.  Returns the next occupancy, which
    robots moved, and the piece each robot put into the output buffer.
    """

    def feasible(robot: int, move: int) -> bool:
        _, piece, src, dst = MOVES[move]
        if piece is None or move not in reach[robot]:
            return False
        has = cells[STATIONS[src]] == piece if src in STATIONS else can_load[piece - 1]
        return has and (dst not in STATIONS or cells[STATIONS[dst]] == EMPTY)

    def touched(move: int) -> set[str]:
        return set(MOVES[move][2:]) & STATIONS.keys()

    moved = [feasible(0, a0), feasible(1, a1)]
    if moved[0] and moved[1] and touched(a0) & touched(a1):
        moved[1] = False
    state, out = list(cells), [EMPTY, EMPTY]
    for robot, move in enumerate((a0, a1)):
        _, piece, src, dst = MOVES[move]
        if moved[robot]:
            if src in STATIONS:
                state[STATIONS[src]] = EMPTY
            if dst in STATIONS:
                state[STATIONS[dst]] = piece
            else:
                out[robot] = piece
    return (state[0], state[1], state[2]), (moved[0], moved[1]), (out[0], out[1])


@dataclasses.dataclass(frozen=True)
class Rewards:
    """The paper's reward table (`RobotCellEnv`'s arguments); all configurable."""

    step_reward: float = -0.1
    locked_reward: float = -100.0
    truncated_reward: float = -100.0
    unequal_reward: float = -30.0
    output_reward: float = 50.0
    target_reward: float = 500.0
    unequal_fraction: float = 0.75


@dataclasses.dataclass(frozen=True, eq=False)
class CellTables:
    """Every transition of the cell, indexed by a compact integer state.

    state `s = occ + 27 * (d1 + (target + 1) * d2)`, with `occ` the occupancy
    code and `d1`, `d2` the pieces delivered towards the target (state 0 is
    the empty start); joint action `a = 10 * a_scara + a_six_axis`; flat
    index `i = 100 * s + a`.
    """

    target: int
    rewards: Rewards
    n_states: int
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
    # the stations' rules for each feed f (bit 0: WP1 can be loaded, bit 1: WP2)
    occ_next = np.zeros((4, N_OCC, 100), np.int64)
    moved = np.zeros((4, N_OCC, 100, 2), bool)
    out, load = np.zeros((2, 4, N_OCC, 100, 2), np.int64)
    for f, o, a in itertools.product(range(4), range(N_OCC), range(100)):
        can = (bool(f & 1), bool(f & 2))
        moves = (a // 10, a % 10)
        nxt, moved[f, o, a], out[f, o, a] = step_occupancy(
            decode_occupancy(o), *moves, can, reach
        )
        occ_next[f, o, a] = encode_occupancy(nxt)
        for robot, move in enumerate(moves):
            if moved[f, o, a, robot] and move in LOADS:
                load[f, o, a, LOADS[move] - 1] += 1

    t1 = target + 1
    s = np.arange(N_OCC * t1 * t1)
    occ, d1, d2 = s % N_OCC, (s // N_OCC) % t1, s // (N_OCC * t1)
    feed = np.full(s.size, 3)
    if finite_order:  # the buffers hold the work order: no piece beyond the target
        cells = np.array([decode_occupancy(c) for c in range(N_OCC)])[occ]
        feed = (d1 + (cells == WP1).sum(1) < target) + 2 * (
            d2 + (cells == WP2).sum(1) < target
        )
    out, load, moved, occ_next = (x[feed, occ] for x in (out, load, moved, occ_next))
    open1, open2 = (d1 < target)[:, None], (d2 < target)[:, None]
    by_robot = ((out == WP1) & open1[..., None]) | ((out == WP2) & open2[..., None])
    got1, got2 = (out == WP1).any(-1), (out == WP2).any(-1)  # (S, 100)
    surplus = np.stack([got1 & ~open1, got2 & ~open2], -1)
    got1, got2 = got1 & open1, got2 & open2  # counted towards the target
    n1, n2 = d1[:, None] + got1, d2[:, None] + got2
    nxt = occ_next + N_OCC * (n1 + t1 * n2)
    goal = (n1 == target) & (n2 == target)
    goal_now = (d1 == target) & (d2 == target)
    # locked: no move can change the cell (the two deadlocks of the stations;
    # with a finite order also a deadlock at the last piece of a type)
    deadlock = np.isin(occ, [encode_occupancy(c) for c in LOCKED_OCCUPANCIES])
    locked = deadlock | ((nxt == s[:, None]).all(axis=1) & ~goal_now)
    done = locked | goal_now
    low = rewards.unequal_fraction * target
    unequal = ~goal & (
        (got1 & (n1 == target) & (n2 < low)) | (got2 & (n2 == target) & (n1 < low))
    )
    shared = (
        rewards.locked_reward * locked[nxt]
        + rewards.unequal_reward * unequal
        + rewards.target_reward * goal
    )
    team = rewards.step_reward + rewards.output_reward * (got1 + got2.astype(float))
    team += shared
    if shared_reward:
        per_robot = np.repeat(team[..., None], 2, axis=-1)
    else:
        own = rewards.step_reward + rewards.output_reward * by_robot
        per_robot = own + shared[..., None]
    nxt[done] = s[done, None]  # a finished cell stays (the vector env resets it)
    for arr in (team, per_robot, by_robot, surplus, load, moved):
        arr[done] = 0

    obs = np.zeros((s.size, N_OBS), np.float32)
    obs[s, occ] = 1.0
    obs[:, 27], obs[:, 28] = d1 / target, d2 / target
    tables = CellTables(
        target=target,
        rewards=rewards,
        n_states=s.size,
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
    cells = tuple(int(c) for c in ((0, 0, 0) if occupancy is None else occupancy))
    if len(cells) != 3 or any(c not in (EMPTY, WP1, WP2) for c in cells):
        raise ValueError(
            "occupancy must be three values of 0 (empty), 1 (WP1), 2 (WP2), "
            f"got {occupancy!r}"
        )
    d = tuple(int(x) for x in ((0, 0) if delivered is None else delivered))
    if len(d) != 2 or not all(0 <= x <= tables.target for x in d):
        raise ValueError(
            f"delivered must be two counts in [0, {tables.target}], got {delivered!r}"
        )
    state = encode_occupancy(cells) + N_OCC * (d[0] + (tables.target + 1) * d[1])
    if tables.done[state]:
        raise ValueError(
            f"cannot start in a finished cell (occupancy {cells}, delivered {d}): "
            "it is locked or both targets are reached"
        )
    return state


def random_starts(tables: CellTables, rng: np.random.Generator, n: int) -> np.ndarray:
    """`n` random starting states: empty stations and delivered counts (WP1,
    WP2) each in [0, target], not both complete (exploring starts)."""
    t = tables.target
    d = rng.integers(0, t + 1, size=(n, 2))
    d[(d == t).all(axis=1)] = 0
    return N_OCC * (d[:, 0] + (t + 1) * d[:, 1])


def check_options(options: dict[str, Any] | None) -> dict[str, Any]:
    """`reset`'s options, checked: only `occupancy` and `delivered` are known."""
    if unknown := sorted(set(options or {}) - set(RESET_OPTIONS)):
        raise ValueError(f"unknown reset options {unknown}; allowed: {RESET_OPTIONS}")
    return options or {}


def check_joint_action(action: Any) -> tuple[int, int]:
    """(a_scara, a_six_axis) from a joint action, or a ValueError saying why not."""
    try:
        a0, a1 = (operator.index(a) for a in action)
    except (TypeError, ValueError):
        a0 = a1 = -1
    if not (0 <= a0 < N_ACTIONS and 0 <= a1 < N_ACTIONS):
        raise ValueError(
            f"action must be two integers in [0, {N_ACTIONS}) (one per robot), "
            f"got {action!r}"
        )
    return a0, a1


def check_choice(name: str, value: Any, allowed: tuple) -> Any:
    """`value` if it is one of `allowed`, else a ValueError naming it."""
    if value not in allowed:
        raise ValueError(f"{name} must be one of {allowed}, got {value!r}")
    return value


def check_int(name: str, value: Any, low: int, high: int | None = None) -> int:
    """`value` if it is an integer in [low, high], else a ValueError naming it."""
    if not is_count(value, low) or (high is not None and value > high):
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
        if not is_number(v):
            raise ValueError(f"{name} must be a finite number, got {v!r}")
    if not is_number(rewards.get("unequal_fraction", 0.75), 0.0, 1.0):
        raise ValueError(
            f"unequal_fraction must be in [0, 1], got {rewards['unequal_fraction']!r}"
        )
    rules = Rewards(**{k: float(v) for k, v in rewards.items()})
    return cell_tables(
        target, rules, bool(shared_reward), bool(finite_order), bool(split_loading)
    )
