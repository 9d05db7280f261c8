"""`python -m gmrl_lite bench ppo [--quick]`: our PPO against Stable-Baselines3's.

Both get the same hyperparameters (``PRESETS["sb3-cartpole"]``: rl-zoo's
``CartPole-v1``; ``PRESETS["sb3-mujoco"]``: its MuJoCo defaults, normalised,
on InvertedDoublePendulum), run interleaved (ours, SB3, our M-WGM) per seed in
one process and torch thread.  Per set: the median ratio of steps per second,
the final evaluation returns (deterministic, 10 episodes) with a one-sided
Mann-Whitney test of "ours is worse", and GM's overhead ``1 - sps_mwgm /
sps_wogm``.  SB3 resets a finished sub-env in the same step (Gymnasium 1.x:
the next).  Last line: ``ppo_sps_vs_sb3=<the smaller set ratio>``.

``--sets halfcheetah --steps 1000000 --seeds 3 --out data/halfcheetah_sb3``
places our baseline's level on the paper's largest claimed gain (issue 20):
with ``--out`` every finished seed is a row of ``OUT/results.csv`` (written
atomically, with ``OUT/PROVENANCE.json``), and a rerun skips the seeds that
are there, so hours of runs can go on over sessions.
"""

from __future__ import annotations

import argparse
import statistics
import time
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from gmrl_lite import ppo

if TYPE_CHECKING:
    import pandas as pd

say = partial(print, flush=True)  # a line per run as it ends, also into a pipe
SETS = {
    "cartpole": ("CartPole-v1", "sb3-cartpole"),
    "mujoco": ("InvertedDoublePendulum-v5", "sb3-mujoco"),
    "halfcheetah": ("HalfCheetah-v5", "sb3-mujoco"),  # only when asked for
}
IMPLEMENTATIONS = ("ours", "sb3", "ours m-wgm")  # with --out: a row each, per seed
NAMES = dict(
    zip(IMPLEMENTATIONS, ("our PPO", "SB3's PPO", "our PPO, M-WGM"), strict=True)
)


def sb3_kwargs(cfg: ppo.Config) -> dict[str, Any]:
    """SB3 PPO arguments equal to a gmrl_lite Config (schedules included)."""
    from torch import nn

    def schedule(value: float, on: bool) -> Any:
        return (lambda progress: progress * value) if on else value

    net = [cfg.hidden, cfg.hidden]  # our Agent: two hidden layers, orthogonal init
    policy = dict(net_arch=dict(pi=net, vf=net), activation_fn=nn.Tanh)
    return dict(
        n_steps=cfg.num_steps,
        batch_size=cfg.minibatch_size,
        n_epochs=cfg.update_epochs,
        gamma=cfg.gamma,
        gae_lambda=cfg.gae_lambda,
        learning_rate=schedule(cfg.learning_rate, cfg.anneal_lr),
        clip_range=schedule(cfg.clip_coef, cfg.anneal_clip),
        clip_range_vf=cfg.clip_coef if cfg.clip_vloss else None,
        ent_coef=cfg.ent_coef,
        vf_coef=cfg.vf_coef,
        max_grad_norm=cfg.max_grad_norm,
        normalize_advantage=cfg.norm_adv,
        policy_kwargs=policy,
    )


