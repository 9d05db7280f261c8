"""MuJoCo study: PPO (WOGM), M-WGM and AM-WGM with the paper's hyperparameters
(PRESETS["mujoco-paper"], SPEC §2) on InvertedDoublePendulum, HalfCheetah, Ant
and Humanoid (v5).  Resumable; results under data/mujoco/.

    python -m gmrl_lite study mujoco --budget paper   # 4 envs × 10 seeds × 1M steps
    python -m gmrl_lite study mujoco --budget issue   # IDP, HalfCheetah 5 × 1M; Ant, Humanoid 5 × 200k
    python -m gmrl_lite study mujoco --budget small   # IDP, HalfCheetah 5 seeds × 100k (what ran first)
    python -m gmrl_lite study mujoco --budget ci      # 1 seed × 2048 steps on IDP

Budgets in environment steps; one PPO iteration is 2048 steps, so η (AM-WGM's
schedule: start 150, repeat 50 iterations) is reached only from ~307k steps
on: a budget below that tests M-WGM and an AM-WGM whose λ never moved.
"""

from __future__ import annotations

from gmrl_lite.ppo import GM_METHODS, MUJOCO_ENVS
from gmrl_lite.ppo_studies import study_main

IDP, CHEETAH, ANT, HUMANOID = MUJOCO_ENVS
BUDGETS = {
    "paper": {
        "envs": MUJOCO_ENVS,
        "methods": GM_METHODS,
        "seeds": 10,
        "steps": {"*": 1_000_000},
    },
    "issue": {
        "envs": MUJOCO_ENVS,
        "methods": GM_METHODS,
        "seeds": 5,
        "steps": {IDP: 1_000_000, CHEETAH: 1_000_000, ANT: 200_000, HUMANOID: 200_000},
    },
    "small": {
        "envs": [IDP, CHEETAH],
        "methods": GM_METHODS,
        "seeds": 5,
        "steps": {"*": 100_000},
    },
    "ci": {
        "envs": [IDP],
        "methods": GM_METHODS,
        "seeds": 1,
        "steps": {"*": 2048},
        "overrides": {"num_steps": 1024, "eval_episodes": 2},
    },
}


def main(argv: list[str] | None = None) -> int:
    return study_main("mujoco", BUDGETS, "issue", argv, __doc__.split("\n\n")[0])
