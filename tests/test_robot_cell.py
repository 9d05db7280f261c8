"""The robot cell: API conformance, every reward, locks, no dead ends, invariants,
the arguments (split loading, finite order, random starts), vector = single."""

from __future__ import annotations

import doctest
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

import gmrl_lite  # noqa: F401  (registers the env)
from gmrl_lite.envs import (
    ENV_ID,
    RobotCellEnv,
    RobotCellVectorEnv,
    cell_rules,
    make_robot_cell_vec,
    robot_cell,
)
from gmrl_lite.envs.cell_rules import (
    LOCKED_OCCUPANCIES,
    WP1,
    WP2,
    decode_occupancy,
    encode_occupancy,
)
from gmrl_lite.envs.controllers import (
    RandomController,
    RuleBasedController,
    evaluate,
    run_episode,
)
from gmrl_lite.envs.optimal import optimal_plan, optimal_task_time, reachable_states
from gmrl_lite.envs.robot_cell_pz import RobotCellParallelEnv

STEP = -0.1


def play(env, actions, **reset):
    env.reset(seed=0, options=reset or None)
    out = None
    for a in actions:
        out = env.step(a)
    return out


# ---------------------------------------------------------------- API
@pytest.mark.parametrize("render_mode", [None, "ansi", "rgb_array"])
def test_check_env_passes_without_warnings(render_mode):
    env = gym.make(ENV_ID, render_mode=render_mode).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=render_mode is None)


def test_spaces_and_registration():
    env = gym.make(ENV_ID)
    assert env.action_space == gym.spaces.MultiDiscrete([10, 10])
    assert env.observation_space.shape == (29,)
    assert env.observation_space.dtype == np.float32
    envs = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(envs.unwrapped, RobotCellVectorEnv)
    assert envs.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (3, 29) and obs.dtype == np.float32


def test_pettingzoo_parallel_api():
    from pettingzoo.test import parallel_api_test

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the test's own reset options are ignored
        parallel_api_test(RobotCellParallelEnv(), num_cycles=300)


def test_pettingzoo_agents_share_obs_and_get_own_rewards():
    env = RobotCellParallelEnv(shared_reward=False)
    obs, _ = env.reset(options={"occupancy": (0, 0, 1)})
    assert env.agents == ["scara", "six_axis"]
    np.testing.assert_array_equal(obs["scara"], obs["six_axis"])
    _, rewards, *_ = env.step({"scara": 0, "six_axis": 4})  # the 6-axis unloads WP1
    assert rewards == pytest.approx({"scara": STEP, "six_axis": STEP + 50})
    with pytest.raises(ValueError, match="missing"):
        env.step({"scara": 0})


