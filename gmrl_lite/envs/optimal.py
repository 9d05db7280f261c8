"""The cell's optimum: the fewest steps to deliver every target, found exactly.

The cell is deterministic and its state is one integer (occupancy and the
delivered counts), so a breadth-first search over the precomputed transition
table visits every reachable state once and returns the true minimum task
time - the line every learning curve is drawn against.
"""

from __future__ import annotations

import numpy as np

from gmrl_lite.envs.cell_rules import CellTables, cell_tables


def optimal_plan(tables: CellTables | None = None) -> list[tuple[int, int]]:
    """A shortest joint-action sequence from the empty cell to both targets."""
    t = cell_tables() if tables is None else tables
    moves = t.next_state.reshape(t.n_states, 100)
    parent = np.full(t.n_states, -1, np.int64)
    via = np.zeros(t.n_states, np.int64)
    goal = (t.delivered == t.target).all(axis=1)
    parent[t.initial_state] = t.initial_state
    frontier = np.array([t.initial_state])
    while frontier.size:
        nxt = moves[frontier]  # (F, 100)
        src = np.repeat(frontier, 100)
        act = np.tile(np.arange(100), frontier.size)
        nxt = nxt.ravel()
        new, first = np.unique(nxt, return_index=True)
        keep = parent[new] < 0
        new, first = new[keep], first[keep]
        parent[new], via[new] = src[first], act[first]
        reached = new[goal[new]]
        if reached.size:
            plan, s = [], int(reached[0])
            while s != t.initial_state:
                plan.append((int(via[s]) // 10, int(via[s]) % 10))
                s = int(parent[s])
            return plan[::-1]
        frontier = new[~t.done[new]]
    raise RuntimeError("the targets cannot be reached from the empty cell")


_TASK_TIMES: dict[int, tuple[CellTables, int]] = {}  # id → (tables, optimum)


def optimal_task_time(tables: CellTables | None = None) -> int:
    """The minimum number of steps to deliver `target` WP1 and `target` WP2
    (searched once per tables object: `cell_tables` hands out one per rule set)."""
    t = cell_tables() if tables is None else tables
    if id(t) not in _TASK_TIMES or _TASK_TIMES[id(t)][0] is not t:
        _TASK_TIMES[id(t)] = (t, len(optimal_plan(t)))
    return _TASK_TIMES[id(t)][1]


def reachable_states(tables: CellTables | None = None) -> np.ndarray:
    """Boolean mask over all states: reachable from the empty cell."""
    t = cell_tables() if tables is None else tables
    moves = t.next_state.reshape(t.n_states, 100)
    seen = np.zeros(t.n_states, bool)
    seen[t.initial_state] = True
    frontier = np.array([t.initial_state])
    while frontier.size:
        new = np.unique(moves[frontier])
        new = new[~seen[new]]
        seen[new] = True
        frontier = new[~t.done[new]]
    return seen
