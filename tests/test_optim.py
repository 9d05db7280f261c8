"""GMAdam and GradientMonitor: the semantics of SPEC §1, pinned."""

from __future__ import annotations

import copy
import io

import pytest
import torch

from gmrl_lite import METHODS, GMAdam, GradientMonitor


def mlp(seed=0, dtype=torch.float32, sizes=(29, 10, 10, 10, 3)):
    torch.manual_seed(seed)
    layers = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:], strict=False)):
        layers.append(torch.nn.Linear(a, b))
        if i < len(sizes) - 2:
            layers.append(torch.nn.Sigmoid() if i == 0 else torch.nn.ReLU())
    return torch.nn.Sequential(*layers).to(dtype)


def batches(n, seed=1, dtype=torch.float32, dim=29):
    g = torch.Generator().manual_seed(seed)
    return [torch.randn(16, dim, generator=g, dtype=dtype) for _ in range(n)]


def train(model, opt, xs, *, rewards=None, scheduler=None, monitor=None):
    for i, x in enumerate(xs):
        opt.zero_grad()
        (model(x) ** 2).mean().backward()
        if monitor is not None:
            monitor.step()
        opt.step()
        if scheduler is not None:
            scheduler.step()
        if rewards is not None:
            for o in (opt, monitor):
                if isinstance(o, GMAdam | GradientMonitor):
                    o.end_iteration(mean_reward=rewards[i], success=i % 7 == 6)


def same_params(a, b):
    return all(
        torch.equal(p, q) for p, q in zip(a.parameters(), b.parameters(), strict=True)
    )


GM_ARGS = dict(zeta=0.9, alpha=0.1, eta_start=3, eta_repeat=5)


# -- λ = 0 is Adam, bit for bit ---------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("placement", ["update", "grad"])
def test_lambda_zero_is_adam_bit_for_bit(method, placement):
    ref, net = mlp(), mlp()
    xs = batches(100)
    train(ref, torch.optim.Adam(ref.parameters(), lr=1e-3), xs)
    opt = GMAdam(
        net.parameters(),
        lr=1e-3,
        method=method,
        lam=0.0,
        placement=placement,
        **GM_ARGS,
    )
    train(net, opt, xs, rewards=[float(i % 5) for i in range(100)])
    assert same_params(ref, net)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(
    "adam_kwargs",
    [
        dict(weight_decay=0.01),
        dict(amsgrad=True),
        dict(maximize=True),
        dict(betas=(0.8, 0.99), eps=1e-6),
    ],
)
def test_lambda_zero_is_adam_with_adam_options(method, adam_kwargs):
    ref, net = mlp(), mlp()
    xs = batches(40)
    train(ref, torch.optim.Adam(ref.parameters(), lr=2e-3, **adam_kwargs), xs)
    opt = GMAdam(net.parameters(), lr=2e-3, method=method, lam=0.0, **adam_kwargs)
    train(net, opt, xs, rewards=[1.0] * 40)  # never worse: AM-WGM keeps λ = 0
    assert same_params(ref, net)


def test_lambda_zero_is_adam_in_float64_and_foreach():
    ref, net = mlp(dtype=torch.float64), mlp(dtype=torch.float64)
    xs = batches(50, dtype=torch.float64)
    train(ref, torch.optim.Adam(ref.parameters(), lr=1e-3, foreach=True), xs)
    train(
        net,
        GMAdam(net.parameters(), lr=1e-3, method="am-wgm", lam=0.0),
        xs,
        rewards=[1.0] * 50,
    )
    assert same_params(ref, net)


def test_gradient_monitor_at_lambda_zero_leaves_any_optimizer_alone():
    ref, net = mlp(), mlp()
    xs = batches(30)
    train(ref, torch.optim.SGD(ref.parameters(), lr=0.05, momentum=0.9), xs)
    opt = torch.optim.SGD(net.parameters(), lr=0.05, momentum=0.9)
    train(
        net, opt, xs, monitor=GradientMonitor(net.parameters(), method="m-wgm", lam=0.0)
    )
    assert same_params(ref, net)