def test_docstring_example_runs():
    result = doctest.testmod(robot_cell, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0


# ---------------------------------------------------------------- locks
LOCK_PATHS = {
    # WP1 into S1, WP2 into S2; WP2 on to S3; WP1 on to S2; another WP1 into S1
    (WP1, WP1, WP2): [(1, 5), (0, 6), (2, 0), (1, 0)],
    # WP1 into S1, WP2 into S2; WP2 on to S3; another WP2 into S2
    (WP1, WP2, WP2): [(1, 5), (0, 6), (0, 5)],
}


def occupancy_graph() -> dict[int, set[int]]:
    """occupancy code -> the codes one joint move leads to (the stations only)."""
    step = cell_rules.step_occupancy
    return {
        o: {
            encode_occupancy(step(decode_occupancy(o), a // 10, a % 10)[0])
            for a in range(100)
        }
        for o in range(27)
    }


def test_moves_follow_the_two_routes():
    names = [m[0] for m in cell_rules.MOVES]
    assert names == [
        "wait",
        "load WP1: IN1->S1",
        "WP1: S1->S2",
        "WP1: S2->S3",
        "unload WP1: S3->OUT",
        "load WP2: IN2->S2",
        "WP2: S2->S3",
        "WP2: S3->S1",
        "unload WP2: S1->OUT",
        "home",
    ]
    route = {WP1: ["IN1"], WP2: ["IN2"]}
    for _, piece, src, dst in cell_rules.MOVES:
        if piece is not None:
            assert route[piece][-1] == src
            route[piece].append(dst)
    assert route == {
        WP1: ["IN1", "S1", "S2", "S3", "OUT"],
        WP2: ["IN2", "S2", "S3", "S1", "OUT"],
    }
    env = RobotCellEnv()
    for piece, path in ((WP1, [1, 2, 3, 4]), (WP2, [5, 6, 7, 8])):
        env.reset()
        seen = []
        for move in path:
            env.step((move, 0))
            seen.append(env.occupancy)
        stations = [
            next((k for k, c in enumerate(o) if c == piece), None) for o in seen
        ]
        assert stations == ([0, 1, 2, None] if piece == WP1 else [1, 2, 0, None])
        assert env.delivered == ((1, 0) if piece == WP1 else (0, 1))


@pytest.mark.parametrize("locked", LOCKED_OCCUPANCIES)
def test_both_locked_states_are_reached_and_end_with_minus_100(locked):
    env = RobotCellEnv()
    obs, reward, terminated, truncated, info = play(env, LOCK_PATHS[locked])
    assert env.occupancy == locked
    assert terminated and not truncated and info["locked"]
    assert reward == pytest.approx(STEP - 100)
    with pytest.raises(gym.error.ResetNeeded):
        env.step((0, 0))
    # the paths are shortest: no fewer joint moves reach the lock
    graph, frontier, depth = occupancy_graph(), {0}, 0
    while encode_occupancy(locked) not in frontier:
        frontier = set().union(*(graph[o] for o in frontier))
        depth += 1
    assert depth == len(LOCK_PATHS[locked])


def test_exactly_two_locked_states_and_they_are_reachable():
    t = cell_rules.cell_tables()
    locked = {decode_occupancy(o) for o in np.unique(t.occupancy[t.locked])}
    assert locked == set(LOCKED_OCCUPANCIES)
    for occ in range(27):  # a state is locked iff no move changes anything
        moves = t.moved.reshape(t.n_states, 100, 2)[occ].any()
        assert moves != (decode_occupancy(occ) in LOCKED_OCCUPANCIES)
    reached = reachable_states(t) & t.locked
    assert {decode_occupancy(o) for o in np.unique(t.occupancy[reached])} == locked


def test_no_dead_ends_the_cell_can_be_emptied_from_every_unlocked_occupancy():
    graph = occupancy_graph()
    live = {0}  # occupancies from which the empty cell is reachable
    while grown := {o for o in range(27) if graph[o] & live} - live:
        live |= grown
    dead = {decode_occupancy(o) for o in set(range(27)) - live}
    assert dead == set(LOCKED_OCCUPANCIES)


@pytest.mark.parametrize("finite_order", [False, True])
@pytest.mark.parametrize("split_loading", [False, True])
def test_no_dead_ends_every_reachable_state_can_still_finish(
    finite_order, split_loading
):
    t = cell_rules.cell_tables(finite_order=finite_order, split_loading=split_loading)
    nxt = t.next_state.reshape(t.n_states, 100)
    can_finish = (t.delivered == t.target).all(axis=1)
    while True:  # grow backwards from the goal states
        grown = can_finish | (can_finish[nxt].any(axis=1) & ~t.done)
        if (grown == can_finish).all():
            break
        can_finish = grown
    reached = reachable_states(t)
    assert not (reached & ~t.done & ~can_finish).any()
    assert (reached & t.locked).any()  # locking is still possible


# ---------------------------------------------------------------- rewards
def test_step_reward_and_both_values_of_the_step_penalty():
    assert play(RobotCellEnv(), [(0, 0)])[1] == pytest.approx(-0.1)
    assert play(RobotCellEnv(step_reward=-1.0), [(9, 9)])[1] == pytest.approx(-1.0)


def test_output_reward_for_each_delivered_piece():
    env = RobotCellEnv()
    rewards = [play(env, [(1, 0), (2, 0), (3, 0), (4, 0)])[1]]
    assert rewards[0] == pytest.approx(STEP + 50)
    _, reward, _, _, info = play(
        env, [(1, 5), (0, 0)][:1] + [(8, 0)], occupancy=(2, 0, 0)
    )
    assert env.delivered == (0, 1) and reward == pytest.approx(STEP + 50)
    assert list(info["delivered_by_robot"]) == [1, 0]
    _, reward, _, _, info = play(env, [(0, 5), (0, 6), (0, 7), (0, 8)])  # WP2's route
    assert env.delivered == (0, 1) and reward == pytest.approx(STEP + 50)
    assert list(info["delivered_by_robot"]) == [0, 1]


def test_unequal_penalty_when_one_type_finishes_far_ahead():
    _, reward, terminated, _, _ = play(
        RobotCellEnv(), [(4, 0)], occupancy=(0, 0, WP1), delivered=(19, 14)
    )
    assert reward == pytest.approx(STEP + 50 - 30) and not terminated
    _, reward, *_ = play(
        RobotCellEnv(), [(4, 0)], occupancy=(0, 0, WP1), delivered=(19, 15)
    )
    assert reward == pytest.approx(STEP + 50)


def test_target_reward_ends_the_episode():
    env = RobotCellEnv()
    _, reward, terminated, truncated, info = play(
        env, [(8, 0)], occupancy=(WP2, 0, 0), delivered=(20, 19)
    )
    assert terminated and not truncated and not info["locked"]
    assert reward == pytest.approx(STEP + 50 + 500)


def test_truncation_at_1000_steps_with_minus_100():
    env = RobotCellEnv()
    env.reset()
    for _ in range(999):
        _, reward, terminated, truncated, _ = env.step((0, 0))
        assert not (terminated or truncated)
    _, reward, terminated, truncated, info = env.step((0, 0))
    assert truncated and not terminated and info["steps"] == 1000
    assert reward == pytest.approx(STEP - 100)
    np.testing.assert_allclose(info["reward_per_robot"], [STEP - 100] * 2, rtol=1e-6)


def test_surplus_pieces_earn_nothing():
    _, reward, _, _, info = play(
        RobotCellEnv(), [(4, 0)], occupancy=(0, 0, WP1), delivered=(20, 3)
    )
    assert reward == pytest.approx(STEP) and list(info["surplus"]) == [1, 0]
    assert list(info["delivered"]) == [20, 3]


def test_every_reward_is_a_constructor_argument():
    env = RobotCellEnv(step_reward=-2, locked_reward=-7, output_reward=3)
    assert play(env, LOCK_PATHS[(WP1, WP1, WP2)])[1] == pytest.approx(-9)
    assert play(env, [(4, 0)], occupancy=(0, 0, WP1))[1] == pytest.approx(1)
    env = RobotCellEnv(
        target=2, target_reward=9, unequal_reward=-4, truncated_reward=-5
    )
    assert play(env, [(4, 0)], occupancy=(0, 0, WP1), delivered=(1, 0))[
        1
    ] == pytest.approx(STEP + 50 - 4)
    assert play(env, [(4, 0)], occupancy=(0, 0, WP1), delivered=(1, 2))[
        1
    ] == pytest.approx(STEP + 50 + 9)
    env = RobotCellEnv(max_episode_steps=3, truncated_reward=-5)
    assert play(env, [(0, 0)] * 3)[1] == pytest.approx(STEP - 5)


def test_shared_rewards_by_default_and_own_rewards_as_an_option():
    _, reward, _, _, info = play(RobotCellEnv(), [(0, 4)], occupancy=(0, 0, WP1))
    np.testing.assert_allclose(info["reward_per_robot"], [reward, reward])
    _, reward, _, _, info = play(
        RobotCellEnv(shared_reward=False), [(0, 4)], occupancy=(0, 0, WP1)
    )
    np.testing.assert_allclose(info["reward_per_robot"], [STEP, STEP + 50], rtol=1e-6)
    assert reward == pytest.approx(STEP + 50)


# ---------------------------------------------------------------- rules
def test_reach_both_robots_reach_every_move_by_default():
    assert cell_rules.REACH == (frozenset(range(10)), frozenset(range(10)))
    env = RobotCellEnv()
    play(env, [(5, 1)])  # the SCARA loads WP2, the 6-axis WP1
    assert env.occupancy == (WP1, WP2, 0)
    for robot in (0, 1):  # either robot alone takes a piece of each type through
        for path in ([1, 2, 3, 4], [5, 6, 7, 8]):
            env.reset()
            for move in path:
                _, _, _, _, info = env.step((move, 0) if robot == 0 else (0, move))
            assert env.delivered in ((1, 0), (0, 1))
            assert info["delivered_by_robot"][robot] == 1


def test_split_loading_each_robot_loads_only_its_own_buffer():
    env = RobotCellEnv(split_loading=True)
    play(env, [(5, 1)])  # neither reaches that buffer: nothing moves
    assert env.occupancy == (0, 0, 0)
    play(env, [(1, 5)])
    assert env.occupancy == (WP1, WP2, 0)
    # the rest of the route is shared: the SCARA takes the WP2 on, the 6-axis the WP1
    _, _, _, _, info = play(
        env, [(6, 0), (0, 2), (7, 3), (8, 4)], occupancy=(0, WP2, 0)
    )
    assert env.delivered == (0, 1)
    t = cell_rules.cell_tables(split_loading=True)
    moved = t.moved.reshape(t.n_states, 10, 10, 2)
    assert not moved[:, 5, :, 0].any() and not moved[:, :, 1, 1].any()
    assert moved[:, 1, :, 0].any() and moved[:, :, 5, 1].any()
    # neither robot alone can finish: the other's type never enters
    for robot, missing in ((0, WP2), (1, WP1)):
        env.reset()
        for a in range(1, 9):
            env.step((a, 0) if robot == 0 else (0, a))
            assert missing not in env.occupancy


def test_conflict_on_a_shared_station_serves_the_scara():
    env = RobotCellEnv()
    play(env, [(2, 5)], occupancy=(WP1, 0, 0))  # both feasible, both want S2
    assert env.occupancy == (0, WP1, 0)
    play(env, [(5, 2)], occupancy=(WP1, 0, 0))  # now the SCARA's load wins
    assert env.occupancy == (WP1, WP2, 0)
    play(env, [(7, 1)], occupancy=(0, 0, WP2))  # both want S1
    assert env.occupancy == (WP2, 0, 0)
    play(env, [(2, 2)], occupancy=(WP1, 0, 0))  # the same move twice: done once
    assert env.occupancy == (0, WP1, 0)
    _, _, _, _, info = play(env, [(8, 4)], occupancy=(WP2, 0, WP1))  # disjoint
    assert env.occupancy == (0, 0, 0) and env.delivered == (1, 1)
    assert list(info["delivered_by_robot"]) == [1, 1]
    play(env, [(4, 3)], occupancy=(0, WP1, WP1))  # S3 is taken at the step's start
    assert env.occupancy == (0, WP1, 0)


# ---------------------------------------------------------------- finite order
def test_finite_order_never_loads_beyond_the_target():
    env = RobotCellEnv(finite_order=True)
    play(env, [(1, 5)], delivered=(19, 20))  # one WP1 left, no WP2
    assert env.occupancy == (WP1, 0, 0)
    last = [(1, 0), (2, 0), (3, 0), (1, 5)]  # the last WP1 goes in and on to S3
    play(env, last, delivered=(19, 20))
    assert env.occupancy == (0, 0, WP1)  # nothing is left to load
    env = RobotCellEnv()  # the default feeder never runs empty
    play(env, last, delivered=(19, 20))
    assert env.occupancy == (WP1, WP2, WP1)
    # exhaustively: from every reachable state, no joint move loads a surplus piece
    t = cell_rules.cell_tables(finite_order=True)
    reached = np.flatnonzero(reachable_states(t))
    cells = np.array([decode_occupancy(o) for o in range(27)])[t.occupancy[reached]]
    in_cell = np.stack([(cells == WP1).sum(1), (cells == WP2).sum(1)], -1)
    loaded = t.loaded.reshape(t.n_states, 100, 2)[reached]
    total = t.delivered[reached][:, None] + in_cell[:, None] + loaded
    assert total.max() <= t.target
    assert not t.surplus.reshape(t.n_states, 100, 2)[reached].any()


def test_finite_order_episode_has_no_surplus():
    env = RobotCellEnv(finite_order=True, start="random")
    controller = RuleBasedController()
    for seed in range(5):
        obs, info = env.reset(seed=seed)
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(controller(obs))
            assert (info["loaded"] <= 20).all() and not info["surplus"].any()
            done = terminated or truncated
        assert list(info["delivered"]) == [20, 20] and list(info["loaded"]) == [20, 20]


# ---------------------------------------------------------------- random starts
def test_random_start_is_seeded_in_range_never_complete_and_empty():
    env = RobotCellEnv(start="random")
    first = [env.reset(seed=s)[1]["delivered"].tolist() for s in range(50)]
    again = [env.reset(seed=s)[1]["delivered"].tolist() for s in range(50)]
    assert first == again and len({tuple(d) for d in first}) > 40
    env.reset(seed=0)
    starts = []
    for _ in range(2000):
        obs, info = env.reset()
        assert env.occupancy == (0, 0, 0) and obs[:27].argmax() == 0
        np.testing.assert_allclose(obs[27:], info["delivered"] / 20)
        assert list(info["loaded"]) == list(info["delivered"])
        starts.append(env.delivered)
    d = np.array(starts)
    assert d.min() == 0 and d.max() == 20 and not (d == 20).all(axis=1).any()
    assert (d[:, 0] == 20).any() and (d[:, 1] == 20).any()  # one type done is possible
    # an explicit reset option wins over the random start
    env.reset(options={"delivered": (3, 4)})
    assert env.delivered == (3, 4)
    # the default start is the empty cell with nothing delivered
    assert RobotCellEnv().reset(seed=1)[1]["delivered"].tolist() == [0, 0]


def test_bad_start_is_rejected_clearly():
    with pytest.raises(ValueError, match=r"start must be one of \('empty', 'random'\)"):
        RobotCellEnv(start="full")


def test_vector_env_random_starts_on_reset_and_autoreset():
    def run(seed):
        envs = make_robot_cell_vec(8, seed=seed, start="random", max_episode_steps=30)
        obs, _ = envs.reset(seed=seed)
        starts = [obs.copy()]
        done = np.zeros(8, bool)
        for _ in range(200):
            obs, reward, term, trunc, info = envs.step(RuleBasedController()(obs))
            if done.any():  # the autoreset step: a fresh random start
                assert (obs[done, 0] == 1).all() and (reward[done] == 0).all()
                assert (info["steps"][done] == 0).all()
                assert not ((obs[done, 27:] == 1).all(axis=1)).any()
                starts.append(obs[done].copy())
            done = term | trunc
        return np.concatenate(starts)

    starts = run(0)
    np.testing.assert_array_equal(starts, run(0))
    assert len(starts) > 16 and len({tuple(s) for s in starts[:, 27:]}) > 10
    assert not np.array_equal(starts[:8], run(1)[:8])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 9), st.integers(0, 9)), max_size=120))
