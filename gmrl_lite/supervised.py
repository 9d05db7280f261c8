"""A small supervised task to watch gradient monitoring at work, without RL:
a fixed random *teacher* network labels Gaussian inputs, and a *student* with
the paper's robot-cell body (2 × 10, Sigmoid) learns to imitate it by mean
squared error, trained by :class:`gmrl_lite.GMAdam`.  One GM iteration η is
one epoch, so ``eta_start=2, eta_repeat=2`` makes F-/U-WGM mask first at the
first step of epoch 3, then every second epoch.  For a seed, every method
sees the same initial weights and mini-batches: curves differ by the mask only.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import pandas as pd
import torch
from torch import Tensor, nn

from gmrl_lite.optim import METHODS, GMAdam


@dataclass(frozen=True)
class Task:
    """A regression data set: inputs and targets, split into train and test."""

    x_train: Tensor
    y_train: Tensor
    x_test: Tensor
    y_test: Tensor


DIM, N_TRAIN, N_TEST, TEACHER_HIDDEN, NOISE = 8, 512, 256, 16, 0.05
"""The task: input dimensions, train and test sizes, teacher units, label noise."""


def make_task(seed: int = 0) -> Task:
    """Inputs x ~ N(0, I) in DIM dimensions, targets y = teacher(x) + noise,
    with a fixed random teacher `DIM → TEACHER_HIDDEN → 1` (tanh)."""
    g = torch.Generator().manual_seed(10_000 + seed)
    w1 = torch.randn(DIM, TEACHER_HIDDEN, generator=g) / DIM**0.5
    w2 = torch.randn(TEACHER_HIDDEN, 1, generator=g) / TEACHER_HIDDEN**0.5
    x = torch.randn(N_TRAIN + N_TEST, DIM, generator=g)
    y = torch.tanh(2.0 * x @ w1) @ w2
    y = y + NOISE * torch.randn(y.shape, generator=g)
    return Task(x[:N_TRAIN], y[:N_TRAIN], x[N_TRAIN:], y[N_TRAIN:])


def make_student(seed: int = 0) -> nn.Sequential:
    """The student: `DIM → 10 → 10 → 1` with Sigmoid activations (the paper's
    2 × 10 body).  Its layers are named "0.weight", "0.bias", "2.weight", ..."""
    torch.manual_seed(seed)
    layers = [
        m for a, b in ((DIM, 10), (10, 10)) for m in (nn.Linear(a, b), nn.Sigmoid())
    ]
    return nn.Sequential(*layers, nn.Linear(10, 1))


def _batches(task: Task, batch_size: int, seed: int):
    """Mini-batches forever, epoch after epoch: (epoch, x, y)."""
    g = torch.Generator().manual_seed(20_000 + seed)
    n = len(task.x_train)
    for epoch in itertools.count():
        order = torch.randperm(n, generator=g)
        for i in range(0, n - batch_size + 1, batch_size):
            idx = order[i : i + batch_size]
            yield epoch, task.x_train[idx], task.y_train[idx]


def _flat(tensors: list[Tensor]) -> Tensor:
    return torch.cat([t.detach().flatten() for t in tensors])


def adam_direction(opt: torch.optim.Optimizer, p: Tensor) -> Tensor:
    """Adam's update direction u = m̂ / (√v̂ + ε) of parameter `p` after the
    last step (what GM masks with placement="update")."""
    st = opt.state[p]
    (beta1, beta2), eps = opt.param_groups[0]["betas"], opt.param_groups[0]["eps"]
    step = float(st["step"])
    m_hat = st["exp_avg"] / (1 - beta1**step)
    v_hat = st["exp_avg_sq"] / (1 - beta2**step)
    return m_hat / (v_hat.sqrt() + eps)


def snapshot_layer(
    steps: int = 200, seed: int = 0, *, layer: str = "2.weight", **kwargs: Any
) -> tuple[Tensor, Tensor]:
    """The weights W and Adam's direction u of one layer after `steps` steps
    of plain Adam (WOGM; keywords such as `lr` go to `train_supervised`):
    the raw material of a mask."""
    state: dict = {}
    train_supervised("wogm", steps=steps, seed=seed, state=state, **kwargs)
    p = dict(state["model"].named_parameters())[layer]
    return p.detach().clone(), adam_direction(state["optimizer"], p).clone()


def train_supervised(
    method: str = "m-wgm",
    lam: float = 0.5,
    zeta: float = 0.99,
    steps: int = 400,
    seed: int = 0,
    *,
    lr: float = 1e-2,
    batch_size: int = 32,
    eta_start: int = 2,
    eta_repeat: int = 2,
    placement: str = "update",
    state: dict | None = None,
    **gm_kwargs: object,
) -> pd.DataFrame:
    """Train the student on the teacher task with `GMAdam(method=...)`, one
    GM iteration per epoch; one row per optimizer step: ``step``, ``epoch``,
    ``method``, ``loss`` (the mini-batch's, before the step), ``test_loss``
    (after it), ``lam``, ``eta``, ``update_abs_sum`` Σ|M_eff ∘ u| (the
    paper's "absolute sum of gradients" after the mask), ``active`` (share of
    weights with M = 1: the held mask for F-/U-WGM), ``mean_momentum`` (mean
    of M_ζ, the share of the update let through), ``moved`` (share of weights
    the step changed) and ``masked_moved`` (that share among the weights with
    M = 0, NaN if none: 0 for F-/U-WGM with placement="update", not "grad").
    A dict `state` gets the trained ``"model"`` and ``"optimizer"`` (its state
    holds the masks); further keywords go to GMAdam (e.g. ``mask_init``)."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if not isinstance(steps, int) or steps < 1:
        raise ValueError(f"steps must be an integer >= 1, got {steps!r}")
    torch.set_num_threads(1)
    task, model = make_task(seed), make_student(seed)
    gm = dict(lr=lr, method=method, lam=lam, zeta=zeta, placement=placement)
    gm.update(eta_start=eta_start, eta_repeat=eta_repeat, **gm_kwargs)
    opt = GMAdam(model.named_parameters(), **gm)
    params = list(model.parameters())
    numel = sum(p.numel() for p in params)
    batches = _batches(task, batch_size, seed)
    rows, epoch = [], 0
    for step in range(1, steps + 1):
        batch_epoch, x, y = next(batches)
        if batch_epoch != epoch:  # an epoch (one GM iteration) has ended
            opt.end_iteration()
            epoch = batch_epoch
        before = _flat(params)
        opt.zero_grad()
        loss = nn.functional.mse_loss(model(x), y)
        loss.backward()
        opt.step()
        with torch.no_grad():
            test_loss = nn.functional.mse_loss(model(task.x_test), task.y_test)
            changed = _flat(params) != before
            masks = [opt.state[p].get("mask", torch.ones_like(p)) for p in params]
            masked = _flat(masks) == 0
        n_masked = int(masked.sum())
        meas = opt.measurements()
        row = dict(step=step, epoch=epoch, method=method, loss=loss.item())
        row["test_loss"] = float(test_loss)
        row.update({k: meas[k] for k in ("lam", "eta", "update_abs_sum")})
        for column, key in (("active", "active_mask"), ("mean_momentum",) * 2):
            row[column] = sum(m[key] * m["numel"] for m in meas["layers"]) / numel
        row["moved"] = int(changed.sum()) / numel
        row["masked_moved"] = (
            int((changed & masked).sum()) / n_masked if n_masked else float("nan")
        )
        rows.append(row)
    if state is not None:
        state.update(model=model, optimizer=opt)
    return pd.DataFrame(rows)


def compare_methods(
    methods: tuple[str, ...] = ("wogm", "f-wgm", "u-wgm", "m-wgm"),
    **kwargs: object,
) -> pd.DataFrame:
    """`train_supervised` for each method with the same arguments, stacked."""
    return pd.concat(
        [train_supervised(m, **kwargs) for m in methods], ignore_index=True
    )
