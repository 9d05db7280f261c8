"""A PPO agent evaluated and rendered, the run folder that `ppo.run` writes,
and the trained agent read back from it (CleanRL keeps such helpers in
`cleanrl_utils`, beside the one-file algorithm; `gmrl_lite.ppo` re-exports
them); and what a notebook shows of runs: their progress bar, their configs
and their summaries, named as the paper names the methods.

A run folder holds config.json, metrics.csv (a row per iteration), evals.csv,
episodes.csv, model.pt (the weights and observation statistics; loadable with
`torch.load(weights_only=True)`) and summary.json (with its provenance).  It
is built as `<out>.partial` and renamed when complete, so a folder named
`out` is never half-written.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
import torch

from gmrl_lite import config

if TYPE_CHECKING:
    from gymnasium.wrappers.utils import RunningMeanStd
    from pandas.io.formats.style import Styler

    from gmrl_lite.ppo import Agent, Config, Trainer


def _greedy_step(agent: Agent, envs: gym.vector.VectorEnv, obs: np.ndarray) -> tuple:
    """One step of every sub-env with the agent's greedy actions."""
    with torch.no_grad():
        action = agent.get_action_and_value(torch.from_numpy(obs), greedy=True)[0]
    return envs.step(action.numpy())


def evaluate(
    agent: Agent,
    cfg: Config,
    obs_rms: RunningMeanStd | None,
    episodes: int,
    seed: int = 10_000,
) -> list[float]:
    """Returns of `episodes` greedy episodes, one per sub-env (raw rewards,
    observation statistics `obs_rms` frozen)."""
    from gmrl_lite import ppo

    envs, _ = ppo.make_envs(cfg, episodes, obs_rms)
    obs, _ = envs.reset(seed=seed)
    total, running = np.zeros(episodes), np.ones(episodes, bool)
    while running.any():
        obs, r, te, tr, _ = _greedy_step(agent, envs, obs)
        total += np.where(running, r, 0.0)
        running &= ~(te | tr)
    envs.close()
    return total.tolist()


def save_run(trainer: Trainer, summary: dict[str, Any], out: str | Path) -> None:
    """Write the run folder of a trained `trainer` and its `summary`."""
    cfg, rms = trainer.cfg, trainer.obs_rms
    with config.new_folder(Path(out)) as folder:
        config.write_json(folder / "config.json", dataclasses.asdict(cfg))
        config.write_rows(folder / "metrics.csv", trainer.metrics)
        config.write_rows(folder / "evals.csv", trainer.evals)
        names = ("global_step", "return", "length")
        episodes = [dict(zip(names, e, strict=True)) for e in trainer.episodes]
        config.write_rows(folder / "episodes.csv", episodes)
        stats = None
        if rms is not None:
            mean, var = torch.from_numpy(rms.mean), torch.from_numpy(rms.var)
            stats = {"mean": mean, "var": var, "count": float(rms.count)}
        model = {"model": trainer.agent.state_dict(), "obs_rms": stats}
        torch.save({**model, "config": dataclasses.asdict(cfg)}, folder / "model.pt")
        summary = {**summary, "provenance": config.provenance()}
        config.write_json(folder / "summary.json", summary)


def load_agent(run_dir: str | Path) -> tuple[Agent, Config, RunningMeanStd | None]:
    """The trained agent of a run folder, its config and its observation
    statistics (None without norm_obs)."""
    from gmrl_lite import ppo

    ckpt = torch.load(Path(run_dir) / "model.pt", weights_only=True)
    names = {f.name for f in dataclasses.fields(ppo.Config)}
    cfg = ppo.Config(**{k: v for k, v in ckpt["config"].items() if k in names})
    envs, obs_rms = ppo.make_envs(cfg, 1)
    agent = ppo.make_agent(cfg, envs)
    agent.load_state_dict(ckpt["model"])
    envs.close()
    if obs_rms is not None:
        stats = ckpt["obs_rms"]
        obs_rms.mean, obs_rms.var = stats["mean"].numpy(), stats["var"].numpy()
        obs_rms.count = stats["count"]
    return agent, cfg, obs_rms