def test_invariants_over_random_action_sequences(actions):
    env = RobotCellEnv(max_episode_steps=60)
    obs, info = env.reset(seed=0)
    last = np.zeros(2)
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        occ = env.occupancy
        assert all(c in (0, 1, 2) for c in occ)
        wip = np.array([occ.count(WP1), occ.count(WP2)])
        np.testing.assert_array_equal(
            info["loaded"], wip + info["delivered"] + info["surplus"]
        )
        assert (info["delivered"] >= last).all() and (info["delivered"] <= 20).all()
        assert info["delivered_by_robot"].sum() == info["delivered"].sum()
        last = info["delivered"]
        assert obs.dtype == np.float32 and env.observation_space.contains(obs)
        assert obs[:27].sum() == 1 and set(np.unique(obs[:27])) <= {0.0, 1.0}
        assert cell_rules.encode_occupancy(occ) == int(obs[:27].argmax())
        np.testing.assert_allclose(obs[27:], info["delivered"] / 20)
        assert info["locked"] == (occ in LOCKED_OCCUPANCIES)
        if terminated or truncated:
            obs, info = env.reset()
            last = np.zeros(2)


def test_same_seed_same_trajectory():
    def trajectory(seed):
        env, ctrl = RobotCellEnv(), RandomController(seed)
        obs, _ = env.reset(seed=seed)
        out = []
        for _ in range(200):
            obs, r, te, tr, _ = env.step(ctrl(obs))
            out.append((obs.tobytes(), r, te, tr))
            if te or tr:
                obs, _ = env.reset()
        return out

    assert trajectory(3) == trajectory(3)
    assert trajectory(3) != trajectory(4)


