"""Atari RAM study: PPO (WOGM), M-WGM and AM-WGM with the paper's
hyperparameters (PRESETS["atari-paper"], SPEC §2) on its ten games, 128-byte
RAM input, no frame skip.  Resumable; results under data/atari/.

    python -m gmrl_lite study atari --budget paper   # 10 games × 5 seeds × 10M steps
    python -m gmrl_lite study atari --budget small   # 10 games × 1 seed × 50k steps
    python -m gmrl_lite study atari --budget ci      # 1 game × 1 seed × 512 steps

The paper follows Schulman et al. (2017): 10M steps per game; AM-WGM adapts
λ from iteration 2000 (8 envs × 128 steps: ~2M steps) every 1000 iterations,
so only the paper budget exercises it.  The small budget caps episodes at
27,000 frames (7.5 minutes of play; v5's own cap, used by the paper budget,
is 108,000).
"""

from __future__ import annotations

from gmrl_lite.ppo import ATARI_ENVS, GM_METHODS
from gmrl_lite.ppo_studies import study_main

BUDGETS = {
    "paper": {
        "envs": ATARI_ENVS,
        "methods": GM_METHODS,
        "seeds": 5,
        "steps": {"*": 10_000_000},
    },
    "small": {
        "envs": ATARI_ENVS,
        "methods": GM_METHODS,
        "seeds": 1,
        "steps": {"*": 50_000},
        # bounds the cost of an untrained policy that never ends a game
        "overrides": {"max_episode_steps": 27_000},
    },
    "ci": {
        "envs": ["ALE/Solaris-v5"],
        "methods": GM_METHODS,
        "seeds": 1,
        "steps": {"*": 512},
        "overrides": {"eval_episodes": 1, "num_steps": 32, "max_episode_steps": 200},
    },
}


def main(argv: list[str] | None = None) -> int:
    return study_main("atari", BUDGETS, "small", argv, __doc__.split("\n\n")[0])