def test_lr_scheduler_is_followed():
    ref, net = mlp(), mlp()
    xs = batches(40)
    ref_opt = torch.optim.Adam(ref.parameters(), lr=1e-2)
    train(ref, ref_opt, xs, scheduler=torch.optim.lr_scheduler.StepLR(ref_opt, 10, 0.5))
    opt = GMAdam(
        net.parameters(), lr=1e-2, method="f-wgm", lam=0.0, eta_start=0, eta_repeat=3
    )
    sched = torch.optim.lr_scheduler.StepLR(opt, 10, 0.5)
    train(net, opt, xs, scheduler=sched, rewards=[0.0] * 40)
    assert same_params(ref, net)
    assert opt.param_groups[0]["lr"] == pytest.approx(1e-2 * 0.5**4)


def test_lr_scheduler_with_masking():
    net = mlp()
    opt = GMAdam(net.parameters(), lr=1e-2, method="m-wgm", lam=0.5, zeta=0.5)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda k: max(0.0, 1 - k / 20))
    train(net, opt, batches(25), scheduler=sched)
    assert opt.param_groups[0]["lr"] == 0.0
    frozen = [p.clone() for p in net.parameters()]
    train(net, opt, batches(2, seed=5))  # lr 0: nothing moves, nothing breaks
    assert all(torch.equal(a, b) for a, b in zip(frozen, net.parameters(), strict=True))
    assert all(
        torch.isfinite(torch.tensor(L["update_abs_sum"]))
        for L in opt.measurements()["layers"]
    )


# -- the masks the optimizer applies ----------------------------------------------


def adam_direction(opt, p):
    """u = m̂ / (√v̂ + ε) of parameter p, from the optimizer's state."""
    st = opt.state[p]
    beta1, beta2 = opt.param_groups[0]["betas"]
    t = st["step"]
    m_hat = st["exp_avg"] / (1 - beta1**t)
    v_hat = st["exp_avg_sq"] / (1 - beta2**t)
    return m_hat / (v_hat.sqrt() + opt.param_groups[0]["eps"])


def assert_mask_of(mask, u, w, lam):
    """`mask` is H(|u/W| − λ mean|u/W|), computed here independently: an entry
    within a relative 1e-5 of the threshold may round either way."""
    from gmrl_lite.masks import DIV_EPS

    d = u.double().abs() / (w.double().abs() + DIV_EPS)
    thr = lam * d.mean()
    near = (d - thr).abs() <= 1e-5 * thr
    assert ((mask > 0) == (d >= thr))[~near].all()
    assert (~near).float().mean() > 0.9


def one_step(net, opt, x):
    opt.zero_grad()
    (net(x) ** 2).mean().backward()
    before = [p.detach().clone() for p in net.parameters()]
    opt.step()
    return before


def test_m_wgm_mask_momentum_and_update():
    net = mlp()
    zeta, lam, lr = 0.7, 0.5, 1e-2
    opt = GMAdam(net.parameters(), lr=lr, method="m-wgm", lam=lam, zeta=zeta)
    params = list(net.parameters())
    momentum = [torch.ones_like(p) for p in params]
    for x in batches(6):
        before = one_step(net, opt, x)
        for i, p in enumerate(params):
            u = adam_direction(opt, p)
            mask = opt.state[p]["mask"]
            assert_mask_of(mask, u, before[i], lam)
            momentum[i] = zeta * momentum[i] + (1 - zeta) * mask
            torch.testing.assert_close(opt.state[p]["momentum"], momentum[i])
            torch.testing.assert_close(p.detach(), before[i] - lr * momentum[i] * u)
    assert any((m < 1).any() for m in momentum)  # the mask did act


def test_momentum_can_start_at_zero():
    net = mlp()
    opt = GMAdam(
        net.parameters(), lr=1e-2, method="m-wgm", lam=0.5, zeta=0.9, mask_init=0.0
    )
    before = one_step(net, opt, batches(1)[0])
    for p, b in zip(net.parameters(), before, strict=True):
        m = opt.state[p]["momentum"]
        assert torch.equal(m, 0.1 * opt.state[p]["mask"])
        assert (p - b).abs().max() <= 1e-2 * 0.1 * 1.0001