# ---------------------------------------------------------------- vector env
@pytest.mark.parametrize("shared", [True, False])
def test_vector_env_equals_single_envs_with_next_step_autoreset(shared):
    n, rng = 6, np.random.default_rng(1)
    envs = make_robot_cell_vec(n, seed=0, max_episode_steps=25, shared_reward=shared)
    singles = [
        RobotCellEnv(max_episode_steps=25, shared_reward=shared) for _ in range(n)
    ]
    obs = np.stack([e.reset(seed=0)[0] for e in singles])
    vobs, _ = envs.reset(seed=0)
    np.testing.assert_array_equal(vobs, obs)
    done = np.zeros(n, bool)
    ends = 0
    keys = ("reward_per_robot", "delivered", "delivered_by_robot", "locked", "steps")
    for _ in range(300):
        # mostly the rule-based controller's moves, some random: long and short episodes
        actions = np.where(rng.random((n, 1)) < 0.8, RuleBasedController()(obs), 0)
        actions = np.where(
            rng.random((n, 1)) < 0.1, rng.integers(0, 10, (n, 2)), actions
        )
        vobs, vrew, vterm, vtrunc, vinfo = envs.step(actions)
        for k, env in enumerate(singles):
            if done[k]:
                o, info = env.reset()
                r, te, tr = 0.0, False, False
            else:
                o, r, te, tr, info = env.step(actions[k])
            np.testing.assert_array_equal(vobs[k], o)
            assert vrew[k] == pytest.approx(r, abs=1e-4)
            assert (vterm[k], vtrunc[k]) == (te, tr)
            for key in keys:
                np.testing.assert_allclose(vinfo[key][k], info[key], atol=1e-4)
            obs[k] = o
        done = vterm | vtrunc
        ends += done.sum()
    assert ends > n  # episodes ended and cells were reset along the way
    assert vobs.dtype == np.float32 and vrew.dtype == np.float32
    assert vinfo["reward_per_robot"].shape == (n, 2) and vinfo["locked"].shape == (n,)


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "action", [(10, 0), (0, -1), (1.5, 0), (1, 2, 3), 3, "ab", None]
)
def test_bad_action_is_rejected_clearly(action):
    env = gym.make(ENV_ID)
    env.reset()
    with pytest.raises(ValueError, match=r"two integers in \[0, 10\)"):
        env.step(action)


