"""Hashes of what the trainers compute on short runs, to show that a change
leaves the numbers as they were (a refactor's evidence).

    PYTHONPATH=. python scripts/fingerprint.py [a2c] [ppo]

Run it in two checkouts on one machine and compare the lines: equal hashes
mean identical bits.  It is not a test: the bits differ across CPUs (BLAS
kernels), so a stored hash would fail on another machine.

A2C: four short blocks that reach every branch the robot-cell study uses
(a batch of seeds, exploring actions, the paper's single cell with an early
schedule, a 3×20 network with the mask on the gradient); every table, the
summary, the schedule and the trained weights are hashed.  PPO: a short
CartPole run and a short InvertedDoublePendulum run (observation and
reward normalisation, a Gaussian policy): every iteration's metrics and the
trained weights.
"""

from __future__ import annotations

import hashlib
import json
import sys

import numpy as np
import pandas as pd
import torch

A2C_BLOCKS = {
    "m-wgm, seeds 0-2": dict(method="m-wgm", seed=0, block=(0, 1, 2)),
    "am-wgm, explore": dict(method="am-wgm", explore=0.05, seed=1),
    "f-wgm, one cell": dict(method="f-wgm", num_envs=1, eta_start=5, eta_repeat=5),
    "u-wgm, 3x20, grad": dict(
        method="u-wgm", body=(20, 20, 20), placement="grad", seed=0, block=(0, 1)
    ),
}


def digest(*parts: object) -> str:
    """A 16-hex-digit hash of tables, arrays, tensors and JSON-able values."""
    h = hashlib.sha256()
    for part in parts:
        if isinstance(part, pd.DataFrame):
            h.update(pd.util.hash_pandas_object(part, index=True).values.tobytes())
            h.update(",".join(map(str, part.columns)).encode())
        elif isinstance(part, torch.Tensor):
            h.update(part.detach().contiguous().numpy().tobytes())
        elif isinstance(part, np.ndarray):
            h.update(np.ascontiguousarray(part).tobytes())
        elif isinstance(part, dict) and any(
            isinstance(v, torch.Tensor) for v in part.values()
        ):
            for k in sorted(part):
                h.update(k.encode())
                h.update(digest(part[k]).encode())
        else:
            h.update(json.dumps(part, sort_keys=True, default=str).encode())
    return h.hexdigest()[:16]


def a2c() -> None:
    from gmrl_lite.a2c import A2CConfig, train

    for name, fields in A2C_BLOCKS.items():
        config = A2CConfig(episodes=60, test_episodes=20, **fields)
        runs = train(config, progress=False)
        tables = [t for r in runs for t in (r.episodes, r.updates, r.layers)]
        other = [(r.summary, r.schedule) for r in runs]
        nets = [r.networks[robot] for r in runs for robot in sorted(r.networks)]
        print(f"a2c  {name:<20} {digest(*tables, other, *nets)}")


def ppo() -> None:
    from gmrl_lite import ppo

    for env_id, steps in (("CartPole-v1", 4096), ("InvertedDoublePendulum-v5", 4096)):
        for method in ("wogm", "m-wgm"):
            cfg = ppo.make_config(
                env_id=env_id, method=method, seed=1, total_timesteps=steps
            )
            trainer = ppo.Trainer(cfg)
            trainer.train()
            metrics = pd.DataFrame(trainer.metrics).drop(
                columns=[
                    c for c in ("sps", "time", "seconds") if c in trainer.metrics[0]
                ]
            )
            state = trainer.agent.state_dict()
            print(f"ppo  {env_id:<26} {method:<6} {digest(metrics, state)}")


if __name__ == "__main__":
    parts = sys.argv[1:] or ["a2c", "ppo"]
    for part in parts:
        {"a2c": a2c, "ppo": ppo}[part]()
