"""CartPole study: PPO (WOGM) against M-WGM and AM-WGM, 10 seeds × 100k steps.

    python -m gmrl_lite study cartpole                # the full study (resumes)
    python -m gmrl_lite study cartpole --budget ci    # 1 seed, 2k steps (tests)

rl-zoo's CartPole-v1 hyperparameters for every method (PRESETS["cartpole"]);
GM swaps the optimizer and drops global clipping, nothing else.  Results go
to data/cartpole/ (see gmrl_lite.ppo_studies).
"""

from __future__ import annotations

from gmrl_lite.ppo import GM_METHODS
from gmrl_lite.ppo_studies import study_main

BUDGETS = {
    "full": {
        "envs": ["CartPole-v1"],
        "methods": GM_METHODS,
        "seeds": 10,
        "steps": {"*": 100_000},
    },
    "ci": {
        "envs": ["CartPole-v1"],
        "methods": GM_METHODS,
        "seeds": 1,
        "steps": {"*": 2048},
        "overrides": {"eval_every": 1024, "eval_episodes": 2},
    },
}
BUDGETS["paper"] = BUDGETS["full"]


def main(argv: list[str] | None = None) -> int:
    return study_main("cartpole", BUDGETS, "full", argv, __doc__.split("\n\n")[0])
