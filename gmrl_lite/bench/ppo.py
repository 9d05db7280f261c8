"""Side by side: gmrl_lite's PPO against Stable-Baselines3's, same hyperparameters.

    python -m gmrl_lite bench ppo                 # CartPole (rl-zoo) + IDP (rl-zoo MuJoCo defaults)
    python -m gmrl_lite bench ppo --quick         # a tiny smoke version (CI)

Two hyperparameter sets, each given to both libraries with the same numbers
(``PRESETS["sb3-cartpole"]`` = rl-zoo's ``CartPole-v1``; ``PRESETS["sb3-mujoco"]``
= rl-zoo's MuJoCo defaults, ``normalize: true``), on ``--seeds`` seeds each:

* steps per second, wall clock, whole ``learn()``/``train`` (rollout + update),
  one process, one torch thread, runs interleaved (ours, SB3, ours, ...) so
  that machine noise hits both; the ratio is the median over seeds;
* final evaluation return (deterministic policy, 10 episodes, frozen
  normalisation), with a one-sided Mann-Whitney test of "ours is worse";
* on CartPole, the number of our seeds (of ``--cartpole-seeds``) whose
  evaluation return reaches 475 within 100k steps (evaluated every 10k);
* GM's end-to-end overhead: our M-WGM (no global clipping) against our WOGM
  (global clipping), same set and seeds, ``1 - sps_mwgm / sps_wogm``.

SB3 differences that remain: it resets a finished sub-env in the same step
(its own VecEnv API) where Gymnasium 1.x resets on the next step; our
CartPole uses Gymnasium's native numpy vector env, SB3 its DummyVecEnv of 8
CartPoles (on IDP both step one MuJoCo env from Python).  The last line is
``ppo_sps_vs_sb3=<ratio>``, the smaller of the two sets' median ratios.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from typing import Any

import numpy as np
import torch

from gmrl_lite import ppo

SETS = {
    "cartpole": ("CartPole-v1", "sb3-cartpole", 100_000),
    "mujoco": ("InvertedDoublePendulum-v5", "sb3-mujoco", 100_000),
}


def sb3_kwargs(cfg: ppo.Config) -> dict[str, Any]:
    """SB3 PPO arguments equal to a gmrl_lite Config (schedules included)."""
    from torch import nn

    def schedule(value: float, on: bool):
        return (lambda progress: progress * value) if on else value

    net = [cfg.hidden] * cfg.layers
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
        target_kl=cfg.target_kl,
        policy_kwargs=dict(
            net_arch=dict(pi=net, vf=net),
            activation_fn=nn.Tanh,
            ortho_init=cfg.ortho_init,
            log_std_init=cfg.log_std_init,
        ),
    )


def run_sb3(cfg: ppo.Config, eval_episodes: int = 10) -> tuple[float, float]:
    """Train SB3's PPO with `cfg`'s hyperparameters: (sps, final eval return)."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import VecNormalize

    env = make_vec_env(cfg.env_id, n_envs=cfg.num_envs, seed=cfg.seed)
    norm = dict(norm_obs=cfg.norm_obs, norm_reward=cfg.norm_reward, gamma=cfg.gamma)
    if cfg.norm_obs or cfg.norm_reward:
        env = VecNormalize(
            env, clip_obs=cfg.clip_obs, clip_reward=cfg.clip_reward, **norm
        )
    model = PPO("MlpPolicy", env, seed=cfg.seed, device="cpu", **sb3_kwargs(cfg))
    model.set_logger(Logger(None, []))  # no output: SB3 would make a /tmp folder
    start = time.perf_counter()
    model.learn(cfg.total_timesteps)
    sps = model.num_timesteps / (time.perf_counter() - start)
    eval_env = make_vec_env(cfg.env_id, n_envs=1, seed=10_000 + cfg.seed)
    if isinstance(env, VecNormalize):
        eval_env = VecNormalize(eval_env, training=False, norm_reward=False)
        eval_env.obs_rms = env.obs_rms
    returns, _ = evaluate_policy(
        model,
        eval_env,
        n_eval_episodes=eval_episodes,
        deterministic=True,
        return_episode_rewards=True,
    )
    return sps, float(np.mean(returns))


def run_ours(cfg: ppo.Config) -> tuple[float, float]:
    """Train our PPO: (sps, final eval return)."""
    s = ppo.run(cfg)
    return s["sps"], s["final_eval_return"]