@pytest.mark.parametrize(
    "actions",
    [np.zeros((3, 2)), np.zeros((4, 2), int), np.full((3, 2), 10), np.zeros(3, int)],
)
def test_bad_vector_action_is_rejected_clearly(actions):
    envs = make_robot_cell_vec(3, seed=0)
    with pytest.raises(ValueError, match="actions must"):
        envs.step(actions)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"target": 0}, "target must be an integer"),
        ({"step_reward": "x"}, "step_reward must be a finite number"),
        ({"locked_reward": float("nan")}, "locked_reward must be a finite number"),
        ({"unequal_fraction": 2}, "unequal_fraction must be in"),
        ({"max_episode_steps": 0}, "max_episode_steps must be"),
        ({"render_mode": "human"}, "render_mode must be one of"),
    ],
)
def test_bad_arguments_are_rejected_clearly(kwargs, message):
    with pytest.raises(ValueError, match=message):
        RobotCellEnv(**kwargs)


def test_bad_reset_options_are_rejected_clearly():
    env = RobotCellEnv()
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"occupation": (0, 0, 0)})
    with pytest.raises(ValueError, match="cannot start in a finished cell"):
        env.reset(options={"occupancy": LOCKED_OCCUPANCIES[0]})
    with pytest.raises(ValueError, match="occupancy must be three values"):
        env.reset(options={"occupancy": (0, 3, 0)})
    with pytest.raises(ValueError, match="num_envs must be"):
        RobotCellVectorEnv(num_envs=0)