def test_f_wgm_holds_its_mask_between_recomputations():
    net, ref = mlp(), mlp()
    xs = batches(12)
    opt = GMAdam(
        net.parameters(), lr=1e-2, method="f-wgm", lam=1.0, eta_start=2, eta_repeat=4
    )
    ref_opt = torch.optim.Adam(ref.parameters(), lr=1e-2)
    params = list(net.parameters())
    masks = []
    for it, x in enumerate(xs):  # one step per iteration; points at η = 2, 6, 10
        before = one_step(net, opt, x)
        one_step(ref, ref_opt, x)
        if it < 2:
            assert same_params(net, ref)  # no masking before η_start
        else:
            masks.append([opt.state[p]["mask"].clone() for p in params])
            if it in (2, 6, 10):
                for p, m, b in zip(params, masks[-1], before, strict=True):
                    assert_mask_of(m, adam_direction(opt, p), b, 1.0)
            else:
                assert all(
                    torch.equal(a, e) for a, e in zip(masks[-1], masks[-2], strict=True)
                )
            for p, b, m in zip(params, before, masks[-1], strict=True):
                assert torch.equal(p[m == 0], b[m == 0])  # masked weights are frozen
        opt.end_iteration()
    assert opt.measurements()["groups"][0]["recomputations"] == 3
    assert opt.run_state()["lam"] == 1.0  # F-WGM keeps λ


def test_u_wgm_halves_lambda_after_the_first_recomputation():
    net = mlp()
    opt = GMAdam(
        net.parameters(), lr=1e-2, method="u-wgm", lam=0.8, eta_start=1, eta_repeat=2
    )
    lams = []
    for x in batches(8):
        one_step(net, opt, x)
        lams.append(opt.run_state()["lam"])
        opt.end_iteration()
    # points at η = 1, 3, 5, 7: recomputed at steps 2, 4, 6, 8 with λ = 0.8, 0.4, 0.2, 0.1
    assert lams == [0.8, 0.8, 0.8, 0.4, 0.4, 0.2, 0.2, 0.1]


def test_first_success_starts_f_wgm():
    net, ref = mlp(), mlp()
    opt = GMAdam(
        net.parameters(),
        lr=1e-2,
        method="f-wgm",
        lam=1.0,
        eta_start="first_success",
        eta_repeat=100,
    )
    ref_opt = torch.optim.Adam(ref.parameters(), lr=1e-2)
    xs = batches(6)
    for i, x in enumerate(xs):
        one_step(net, opt, x)
        one_step(ref, ref_opt, x)
        if i < 4:
            assert same_params(net, ref)
        opt.end_iteration(success=(i == 3))
    assert not same_params(net, ref)
    assert opt.measurements()["groups"][0]["eta_start"] == 4


def test_am_wgm_adapts_lambda_from_rewards():
    net = mlp()
    opt = GMAdam(
        net.parameters(),
        lr=1e-3,
        method="am-wgm",
        lam=0.5,
        alpha=0.1,
        eta_start=2,
        eta_repeat=2,
    )
    lams = []
    for r, x in zip([1.0, 1.0, 2.0, 2.0, 1.0, 1.0, 1.0, 1.0], batches(8), strict=True):
        one_step(net, opt, x)
        opt.end_iteration(mean_reward=r)
        lams.append(round(opt.run_state()["lam"], 10))
    # points η = 2 (reference R = 1), 4 (R = 2: better → 0.4), 6 (1: worse → 0.5), 8 (1: equal → 0.4)
    assert lams == [0.5, 0.5, 0.5, 0.4, 0.4, 0.5, 0.5, 0.4]
    assert opt.measurements()["lam"] == pytest.approx(0.4)


def test_grad_placement_masks_the_gradient_but_adam_still_moves_masked_weights():
    net = mlp()
    opt = GMAdam(
        net.parameters(),
        lr=1e-2,
        method="f-wgm",
        lam=1.0,
        placement="grad",
        eta_start=1,
        eta_repeat=1000,
    )
    xs = batches(3)
    one_step(net, opt, xs[0])  # step 1: no mask yet, the moments fill
    opt.end_iteration()  # η = 1: the mask is due
    p = net[0].weight
    before = one_step(net, opt, xs[1])[
        0
    ]  # step 2: the mask is made from g and applied to g
    mask = opt.state[p]["mask"]
    assert 0 < mask.mean() < 1
    moved = (p.detach() != before)[mask == 0]
    assert moved.all()  # zeroed gradient, but m ≠ 0 keeps the weight moving
    # with the paper's placement the same mask freezes the weights it masks
    net2 = mlp()
    opt2 = GMAdam(
        net2.parameters(),
        lr=1e-2,
        method="f-wgm",
        lam=1.0,
        eta_start=1,
        eta_repeat=1000,
    )
    one_step(net2, opt2, xs[0])
    opt2.end_iteration()
    before2 = one_step(net2, opt2, xs[1])[0]
    mask2 = opt2.state[net2[0].weight]["mask"]
    assert torch.equal(net2[0].weight[mask2 == 0], before2[mask2 == 0])