def compare(name: str, seeds: int, steps: int) -> dict[str, Any]:
    """Ours (WOGM), SB3 and our M-WGM on each seed of one set, interleaved;
    the median sps ratio, GM's overhead and the Mann-Whitney test."""
    from scipy.stats import mannwhitneyu

    env_id, preset, _ = SETS[name]
    runs = []
    for seed in range(1, seeds + 1):
        base = dict(
            env_id=env_id, preset=preset, seed=seed, total_timesteps=steps, eval_every=0
        )
        results = {
            "ours": run_ours(ppo.make_config(method="wogm", **base)),
            "sb3": run_sb3(ppo.make_config(method="wogm", **base)),
            "m-wgm": run_ours(ppo.make_config(method="m-wgm", **base)),
        }
        runs.append(
            {
                "seed": seed,
                **{f"{k}_sps": v[0] for k, v in results.items()},
                **{f"{k}_return": v[1] for k, v in results.items()},
            }
        )
        (s, r), (s3, r3), (sg, _) = results.values()
        print(
            f"{name} seed {seed}: ours {s:.0f} sps, return {r:.1f}; "
            f"sb3 {s3:.0f} sps, return {r3:.1f}; m-wgm {sg:.0f} sps",
            flush=True,
        )
    ours, sb3 = [r["ours_return"] for r in runs], [r["sb3_return"] for r in runs]
    same = len(set(ours + sb3)) == 1
    p = 1.0 if same else float(mannwhitneyu(ours, sb3, alternative="less").pvalue)
    return {
        "env_id": env_id,
        "preset": preset,
        "steps": steps,
        "sps_ratio_median": statistics.median(
            r["ours_sps"] / r["sb3_sps"] for r in runs
        ),
        "gm_overhead_median": statistics.median(
            1 - r["m-wgm_sps"] / r["ours_sps"] for r in runs
        ),
        "ours_return_mean": float(np.mean(ours)),
        "sb3_return_mean": float(np.mean(sb3)),
        "p_ours_worse": p,
        "no_worse": p >= 0.05,
        "runs": runs,
    }


def main(argv: list[str] | None = None) -> int:
    """Print a line per run and per set, then the ratio line; returns 0."""
    p = argparse.ArgumentParser(
        prog="python -m gmrl_lite bench ppo", description=__doc__.split("\n\n")[0]
    )
    p.add_argument(
        "--seeds", type=int, default=5, help="seeds per library and set (>= 1)"
    )
    p.add_argument(
        "--cartpole-seeds", type=int, default=10, help="our seeds for the 475 criterion"
    )
    p.add_argument("--cartpole-steps", type=int, default=SETS["cartpole"][2])
    p.add_argument("--mujoco-steps", type=int, default=SETS["mujoco"][2])
    p.add_argument(
        "--sets", default="cartpole,mujoco", help="comma list of cartpole, mujoco"
    )
    p.add_argument("--quick", action="store_true", help="tiny budgets (smoke test)")
    p.add_argument(
        "--json", default=None, help="also write the figures to this JSON file"
    )
    args = p.parse_args(argv)
    sets = [s for s in args.sets.split(",") if s]
    if not sets or not set(sets) <= set(SETS):
        p.error(f"--sets must name some of {list(SETS)}, got {args.sets!r}")
    if args.seeds < 1 or args.cartpole_seeds < 0:
        p.error("--seeds must be >= 1 and --cartpole-seeds >= 0")
    if args.quick:
        args.cartpole_steps, args.mujoco_steps = 4096, 4096
        args.cartpole_seeds = min(args.cartpole_seeds, 1)
    torch.set_num_threads(1)
    steps = {"cartpole": args.cartpole_steps, "mujoco": args.mujoco_steps}
    report: dict[str, Any] = {"seeds": args.seeds, "sets": {}}
    for name in sets:
        e = report["sets"][name] = compare(name, args.seeds, steps[name])
        print(
            f"{name}: ppo_sps_vs_sb3 {e['sps_ratio_median']:.2f} (median of {args.seeds}), "
            f"return ours {e['ours_return_mean']:.1f} vs sb3 {e['sb3_return_mean']:.1f} "
            f"(p ours worse {e['p_ours_worse']:.3f}: {'no worse' if e['no_worse'] else 'WORSE'}), "
            f"gm_overhead {e['gm_overhead_median']:+.1%}",
            flush=True,
        )
    if "cartpole" in sets and args.cartpole_seeds:
        finals, reached = [], 0
        for seed in range(1, args.cartpole_seeds + 1):
            s = ppo.run(
                ppo.make_config(
                    env_id="CartPole-v1",
                    preset="sb3-cartpole",
                    method="wogm",
                    seed=seed,
                    total_timesteps=min(args.cartpole_steps, 100_000),
                    eval_every=10_000,
                )
            )
            reached += any(
                e["eval_return"] >= 475
                for e in s["evals"]
                if e["global_step"] <= 100_000
            )
            finals.append(s["final_eval_return"])
        report["cartpole_475"] = {
            "reached": reached,
            "of": args.cartpole_seeds,
            "final_eval_returns": finals,
        }
        print(
            f"cartpole: eval return >= 475 within 100k steps in {reached} of {args.cartpole_seeds} "
            f"seeds (final evals {', '.join(f'{x:.0f}' for x in finals)})",
            flush=True,
        )
    report["ppo_sps_vs_sb3"] = min(
        e["sps_ratio_median"] for e in report["sets"].values()
    )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=1)
    print(f"ppo_sps_vs_sb3={report['ppo_sps_vs_sb3']:.2f}")
    return 0
