"""The supervised task of notebook 01: GM semantics visible in a training run."""

from __future__ import annotations

import math

import pytest
import torch

from gmrl_lite.masks import gm_mask
from gmrl_lite.supervised import (
    adam_direction,
    compare_methods,
    make_student,
    make_task,
    snapshot_layer,
    train_supervised,
)

GM = ("f-wgm", "u-wgm", "m-wgm")
SHORT = dict(steps=80, seed=0)  # 5 epochs of 16 steps


def test_task_and_student_are_seeded():
    a, b = make_task(3), make_task(3)
    assert torch.equal(a.x_train, b.x_train) and torch.equal(a.y_test, b.y_test)
    assert not torch.equal(a.y_train, make_task(4).y_train)
    s1, s2 = make_student(1), make_student(1)
    assert all(
        torch.equal(p, q) for p, q in zip(s1.parameters(), s2.parameters(), strict=True)
    )
    assert [n for n, _ in s1.named_parameters()][:2] == ["0.weight", "0.bias"]


def test_columns_and_finiteness():
    df = train_supervised("m-wgm", **SHORT)
    assert len(df) == SHORT["steps"]
    assert list(df["step"]) == list(range(1, SHORT["steps"] + 1))
    for col in ("loss", "test_loss", "lam", "update_abs_sum", "active", "moved"):
        assert df[col].map(math.isfinite).all(), col
    assert ((0 <= df["active"]) & (df["active"] <= 1)).all()
    assert df["eta"].iloc[-1] == df["epoch"].iloc[-1] == 4


@pytest.mark.parametrize("method", GM)
def test_lambda_zero_gives_the_wogm_curve_exactly(method):
    ref = train_supervised("wogm", lam=0.0, **SHORT)
    df = train_supervised(method, lam=0.0, **SHORT)
    assert df["loss"].tolist() == ref["loss"].tolist()
    assert df["test_loss"].tolist() == ref["test_loss"].tolist()
    assert (df["active"] == 1.0).all()


def test_masks_reduce_the_active_fraction_and_the_update():
    df = compare_methods(lam=0.5, **SHORT)
    last = df.groupby("method").last()
    assert last.loc["wogm", "active"] == 1.0
    for method in GM:
        assert df[df.method == method]["active"].min() < 1.0, method
    assert last.loc["m-wgm", "mean_momentum"] < 1.0
    mean_abs = df.groupby("method")["update_abs_sum"].mean()
    assert (mean_abs[list(GM)] < mean_abs["wogm"]).all()
    # training works for every method
    first = df.groupby("method")["test_loss"].first()
    assert (last["test_loss"] < 0.5 * first).all()


def test_f_wgm_holds_lambda_and_waits_for_eta_start():
    df = train_supervised("f-wgm", lam=0.5, eta_start=2, eta_repeat=2, **SHORT)
    assert (df["lam"] == 0.5).all()
    assert (df[df.epoch < 2]["active"] == 1.0).all()  # no mask before η_start
    assert (df[df.epoch >= 2]["active"] < 1.0).all()


def test_u_wgm_halves_lambda_at_each_recomputation_after_the_first():
    df = train_supervised("u-wgm", lam=0.5, eta_start=1, eta_repeat=1, **SHORT)
    per_epoch = df.groupby("epoch")["lam"].last().tolist()
    assert per_epoch == [0.5, 0.5, 0.25, 0.125, 0.0625]


def test_update_placement_freezes_masked_weights_grad_placement_does_not():
    upd = train_supervised("f-wgm", placement="update", **SHORT)
    grad = train_supervised("f-wgm", placement="grad", **SHORT)
    masked = upd["masked_moved"].notna()
    assert masked.any()
    assert (upd.loc[masked, "masked_moved"] == 0.0).all()
    assert grad["masked_moved"].dropna().mean() > 0.9


def test_snapshot_layer_returns_adams_direction():
    w, u = snapshot_layer(steps=20, seed=0)
    assert w.shape == u.shape == (10, 10)
    assert torch.isfinite(u).all() and u.abs().max() <= 10
    mask = gm_mask(u, w, 0.0)
    assert bool((mask == 1).all())


def test_adam_direction_matches_torch_adam_step():
    torch.manual_seed(0)
    p = torch.nn.Parameter(torch.randn(5))
    opt = torch.optim.Adam([p], lr=0.1)
    before = p.detach().clone()
    (p**2).sum().backward()
    opt.step()
    assert torch.allclose(before - 0.1 * adam_direction(opt, p), p.detach())


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="method must be one of"):
        train_supervised("sgd", steps=1)
    with pytest.raises(ValueError, match="lam must be"):
        train_supervised("m-wgm", lam=-1.0, steps=1)
    with pytest.raises(ValueError, match="steps must be"):
        train_supervised("m-wgm", steps=0)