def test_gradient_monitor_with_sgd_freezes_masked_weights():
    net = mlp()
    opt = torch.optim.SGD(net.parameters(), lr=0.1)
    monitor = GradientMonitor(
        net.parameters(), method="f-wgm", lam=1.0, eta_start=0, eta_repeat=1000
    )
    for x in batches(3):
        opt.zero_grad()
        (net(x) ** 2).mean().backward()
        grad = net[0].weight.grad.clone()
        w = net[0].weight.detach().clone()
        monitor.step()
        mask = monitor.state[net[0].weight]["mask"]
        assert torch.equal(net[0].weight.grad, grad * mask)
        opt.step()
        assert torch.equal(net[0].weight[mask == 0], w[mask == 0])
    assert monitor.measurements()["layers"][0]["active_mask"] < 1


# -- state, checkpoints ------------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
def test_state_dict_round_trip_continues_bit_for_bit(method):
    xs = batches(40)
    rewards = [float((i * 37) % 11) - 5 for i in range(40)]
    kwargs = dict(
        lr=5e-3, method=method, lam=0.5, zeta=0.8, alpha=0.05, eta_start=3, eta_repeat=4
    )

    full = mlp()
    full_opt = GMAdam(full.parameters(), **kwargs)
    train(full, full_opt, xs, rewards=rewards)

    first = mlp()
    first_opt = GMAdam(first.parameters(), **kwargs)
    train(first, first_opt, xs[:20], rewards=rewards[:20])
    buf = io.BytesIO()
    torch.save({"model": first.state_dict(), "opt": first_opt.state_dict()}, buf)
    buf.seek(0)
    saved = torch.load(buf, weights_only=True)

    resumed = mlp(seed=99)
    resumed.load_state_dict(saved["model"])
    resumed_opt = GMAdam(
        resumed.parameters(), **{**kwargs, "lam": 0.1}
    )  # overwritten by the load
    resumed_opt.load_state_dict(saved["opt"])
    train(resumed, resumed_opt, xs[20:], rewards=rewards[20:])

    assert same_params(full, resumed)
    assert resumed_opt.run_state()["lam"] == full_opt.run_state()["lam"]
    assert resumed_opt.run_state() == full_opt.run_state()
    for p, q in zip(full.parameters(), resumed.parameters(), strict=True):
        for key, value in full_opt.state[p].items():
            other = resumed_opt.state[q][key]
            assert (
                torch.equal(value, other) if torch.is_tensor(value) else value == other
            )


def test_state_dict_is_a_snapshot():
    net = mlp()
    opt = GMAdam(net.parameters(), method="am-wgm", eta_start=1, eta_repeat=1)
    train(net, opt, batches(2), rewards=[1.0, 2.0])
    sd = opt.state_dict()
    eta = sd["param_groups"][0]["gm_state"][0]["eta"]
    opt.end_iteration(mean_reward=3.0)
    assert sd["param_groups"][0]["gm_state"][0]["eta"] == eta
    assert "mask" in sd["state"][0] and "momentum" in sd["state"][0]


def test_deepcopy_of_optimizer_keeps_working():
    net = mlp()
    opt = GMAdam(net.parameters(), method="m-wgm")
    train(net, opt, batches(2))
    clone_net = copy.deepcopy(net)
    clone_opt = GMAdam(clone_net.parameters(), method="m-wgm")
    clone_opt.load_state_dict(copy.deepcopy(opt.state_dict()))
    train(net, opt, batches(3, seed=4))
    train(clone_net, clone_opt, batches(3, seed=4))
    assert same_params(net, clone_net)


# -- awkward parameters --------------------------------------------------------------