# ---------------------------------------------------------------- references
def test_optimal_task_time_is_exact_and_replays():
    plan = optimal_plan()
    assert optimal_task_time() == len(plan) == 83
    env = RobotCellEnv()
    _, _, terminated, _, info = play(env, plan)
    assert terminated and list(info["delivered"]) == [20, 20] and info["steps"] == 83
    # every piece makes 6 station touches (load 1, two moves 2 each, unload 1),
    # and a step serves at most one move per station: at least 240 / 3 steps
    assert len(plan) >= 40 * 6 // 3
    for kwargs in ({"split_loading": True}, {"finite_order": True}):
        assert optimal_task_time(cell_rules.cell_tables(**kwargs)) == 83


def test_optimum_of_a_smaller_cell():
    # one of each, 8 moves in all: the two pieces overlap, two moves per step
    # from the second step on (e.g. WP2 enters S2, then WP1 enters S1 while
    # the WP2 moves on to S3), so 6 steps, not 8
    plan = optimal_plan(cell_rules.cell_tables(target=1))
    assert len(plan) == 6
    env = RobotCellEnv(target=1)
    _, reward, terminated, _, info = play(env, plan)
    assert terminated and list(info["delivered"]) == [1, 1]


def test_references_order_random_rule_based_optimal():
    rule = run_episode(RobotCellEnv(), RuleBasedController())
    assert rule["delivered"] == [20, 20] and not rule["locked"]
    assert rule["task_time"] == 86 and optimal_task_time() == 83
    random = evaluate(RandomController(0), 200, seed=0)
    assert len(random["task_time"]) == 200 and not random["success"].any()
    assert random["locked"].mean() > 0.9