def run_sb3(cfg: ppo.Config, episodes: int = 10) -> tuple[float, float]:
    """Train SB3's PPO with `cfg`'s hyperparameters: (sps, final eval return)."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import VecNormalize

    env = make_vec_env(cfg.env_id, n_envs=cfg.num_envs, seed=cfg.seed)
    if cfg.norm_obs or cfg.norm_reward:  # the same names in SB3 and our Config
        keys = ("norm_obs", "norm_reward", "clip_obs", "gamma")  # clip_reward: 10
        env = VecNormalize(env, **{k: getattr(cfg, k) for k in keys})
    model = PPO("MlpPolicy", env, seed=cfg.seed, device="cpu", **sb3_kwargs(cfg))
    model.set_logger(Logger(None, []))  # no output: SB3 would make a /tmp folder
    start = time.perf_counter()
    model.learn(cfg.total_timesteps)
    sps = model.num_timesteps / (time.perf_counter() - start)
    eval_env = make_vec_env(cfg.env_id, n_envs=1, seed=10_000 + cfg.seed)
    if isinstance(env, VecNormalize):  # frozen normalisation
        eval_env = VecNormalize(eval_env, training=False, norm_reward=False)
        eval_env.obs_rms = env.obs_rms
    returns, _ = evaluate_policy(model, eval_env, episodes, return_episode_rewards=True)
    return sps, float(np.mean(returns))


def run_ours(cfg: ppo.Config) -> tuple[float, float]:
    """Train our PPO: (sps, final eval return)."""
    s = ppo.run(cfg)
    return s["sps"], s["final_eval_return"]


def compare(name: str, seeds: int, steps: int, out: Path | None = None) -> float:
    """One set: a line per seed, then the summary line; returns the sps ratio.
    With `out`, each seed's results are kept in OUT/results.csv as they end."""
    import pandas as pd
    from scipy.stats import mannwhitneyu

    from gmrl_lite.config import provenance, write_json, write_table

    env_id, preset = SETS[name]
    base = dict(env_id=env_id, preset=preset, total_timesteps=steps, eval_every=0)
    table = out / "results.csv" if out else None
    rows = pd.read_csv(table).to_dict("records") if table and table.exists() else []
    runs = []
    for seed in range(1, seeds + 1):
        kept = [
            r for r in rows if (r["set"], r["seed"], r["steps"]) == (name, seed, steps)
        ]
        if len(kept) == len(IMPLEMENTATIONS):
            by = {r["implementation"]: (r["sps"], r["final_eval_return"]) for r in kept}
            runs.append(tuple(by[k] for k in IMPLEMENTATIONS))
        else:
            wogm, mwgm = (
                ppo.make_config(method=m, seed=seed, **base) for m in ("wogm", "m-wgm")
            )
            runs.append((run_ours(wogm), run_sb3(wogm), run_ours(mwgm)))
        (ours, r), (sb3, r3), (gm, _) = runs[-1]
        say(
            f"{name} seed {seed}: ours {ours:.0f} sps, return {r:.1f}; "
            f"sb3 {sb3:.0f} sps, return {r3:.1f}; m-wgm {gm:.0f} sps"
        )
        if table and not kept:
            for k, (sps, ret) in zip(IMPLEMENTATIONS, runs[-1], strict=True):
                rows.append(
                    dict(
                        set=name,
                        env_id=env_id,
                        seed=seed,
                        steps=steps,
                        preset=preset,
                        implementation=k,
                        sps=sps,
                        final_eval_return=ret,
                    )
                )
            write_table(table, pd.DataFrame(rows))
            write_json(out / "PROVENANCE.json", provenance())
    ratio = statistics.median(ours[0] / sb3[0] for ours, sb3, _ in runs)
    overhead = statistics.median(1 - gm[0] / ours[0] for ours, _, gm in runs)
    ours, sb3 = ([run[k][1] for run in runs] for k in (0, 1))
    same = len(set(ours + sb3)) == 1
    p = 1.0 if same else float(mannwhitneyu(ours, sb3, alternative="less").pvalue)
    say(
        f"{name}: ppo_sps_vs_sb3 {ratio:.2f} (median of {seeds}), return ours "
        f"{np.mean(ours):.1f} vs sb3 {np.mean(sb3):.1f} (p ours worse {p:.3f}: "
        f"{'no worse' if p >= 0.05 else 'WORSE'}), gm_overhead {overhead:+.1%}"
    )
    return ratio


def level_table(
    results: pd.DataFrame, metric: str = "final_eval_return"
) -> pd.DataFrame:
    """Where our PPO stands beside SB3's (issue 20), from an ``--out``
    results table: per implementation the seeds, the mean final evaluation
    return [95 % bootstrap CI], and its difference to SB3's [CI] with the
    side the CI favours: a side only from the 3 seeds the issue plans on each
    (a bootstrap over two seeds has almost no resamples), no CI from one."""
    import pandas as pd

    from gmrl_lite.results import ONE_SEED, _ci, _one_seed
    from gmrl_lite.stats import bootstrap_ci, difference_ci, verdict

    def figure(point: float, low: float, high: float, n: int) -> str:
        return _ci(point, low, high) if n > 1 else _one_seed(point)

    side = {"reproduced": "higher than SB3's", "contradicted": "lower than SB3's"}
    of = {k: g[metric].to_numpy(float) for k, g in results.groupby("implementation")}
    rows = []
    for name in (k for k in IMPLEMENTATIONS if k in of):
        x, sb3, n = of[name], of.get("sb3", np.array([])), len(of[name])
        row = [NAMES[name], n, figure(x.mean(), *bootstrap_ci(x, "mean"), n), "–", "–"]
        if name != "sb3" and len(sb3):
            (low, high), both = difference_ci(x, sb3), min(n, len(sb3))
            row[3] = figure(x.mean() - sb3.mean(), low, high, both)
            if both >= 3:
                row[4] = side.get(verdict(low, high), "no difference shown")
            else:
                row[4] = ONE_SEED[1] if both == 1 else "under 3 seeds: no verdict"
        rows.append(row)
    columns = ["implementation", "seeds", "final evaluation return", "− SB3's", "side"]
    return pd.DataFrame(rows, columns=columns)


def main(argv: list[str] | None = None) -> int:
    """Print a line per run and per set, then the ratio line; returns 0."""
    p = argparse.ArgumentParser(prog="python -m gmrl_lite bench ppo")
    p.add_argument("--seeds", type=int, default=5, help="seeds per set")
    p.add_argument("--steps", type=int, default=100_000, help="steps per run")
    p.add_argument("--sets", nargs="+", default=["cartpole", "mujoco"], choices=SETS)
    p.add_argument("--out", type=Path, help="keep each seed's results in OUT/")
    p.add_argument("--quick", action="store_true", help="4096 steps (smoke test)")
    args = p.parse_args(argv)
    if min(args.seeds, args.steps) < 1:
        p.error("--seeds and --steps must be >= 1")
    torch.set_num_threads(1)
    steps = 4096 if args.quick else args.steps
    ratio = min(compare(s, args.seeds, steps, args.out) for s in args.sets)
    print(f"ppo_sps_vs_sb3={ratio:.2f}")
    return 0