def test_parameters_without_grad_are_left_alone():
    net = mlp()
    unused = torch.nn.Parameter(torch.randn(4, 4))
    frozen = torch.nn.Parameter(torch.randn(3), requires_grad=False)
    opt = GMAdam([*net.parameters(), unused, frozen], lr=1e-2, method="m-wgm")
    start = unused.detach().clone()
    train(net, opt, batches(5))
    assert torch.equal(unused, start) and unused not in opt.state
    # the unused parameter joins later; its own step count starts at 1
    for x in batches(3):
        opt.zero_grad()
        ((net(x) ** 2).mean() + unused.sum()).backward()
        opt.step()
    assert opt.state[unused]["step"] == 3 and opt.state[net[0].weight]["step"] == 8
    assert not torch.equal(unused, start)
    layers = opt.measurements()["layers"]
    assert len(layers) == len(list(net.parameters())) + 1


def test_zero_weights_and_zero_grads_stay_finite():
    for decision in ("u/w", "w/u", "u*w"):
        for method in METHODS:
            w = torch.nn.Parameter(torch.zeros(5, 3))
            b = torch.nn.Parameter(torch.zeros(5))
            opt = GMAdam(
                [w, b], lr=1e-2, method=method, lam=0.5, decision=decision, eta_start=0
            )
            for k in range(4):
                opt.zero_grad()
                w.grad = torch.zeros_like(w) if k % 2 == 0 else torch.randn(5, 3)
                b.grad = torch.zeros_like(b)
                opt.step()
                opt.end_iteration(mean_reward=0.0)
            assert torch.isfinite(w).all() and torch.isfinite(b).all()
            for st in opt.state.values():
                for v in st.values():
                    assert not torch.is_tensor(v) or torch.isfinite(v).all()
            m = opt.measurements()
            assert all(
                0 <= L["active_mask"] <= 1 and L["update_abs_sum"] >= 0
                for L in m["layers"]
            )


def test_float64_with_masking():
    net = mlp(dtype=torch.float64)
    opt = GMAdam(net.parameters(), lr=1e-2, method="m-wgm", lam=0.5)
    train(net, opt, batches(5, dtype=torch.float64))
    assert all(
        p.dtype == torch.float64 and torch.isfinite(p).all() for p in net.parameters()
    )
    assert opt.state[net[0].weight]["momentum"].dtype == torch.float64


def test_mixed_dtypes_in_one_group():
    a = torch.nn.Parameter(torch.randn(4, 3))
    b = torch.nn.Parameter(torch.randn(4, 3, dtype=torch.float64))
    opt = GMAdam([a, b], lr=1e-2, method="m-wgm")
    a.grad, b.grad = torch.randn(4, 3), torch.randn(4, 3, dtype=torch.float64)
    opt.step()
    assert opt.state[a]["momentum"].dtype == torch.float32
    assert opt.state[b]["momentum"].dtype == torch.float64


def test_param_groups_have_their_own_settings():
    net = mlp()
    opt = GMAdam(
        [
            {"params": net[0].parameters(), "method": "wogm"},
            {"params": net[2].parameters(), "lam": 0.9},
        ],
        lr=1e-2,
        method="m-wgm",
        lam=0.5,
    )
    opt.zero_grad()
    (net(batches(1)[0]) ** 2).mean().backward()
    opt.step()
    assert "mask" not in opt.state[net[0].weight]
    assert opt.param_groups[1]["lam"] == 0.9
    assert [g["lam"] for g in opt.measurements()["groups"]] == [0.5, 0.9]


# -- measurements --------------------------------------------------------------------------


def test_measurements_of_wogm_are_the_adam_direction():
    net = mlp()
    opt = GMAdam(net.named_parameters(), lr=1e-3, method="wogm")
    one_step(net, opt, batches(1)[0])
    m = opt.measurements()
    names = [L["name"] for L in m["layers"]]
    assert names == [n for n, _ in net.named_parameters()]
    for L, p in zip(m["layers"], net.parameters(), strict=True):
        expected = adam_direction(opt, p).abs().sum().item()
        assert L["update_abs_sum"] == pytest.approx(expected, rel=1e-4)
        assert (
            L["active_mask"] == 1.0
            and L["active_neurons"] == L["neurons"] == p.shape[0]
        )
    assert m["update_abs_sum"] == pytest.approx(
        sum(L["update_abs_sum"] for L in m["layers"])
    )
    torch.testing.assert_close(
        opt.update_abs_sum()[0],
        torch.tensor([L["update_abs_sum"] for L in m["layers"]], dtype=torch.float64),
    )