def render_episode(
    agent: Agent,
    cfg: Config,
    obs_rms: RunningMeanStd | None,
    max_steps: int = 300,
    seed: int = 0,
) -> list[np.ndarray]:
    """RGB frames (320 × 240 for MuJoCo) of one greedy episode, at most
    `max_steps` + 1 (MuJoCo renders headless through MUJOCO_GL=egl, or
    osmesa where EGL is missing)."""
    from gmrl_lite import ppo

    mujoco = "mujoco" in str(gym.spec(cfg.env_id).entry_point)
    size = {"width": 320, "height": 240} if mujoco else {}
    envs, _ = ppo.make_envs(cfg, 1, obs_rms, render_mode="rgb_array", **size)
    obs, _ = envs.reset(seed=seed)
    frames = [envs.render()[0]]
    for _ in range(max_steps):
        obs, _, terminated, truncated, _ = _greedy_step(agent, envs, obs)
        frames.append(envs.render()[0])
        if terminated[0] or truncated[0]:
            break
    envs.close()
    return frames


def progress_bar(cfg: Config) -> Callable[[dict], None]:
    """A tqdm bar over the iterations of a run of `cfg`, named as the paper
    names the method ("M-WGM InvertedDoublePendulum-v5"), with the training
    return so far: `ppo.run(cfg, progress=True)` calls it after each."""
    from tqdm.auto import tqdm

    from gmrl_lite.plots import method_names

    name = f"{method_names(cfg.method)} {cfg.env_id.removeprefix('ALE/')}"
    bar = tqdm(total=cfg.num_iterations, desc=name)

    def advance(row: dict) -> None:
        value = row.get("avg_return", float("nan"))
        shown = f"{value:.1f}" if np.isfinite(value) else "– (no episode ended)"
        bar.set_postfix_str(f"training return {shown}", refresh=False)
        bar.update()
        if bar.n >= bar.total:
            bar.close()  # a finished bar, drawn as finished

    advance.bar = bar
    return advance


def config_table(configs: Mapping[str, Config], fields: Sequence[str]) -> Styler:
    """Configs side by side: a column per method (as the paper names it), a
    row per field, named by the field's docstring (`config.field_docs`; a
    property by its own) with the field's name beside it, which is what
    `make_config` takes."""
    import pandas as pd

    from gmrl_lite.plots import label, method_names

    first = next(iter(configs.values()))
    docs = config.field_docs(type(first))
    what = [docs.get(f) or getattr(type(first), f).__doc__ or label(f) for f in fields]
    what = [w.replace("M_ζ", "$M_\\zeta$") for w in what]  # as the notebooks write it
    table = pd.DataFrame({"setting": what, "field": list(fields)})
    for method, cfg in configs.items():
        table[method_names(method)] = [_shown(getattr(cfg, f)) for f in fields]
    wrap = {"text-align": "left", "white-space": "normal", "max-width": "26em"}
    styled = table.style.hide(axis="index").set_properties(["setting"], **wrap)
    return styled.set_properties(["field"], **{"font-family": "monospace"})


def _shown(value: Any) -> str:
    """A config value as a table cell: numbers as `g` (2.5e-04 stays short)."""
    if isinstance(value, bool) or not isinstance(value, float):
        return str(value)
    return f"{value:g}"


def summary_table(
    summaries: Mapping[str, Mapping[str, Any]], fields: Sequence[str]
) -> Styler:
    """The summaries of `ppo.run` by method (as the paper names it), columns
    named by `plots.LABELS`, returns to one decimal, steps per second to
    none; "–" where a short run finished no training episode."""
    import pandas as pd

    from gmrl_lite.plots import label, method_names

    table = pd.DataFrame(
        {method_names(m): {f: s[f] for f in fields} for m, s in summaries.items()}
    ).T.astype(float)
    digits = {f: 0 if f in ("sps", "training_episodes") else 1 for f in fields}
    table = table.rename(columns=label).rename_axis(label("method"))
    formats = {label(f): f"{{:.{d}f}}" for f, d in digits.items()}
    return table.style.format(formats, na_rep="–")
