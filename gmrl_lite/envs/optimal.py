"""The cell's optimum: the fewest steps to deliver every target, found exactly.

The cell is deterministic and its state is one integer, so a breadth-first
search over the precomputed transition table visits every reachable state
once and gives the true minimum task time, the line every learning curve is
drawn against.
"""

from __future__ import annotations

import functools

import numpy as np

from gmrl_lite.envs.cell_rules import CellTables, cell_tables


def _search(t: CellTables) -> tuple[np.ndarray, np.ndarray]:
    """Breadth-first search from the empty cell (state 0): each state's depth
    (-1 if unreachable) and the table row `100 * parent + action` that first
    reached it, on a shortest path."""
    moves = t.next_state.reshape(t.n_states, 100)
    depth, came = np.full(t.n_states, -1, np.int64), np.zeros(t.n_states, np.int64)
    depth[0], frontier, level = 0, np.array([0]), 0
    while frontier.size:
        level += 1
        new, first = np.unique(moves[frontier].ravel(), return_index=True)
        keep = depth[new] < 0
        new, first = new[keep], first[keep]
        depth[new] = level
        came[new] = 100 * frontier[first // 100] + first % 100
        frontier = new[~t.done[new]]
    return depth, came


def optimal_plan(tables: CellTables | None = None) -> list[tuple[int, int]]:
    """A shortest joint-action sequence from the empty cell to both targets."""
    t = cell_tables() if tables is None else tables
    depth, came = _search(t)
    goal = np.flatnonzero((t.delivered == t.target).all(axis=1) & (depth >= 0))
    if not goal.size:
        raise RuntimeError("the targets cannot be reached from the empty cell")
    s, plan = int(goal[depth[goal].argmin()]), []
    while s != 0:
        s, a = divmod(int(came[s]), 100)
        plan.append((a // 10, a % 10))
    return plan[::-1]


@functools.cache
def optimal_task_time(tables: CellTables | None = None) -> int:
    """The minimum number of steps to deliver `target` WP1 and `target` WP2
    (searched once per tables object: `cell_tables` hands out one per rule set)."""
    return len(optimal_plan(tables))


def reachable_states(tables: CellTables | None = None) -> np.ndarray:
    """Boolean mask over all states: reachable from the empty cell."""
    return _search(cell_tables() if tables is None else tables)[0] >= 0