def test_rule_based_controller_finishes_from_every_start():
    # every delivered count (the random starts), never locking, no surplus
    controller = RuleBasedController()
    for d1 in range(21):
        for d2 in range(21):
            if d1 == d2 == 20:
                continue
            env = RobotCellEnv(finite_order=True)
            obs, _ = env.reset(options={"delivered": (d1, d2)})
            done = False
            while not done:
                obs, _, terminated, truncated, info = env.step(controller(obs))
                done = terminated or truncated
            assert terminated and not info["locked"], (d1, d2)
            assert list(info["delivered"]) == [20, 20]
    batch = controller(np.stack([obs, obs]))
    assert batch.shape == (2, 2) and batch.dtype.kind == "i"


# ---------------------------------------------------------------- rendering, bench
def test_renderings_show_the_cell():
    env = RobotCellEnv(render_mode="ansi")
    play(env, LOCK_PATHS[(WP1, WP2, WP2)])
    text = env.render()
    assert "LOCKED" in text and "[S2 WP2]" in text
    env = RobotCellEnv(render_mode="rgb_array")
    env.reset()
    frame = env.render()
    assert frame.shape == (270, 480, 3) and frame.dtype == np.uint8
    env.step((1, 5))
    assert not np.array_equal(env.render(), frame)  # the pieces appear


def test_animate_episode_makes_inline_html():
    from gmrl_lite.envs.render import animate_episode

    env = RobotCellEnv(render_mode="rgb_array")
    frames = run_episode(env, RuleBasedController(), render=False)["frames"]
    assert frames == []
    env.reset()
    html = animate_episode([env.render(), env.render()])
    assert "<script" in html.data
    with pytest.raises(ValueError, match="at least one"):
        animate_episode([])


def test_bench_prints_a_table_and_the_ratio(capsys):
    from gmrl_lite.bench import env as bench

    assert bench.main(["--repeats", "1", "--steps", "200"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert "CartPole-v1" in lines[0] and any(" 1024 " in line for line in lines)
    assert lines[-1].startswith("robot_cell_vs_cartpole=")
    assert float(lines[-1].split("=")[1]) > 0