def test_measurements_of_a_mask():
    net = mlp()
    opt = GMAdam(net.parameters(), lr=1e-2, method="m-wgm", lam=1.0, zeta=0.5)
    one_step(net, opt, batches(1)[0])
    for L, p in zip(opt.measurements()["layers"], net.parameters(), strict=True):
        mask = opt.state[p]["mask"]
        momentum = opt.state[p]["momentum"]
        assert L["active_mask"] == pytest.approx(mask.mean().item())
        assert L["mean_momentum"] == pytest.approx(momentum.mean().item())
        assert L["active_momentum"] == 1.0  # 0.5·1 + 0.5·M ≥ 0.5 everywhere
        rows = mask.reshape(mask.shape[0], -1).amax(dim=1)
        assert L["active_neurons"] == int(rows.sum())
        u = adam_direction(opt, p)
        assert L["update_abs_sum"] == pytest.approx(
            (momentum * u).abs().sum().item(), rel=1e-4
        )


# -- bad arguments -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(method="sgm"), "method must be one of"),
        (dict(lam=-0.1), "lam must be a finite number >= 0"),
        (dict(lam=float("nan")), "lam must be"),
        (dict(method="am-wgm", lam=1.5), "lam must be in \\[0, 1\\]"),
        (dict(zeta=1.0), "zeta must be a number in \\[0, 1\\)"),
        (dict(zeta=-0.5), "zeta must be"),
        (dict(alpha=-1), "alpha must be"),
        (dict(eta_start=-1), "eta_start must be an integer >= 0 or 'first_success'"),
        (dict(eta_start="first"), "eta_start must be"),
        (dict(eta_repeat=0), "eta_repeat must be an integer >= 1"),
        (dict(eta_repeat=2.5), "eta_repeat must be"),
        (dict(mask_init=2), "mask_init must be a number in \\[0, 1\\]"),
        (dict(placement="weights"), "placement must be one of"),
        (dict(decision="u+w"), "decision must be one of"),
        (dict(threshold="median"), "threshold must be 'mean' or a percentile"),
        (dict(threshold=120), "threshold must be"),
        (dict(rule="best"), "rule must be one of"),
        (dict(lr=-1e-3), "lr must be a number >= 0"),
        (dict(betas=(0.9, 1.0)), "betas must be"),
        (dict(weight_decay=-1), "weight_decay must be"),
        (dict(foreach=True), "unknown argument 'foreach'"),
    ],
)
def test_bad_arguments_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        GMAdam(mlp().parameters(), **kwargs)


def test_bad_group_settings_are_named():
    net = mlp()
    with pytest.raises(ValueError, match="zeta must be"):
        GMAdam([{"params": net[0].parameters(), "zeta": 2.0}], method="m-wgm")


def test_sparse_gradients_are_rejected():
    emb = torch.nn.Embedding(10, 3, sparse=True)
    opt = GMAdam(emb.parameters())
    emb(torch.tensor([1, 2])).sum().backward()
    with pytest.raises(ValueError, match="sparse gradients"):
        opt.step()


def test_complex_parameters_are_rejected():
    with pytest.raises(ValueError, match="complex"):
        GMAdam([torch.nn.Parameter(torch.randn(3, dtype=torch.complex64))])


def test_bad_iteration_reports():
    opt = GMAdam(mlp().parameters(), method="am-wgm")
    with pytest.raises(ValueError, match="mean_reward must be a finite number"):
        opt.end_iteration(mean_reward=float("nan"))
    with pytest.raises(ValueError, match="steps must be"):
        opt.end_iteration(mean_reward=1.0, steps=0)


def test_gradient_monitor_rejects_bad_arguments():
    with pytest.raises(ValueError, match="method must be one of"):
        GradientMonitor(mlp().parameters(), method="adam")


