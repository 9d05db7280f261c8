"""The robot cell: API conformance, every reward, locks, invariants, vector = single."""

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
    make_robot_cell_vec,
    robot_cell,
)
from gmrl_lite.envs.controllers import (
    RandomController,
    RuleBasedController,
    evaluate,
    facing,
    run_episode,
)
from gmrl_lite.envs.optimal import optimal_plan, optimal_task_time, reachable_states
from gmrl_lite.envs.robot_cell import LOCKED_OCCUPANCIES, WP1, WP2, decode_occupancy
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
    (WP1, WP1, WP2): [(1, 5), (2, 0), (1, 0)],  # WP1 into S2, another WP1 into S1
    (WP1, WP2, WP2): [(1, 5), (0, 6), (0, 5)],  # WP2 into S2, another WP2 into S3
}


@pytest.mark.parametrize("locked", LOCKED_OCCUPANCIES)
def test_both_locked_states_are_reached_and_end_with_minus_100(locked):
    env = RobotCellEnv()
    obs, reward, terminated, truncated, info = play(env, LOCK_PATHS[locked])
    assert env.occupancy == locked
    assert terminated and not truncated and info["locked"]
    assert reward == pytest.approx(STEP - 100)
    with pytest.raises(gym.error.ResetNeeded):
        env.step((0, 0))


def test_exactly_two_locked_states_and_they_are_reachable():
    t = robot_cell.cell_tables()
    locked = {decode_occupancy(o) for o in np.unique(t.occupancy[t.locked])}
    assert locked == set(LOCKED_OCCUPANCIES)
    for occ in range(27):  # a state is locked iff no move changes anything
        moves = t.moved.reshape(t.n_states, 100, 2)[occ].any()
        assert moves != (decode_occupancy(occ) in LOCKED_OCCUPANCIES)
    reached = reachable_states(t) & t.locked
    assert {decode_occupancy(o) for o in np.unique(t.occupancy[reached])} == locked


def test_facing_pieces_are_exactly_the_dead_ends():
    # occupancies from which the cell can be emptied again (and so go on forever)
    step = robot_cell.step_occupancy
    nxt = {
        o: {
            robot_cell.encode_occupancy(step(decode_occupancy(o), a // 10, a % 10)[0])
            for a in range(100)
        }
        for o in range(27)
    }
    live = {0}
    while grown := {o for o in range(27) if nxt[o] & live} - live:
        live |= grown
    dead = {decode_occupancy(o) for o in set(range(27)) - live}
    assert dead == {c for c in map(decode_occupancy, range(27)) if facing(c)}
    assert len(dead) == 7 and set(LOCKED_OCCUPANCIES) <= dead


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
def test_reach_each_robot_loads_only_its_own_buffer():
    env = RobotCellEnv()
    play(env, [(5, 1)])
    assert env.occupancy == (0, 0, 0)
    play(env, [(1, 5)])
    assert env.occupancy == (WP1, 0, WP2)


def test_conflict_on_a_shared_station_serves_the_scara():
    env = RobotCellEnv()
    _, _, _, _, info = play(env, [(4, 3)], occupancy=(0, WP1, WP1))  # both touch S3
    assert env.occupancy == (0, WP1, 0) and list(info["delivered_by_robot"]) == [1, 0]
    play(env, [(2, 2)], occupancy=(WP1, 0, 0))  # the same move twice: done once
    assert env.occupancy == (0, WP1, 0)
    play(env, [(8, 4)], occupancy=(WP2, 0, WP1))  # disjoint stations: both move
    assert env.occupancy == (0, 0, 0) and env.delivered == (1, 1)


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
        assert robot_cell.encode_occupancy(occ) == int(obs[:27].argmax())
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
    assert optimal_task_time() == len(plan) == 84
    env = RobotCellEnv()
    _, _, terminated, _, info = play(env, plan)
    assert terminated and list(info["delivered"]) == [20, 20] and info["steps"] == 84
    # S2 is touched twice by every piece and by at most one move per step
    assert len(plan) >= 2 * 40


def test_optimum_of_a_smaller_cell():
    # one of each: a WP2 may never stand right of a WP1, so the two pieces pass
    # through one after the other, 4 moves each
    assert optimal_task_time(robot_cell.cell_tables(target=1)) == 8


def test_references_order_random_rule_based_optimal():
    rule = run_episode(RobotCellEnv(), RuleBasedController())
    assert rule["delivered"] == [20, 20] and not rule["locked"]
    assert optimal_task_time() <= rule["task_time"] < 1000
    random = evaluate(RandomController(0), 200, seed=0)
    assert len(random["task_time"]) == 200 and not random["success"].any()
    assert random["locked"].mean() > 0.9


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