def test_layer_stats_match_measurements():
    net = mlp()
    opt = GMAdam(net.named_parameters(), lr=1e-2, method="f-wgm", lam=1.0, eta_start=0)
    one_step(net, opt, batches(1)[0])
    stats = opt.layer_stats()
    layers = opt.measurements()["layers"]
    for key in (
        "update_abs_sum",
        "active_mask",
        "active_neurons",
        "neurons",
        "mean_momentum",
    ):
        assert stats[key][0].tolist() == pytest.approx([L[key] for L in layers]), key
    assert (stats["active_neurons"] <= stats["neurons"]).all()
    assert stats["active_mask"].min() < 1


# -- many runs in one optimizer (runs=S) ---------------------------------------------

SHAPES = [(10, 29), (10,), (3, 10), (3,)]  # one run's layers


@pytest.fixture
def one_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("placement", ["update", "grad"])
@pytest.mark.parametrize("threshold", ["mean", 30.0])
def test_an_ensemble_is_its_runs_bit_for_bit(method, placement, threshold, one_thread):
    """S runs stacked in one GMAdam(runs=S) give bit for bit the weights,
    masks, M_ζ and λ of S separate GMAdams fed the same gradients; runs end
    their iterations at different steps, run 0 never succeeds (so with
    η_start = first success its schedule never starts), the others at
    different iterations, with different rewards."""
    S, steps = 4, 40
    gen = torch.Generator().manual_seed(0)
    init = [torch.randn((S, *s), generator=gen) * 0.3 for s in SHAPES]
    grads = [
        [torch.randn((S, *s), generator=gen) * 0.1 for s in SHAPES]
        for _ in range(steps)
    ]
    kw = dict(
        lr=1e-2,
        method=method,
        lam=0.7,
        zeta=0.9,
        alpha=0.1,
        eta_start="first_success",
        eta_repeat=2,
        placement=placement,
        threshold=threshold,
    )
    stacked = [torch.nn.Parameter(t.clone()) for t in init]
    ensemble = GMAdam(stacked, runs=S, **kw)
    alone = [[torch.nn.Parameter(t[k].clone()) for t in init] for k in range(S)]
    singles = [GMAdam(ps, **kw) for ps in alone]
    for t in range(steps):
        for i, p in enumerate(stacked):
            p.grad = grads[t][i].clone()
        for k, ps in enumerate(alone):
            for i, p in enumerate(ps):
                p.grad = grads[t][i][k].clone()
        ensemble.step()
        for opt in singles:
            opt.step()
        ended = [k for k in range(S) if (t + k) % (k + 1) == 0]  # run 0 every step
        rewards = [float((t * (k + 3)) % 7) - 3 for k in ended]
        success = [k > 0 and t >= 2 * k for k in ended]
        ensemble.end_iteration(mean_reward=rewards, success=success, runs=ended)
        for k, r, ok in zip(ended, rewards, success, strict=True):
            singles[k].end_iteration(mean_reward=r, success=ok)
        for k in range(S):
            assert ensemble.run_state(k) == singles[k].run_state(), (t, k)
            for p, q in zip(stacked, alone[k], strict=True):
                assert torch.equal(p[k], q), (t, k)
                for key in ("mask", "momentum", "exp_avg", "exp_avg_sq"):
                    if key in singles[k].state[q]:
                        a, b = ensemble.state[p][key][k], singles[k].state[q][key]
                        assert torch.equal(a, b), (t, k, key)
    for k in range(S):
        got, want = ensemble.measurements(k), singles[k].measurements()
        assert got["groups"] == want["groups"]
        for a, b in zip(got["layers"], want["layers"], strict=True):
            for key in ("update_abs_sum", "active_mask", "mean_momentum", "neurons"):
                assert a[key] == pytest.approx(b[key], rel=1e-6), key
    lams = [ensemble.run_state(k)["lam"] for k in range(S)]
    if method == "am-wgm":  # run 0's λ never moved, the others' did
        assert lams[0] == 0.7 and any(lam != 0.7 for lam in lams[1:])
    if method in ("f-wgm", "u-wgm"):  # run 0 never masked, the others did
        recomputations = [ensemble.run_state(k)["recomputations"] for k in range(S)]
        assert recomputations[0] == 0 and min(recomputations[1:]) >= 1
        assert torch.equal(ensemble.state[stacked[0]]["mask"][0], torch.ones(SHAPES[0]))
    if method != "wogm":
        assert (ensemble.state[stacked[0]]["mask"][1:] == 0).any()  # the masks acted


def test_gradient_monitor_ensemble_is_its_runs(one_thread):
    S = 3
    gen = torch.Generator().manual_seed(1)
    w = torch.nn.Parameter(torch.randn(S, 6, 5, generator=gen))
    ws = [torch.nn.Parameter(w[k].detach().clone()) for k in range(S)]
    monitor = GradientMonitor([w], method="m-wgm", lam=0.8, zeta=0.5, runs=S)
    singles = [GradientMonitor([q], method="m-wgm", lam=0.8, zeta=0.5) for q in ws]
    for _ in range(5):
        g = torch.randn(S, 6, 5, generator=gen)
        w.grad = g.clone()
        for k in range(S):
            ws[k].grad = g[k].clone()
            singles[k].step()
        monitor.step()
        for k in range(S):
            assert torch.equal(w.grad[k], ws[k].grad)


def test_runs_argument_is_checked():
    with pytest.raises(ValueError, match="runs must be an integer >= 1"):
        GMAdam([torch.nn.Parameter(torch.ones(2, 3))], runs=0)
    with pytest.raises(ValueError, match="first dimension must be runs=3"):
        GMAdam([torch.nn.Parameter(torch.ones(2, 3))], runs=3)
    opt = GMAdam([torch.nn.Parameter(torch.ones(2, 3))], runs=2, method="am-wgm")
    with pytest.raises(
        ValueError, match=r"runs must be distinct run indices in \[0, 2\)"
    ):
        opt.end_iteration(mean_reward=1.0, runs=[2])
    with pytest.raises(ValueError, match=r"len\(mean_reward\) must be 1"):
        opt.end_iteration(mean_reward=[1.0, 2.0], runs=[0])
    with pytest.raises(ValueError, match="run must be in"):
        opt.measurements(run=2)
    opt.end_iteration(mean_reward=[1.0, 2.0], runs=torch.tensor([0, 1]))
    assert [opt.run_state(k)["eta"] for k in range(2)] == [1, 1]


def test_gradient_monitor_takes_gmadams_defaults():
    import inspect

    from gmrl_lite.optim import GM_DEFAULTS

    sig = inspect.signature(GMAdam).parameters
    assert {k: sig[k].default for k in GM_DEFAULTS} == GM_DEFAULTS
    with pytest.raises(ValueError, match="an argument must be one of"):
        GradientMonitor(mlp().parameters(), lr=0.1)
    with pytest.raises(ValueError, match="placement must be 'grad'"):
        GradientMonitor(mlp().parameters(), placement="update")


def test_the_gm_core_stays_small():
    """optim.py, masks.py and schedule.py together: at most 800 lines."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "gmrl_lite"
    files = ("optim.py", "masks.py", "schedule.py")
    lines = sum(len((root / f).read_text().splitlines()) for f in files)
    assert lines <= 800, f"the GM core is {lines} lines"


def test_bench_gm_prints_its_ratios_last(capsys):
    from gmrl_lite.bench import gm

    assert (
        gm.main(["--seconds", "0.05", "--repeats", "1", "--networks", "robot-cell"])
        == 0
    )
    lines = capsys.readouterr().out.strip().splitlines()
    assert (
        lines[-2].startswith("gm_step_ratio_max=")
        and float(lines[-2].split("=")[1]) > 0
    )
    assert (
        lines[-1].startswith("gm_ensemble_speedup=")
        and float(lines[-1].split("=")[1]) > 0
    )
    table = "\n".join(lines)
    assert all("ensemble-20" in table and m in table for m in METHODS)


def test_the_core_imports_only_torch_numpy_and_gymnasium():
    """`from gmrl_lite import GMAdam` in a fresh interpreter pulls in none of
    the course's or the studies' dependencies (pyproject's extras)."""
    import subprocess
    import sys

    heavy = ("pandas", "scipy", "matplotlib", "dask", "papermill", "pettingzoo",
             "mujoco", "ale_py", "pyarrow", "ipywidgets", "stable_baselines3")  # fmt: skip
    code = (
        "import sys; import gmrl_lite; from gmrl_lite import GMAdam; "
        f"print(','.join(m for m in {heavy!r} if m in sys.modules))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert done.stdout.strip() == ""
