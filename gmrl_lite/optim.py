"""Gradient-monitoring optimizers: `GMAdam`, and `GradientMonitor`, which
masks the gradients of any torch optimizer.  One implementation serves one
run and many (``runs=S``, see GMAdam); the arithmetic is torch's own
`torch._foreach_*` passes and the threshold rule of `gmrl_lite.masks`.
"""

from __future__ import annotations

import copy
import inspect
from collections.abc import Iterable
from typing import Any

import torch
from torch import Tensor
from torch.optim import Optimizer

from gmrl_lite import masks, schedule

METHODS = ("wogm", "f-wgm", "u-wgm", "m-wgm", "am-wgm")
PLACEMENTS = ("update", "grad")
MOMENTUM_METHODS = ("m-wgm", "am-wgm")
ADAM_KWARGS = dict(
    betas=(0.9, 0.999), eps=1e-8, weight_decay=0.0, amsgrad=False, maximize=False
)


def _number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _integer(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _check(ok: bool, name: str, allowed: str, value: Any) -> None:
    if not ok:
        raise ValueError(f"{name} must be {allowed}, got {value!r}")


GM_CHECKS = {  # a param group's GM hyperparameters: (is it allowed, what is)
    "method": (lambda v: v in METHODS, f"one of {METHODS}"),
    "lam": (lambda v: _number(v) and 0 <= v < float("inf"), "a finite number >= 0"),
    "zeta": (lambda v: _number(v) and 0 <= v < 1, "a number in [0, 1)"),
    "alpha": (lambda v: _number(v) and 0 <= v <= 1, "a number in [0, 1]"),
    "mask_init": (lambda v: _number(v) and 0 <= v <= 1, "a number in [0, 1]"),
    "eta_start": (
        lambda v: v == "first_success" or (_integer(v) and v >= 0),
        "an integer >= 0 or 'first_success'",
    ),
    "eta_repeat": (lambda v: _integer(v) and v >= 1, "an integer >= 1"),
    "placement": (lambda v: v in PLACEMENTS, f"one of {PLACEMENTS}"),
    "decision": (lambda v: v in masks.DECISIONS, f"one of {masks.DECISIONS}"),
    "threshold": (
        lambda v: v == "mean" or (_number(v) and 0 <= v <= 100),
        "'mean' or a percentile in [0, 100]",
    ),
    "rule": (lambda v: v in schedule.RULES, f"one of {schedule.RULES}"),
    "runs": (lambda v: _integer(v) and v >= 1, "an integer >= 1"),
}
ADAM_CHECKS = {
    "lr": (lambda v: _number(v) and v >= 0, "a number >= 0"),
    "betas": (
        lambda v: (
            isinstance(v, tuple | list)
            and len(v) == 2
            and all(_number(b) and 0 <= b < 1 for b in v)
        ),
        "a pair of numbers in [0, 1)",
    ),
    "eps": (lambda v: _number(v) and v >= 0, "a number >= 0"),
    "weight_decay": (lambda v: _number(v) and v >= 0, "a number >= 0"),
}


def _validate(group: dict, checks: dict) -> None:
    """Range-check the hyperparameters of a param group, and its parameters."""
    for key, (ok, allowed) in checks.items():
        _check(ok(group[key]), key, allowed, group[key])
    if group["method"] == "am-wgm":
        lam = group["lam"]
        _check(lam <= 1, "lam", "in [0, 1] for am-wgm (it is clamped there)", lam)
    runs = group["runs"]
    for p in group["params"]:
        _check(not p.is_complex(), "params", "real tensors (not complex)", p.dtype)
        stacked = runs == 1 or (p.dim() >= 1 and p.shape[0] == runs)
        where = "every parameter's first dimension"
        _check(stacked, where, f"runs={runs} (the runs it stacks)", tuple(p.shape))


def _run_sums(xs: list[Tensor], runs: int, absolute: bool = False) -> Tensor:
    """Σ x (or Σ|x|) per run and tensor, one segment sum: float64, (runs, len(xs))."""
    flat = masks.flatten(xs).to(torch.float64)  # may be a view of xs: no in-place op
    flat = flat.abs() if absolute else flat
    lengths = masks.segment_lengths(tuple(x.numel() for x in xs), runs)
    return torch.segment_reduce(flat, "sum", lengths=lengths).reshape(-1, runs).T


def _per_run(value: Any, n: int, name: str) -> list:
    """`value` as a list of n values: one per run given, or one for all."""
    if hasattr(value, "tolist"):  # a tensor or an array
        value = value.tolist()
    if isinstance(value, list | tuple):
        _check(len(value) == n, f"len({name})", f"{n} (one per run)", len(value))
        return list(value)
    return [value] * n


class _GMBase(Optimizer):
    """What GMAdam and GradientMonitor share: GM hyperparameters per param
    group, the per-run schedule, the masks and the measurements."""

    _checks = GM_CHECKS  # the hyperparameters a param group has
    _moments: tuple[str, ...] = ()  # the optimizer's state per parameter

    def __init__(self, params: Iterable, defaults: dict) -> None:
        self._last: dict[int, tuple] = {}  # what measuring the last step needs
        super().__init__(params, defaults)

    def add_param_group(self, param_group: dict) -> None:
        super().add_param_group(param_group)
        group = self.param_groups[-1]
        _validate(group, self._checks)
        runs = {g["runs"] for g in self.param_groups}
        _check(len(runs) == 1, "runs", "the same in every param group", sorted(runs))
        fresh = schedule.new_state(group["eta_start"], group["lam"])
        group.setdefault("gm_state", [dict(fresh) for _ in range(group["runs"])])

    @property
    def runs(self) -> int:
        """S, the number of independent runs each parameter stacks."""
        return self.param_groups[0]["runs"]

    def run_state(self, run: int = 0, group: int = 0) -> dict:
        """The schedule of one run of one param group: its λ now, η, η_start,
        mask recomputations and λ updates (a live dict: read, do not write)."""
        return self.param_groups[group]["gm_state"][run]

    def state_dict(self) -> dict[str, Any]:
        sd = super().state_dict()
        for g in sd["param_groups"]:
            g["gm_state"] = copy.deepcopy(g["gm_state"])
        return sd

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        super().load_state_dict(state_dict)
        for group in self.param_groups:
            _validate(group, self._checks)
        self._last.clear()

    # -- the iteration-level schedule ----------------------------------------
    def end_iteration(
        self,
        mean_reward: Any = None,
        success: Any = False,
        steps: Any = 1,
        runs: Any = None,
    ) -> None:
        """Tell the optimizer that a training iteration (an episode, a
        rollout) ended: its mean reward per step, whether it succeeded, and
        how many steps it had (which weights its reward in AM-WGM's window).
        `runs`: which runs ended one (indices; default all); each other
        argument is one value for all of them or one per run named."""
        S = self.runs
        if runs is None:
            index = list(range(S))
        else:
            runs = runs.tolist() if hasattr(runs, "tolist") else list(runs)
            index = [int(r) for r in runs]
            ok = all(0 <= k < S for k in index) and len(set(index)) == len(index)
            _check(ok, "runs", f"distinct run indices in [0, {S})", runs)
        n = len(index)
        rewards = _per_run(mean_reward, n, "mean_reward")
        successes = _per_run(success, n, "success")
        lengths = _per_run(steps, n, "steps")
        for r, s in zip(rewards, lengths, strict=True):
            finite = r is None or float("-inf") < float(r) < float("inf")
            _check(finite, "mean_reward", "a finite number or None", r)
            _check(_number(s) and s > 0, "steps", "a number > 0", s)
        for group in self.param_groups:
            for k, r, ok, s in zip(index, rewards, successes, lengths, strict=True):
                st = group["gm_state"][k]
                schedule.end_iteration(st, group, r, bool(ok), float(s))

    # -- the mask ------------------------------------------------------------
    def _init_state(self, group: dict, params: list[Tensor]) -> list[dict]:
        """The state of each parameter, made on its first step."""
        states = []
        for p in params:
            st = self.state[p]
            if not st:
                st["step"] = 0
                amsgrad = ("max_exp_avg_sq",) if group.get("amsgrad") else ()
                for key in (*self._moments, *amsgrad):
                    st[key] = torch.zeros_like(p, memory_format=torch.preserve_format)
                if group["method"] != "wogm":
                    st["mask"] = torch.ones_like(p, memory_format=torch.preserve_format)
                if group["method"] in MOMENTUM_METHODS:
                    st["momentum"] = torch.full_like(p, float(group["mask_init"]))
            states.append(st)
        return states

    def _mask(
        self, group: dict, states: list[dict], signal: Any, weights: list[Tensor]
    ) -> list[Tensor] | None:
        """Make the masks that are due from D(signal, W) and return the
        effective masks M_eff (M, or M_ζ), or None where no run masks yet.
        `signal` is a list of tensors, or a function that makes it (called
        only when a mask is due)."""
        method, S, sched = group["method"], group["runs"], group["gm_state"]
        if method == "wogm":
            return None
        momentum = method in MOMENTUM_METHODS
        due = [True] * S if momentum else [st["mask_due"] for st in sched]
        held = [st["mask"] for st in states]
        if any(due):
            for st, now in zip(sched, due, strict=True):
                if now and method == "u-wgm" and st["recomputations"] >= 1:
                    st["lam"] = st["lam"] / 2
            xs = signal() if callable(signal) else signal
            d = masks.decision_matrix(
                masks.flatten(xs), masks.flatten(weights), group["decision"]
            ).to(torch.float64)  # exact; μ and the comparison are float64
            lengths = masks.segment_lengths(tuple(w.numel() for w in weights), S)
            lams = [st["lam"] for _ in weights for st in sched]  # per segment
            lam_mu = masks.thresholds(d, lengths, group["threshold"])
            lam_mu.mul_(torch.tensor(lams, dtype=torch.float64))
            new = masks.heaviside_mask(d, lam_mu, lengths)
            if not all(due):  # only the due runs' masks change
                keep = torch.tensor(due).repeat(len(weights))
                keep = torch.repeat_interleave(keep, lengths, output_size=d.numel())
                new = torch.where(keep, new, masks.flatten(held).bool())
            torch._foreach_copy_(held, masks.unflatten(new, held))
            if not momentum:
                for st, now in zip(sched, due, strict=True):
                    if now:
                        st["mask_due"] = False
                        st["recomputations"] += 1
        if momentum:
            momenta = [st["momentum"] for st in states]
            torch._foreach_lerp_(momenta, held, 1.0 - group["zeta"])  # exact at 0, 1
            return momenta
        if not any(st["recomputations"] for st in sched):
            return None  # no mask before η_start (every mask is still 1)
        return held

    @torch.no_grad()
    def step(self, closure=None):  # noqa: ANN001 - torch's signature
        """One step over every parameter that has a gradient (GMAdam: the
        masked Adam step; GradientMonitor: mask the gradients)."""
        loss = None
        if closure is not None:
            with torch.enable_grad():
                loss = closure()
        for index, group in enumerate(self.param_groups):
            params = [p for p in group["params"] if p.grad is not None]
            if not params:
                continue
            if any(p.grad.is_sparse for p in params):
                raise ValueError(
                    f"{type(self).__name__} does not support sparse gradients"
                )
            states = self._init_state(group, params)
            self._last[index] = (
                params,
                states,
                *self._step_group(group, params, states),
            )
        return loss

    def _step_group(
        self, group: dict, params: list[Tensor], states: list[dict]
    ) -> tuple:
        raise NotImplementedError

    # -- measurements ----------------------------------------------------------
    def layer_stats(self) -> dict[str, Tensor]:
        """SPEC §1.7 of the last step per run and layer: float64 tensors of
        shape (runs, layers), layers in `measurements()` order (every
        parameter that stepped, group by group); see `measurements`."""
        S, parts = self.runs, []
        for index in sorted(self._last):
            params, states = self._last[index][:2]
            update = self._update_sums(index)
            sizes = torch.tensor([p.numel() // S for p in params], dtype=torch.float64)
            # a row (output neuron) of one run's layer: an index of its first dim
            one_run = [p[0] if S > 1 else p for p in params]
            rows = [q.shape[0] if q.dim() else 1 for q in one_run]
            neurons = torch.tensor(rows, dtype=torch.float64).expand(S, -1).clone()
            active, active_neurons = torch.ones_like(update), neurons
            if "mask" in states[0]:
                held = [st["mask"] for st in states]
                active = _run_sums(held, S) / sizes
                on = [
                    (m.reshape(S, r, -1).amax(2) > 0)
                    for m, r in zip(held, rows, strict=True)
                ]
                active_neurons = torch.stack(
                    [a.sum(1, dtype=torch.float64) for a in on], 1
                )
            mean_momentum = active_momentum = active
            if "momentum" in states[0]:
                momenta = [st["momentum"] for st in states]
                mean_momentum = _run_sums(momenta, S) / sizes
                halves = [(m >= 0.5).to(m.dtype) for m in momenta]
                active_momentum = _run_sums(halves, S) / sizes
            parts.append(
                dict(
                    update_abs_sum=update,
                    active_mask=active,
                    active_momentum=active_momentum,
                    mean_momentum=mean_momentum,
                    active_neurons=active_neurons,
                    neurons=neurons,
                )
            )
        if not parts:
            return {}
        return {k: torch.cat([part[k] for part in parts], 1) for k in parts[0]}

    def _update_sums(self, index: int) -> Tensor:
        """Σ|M_eff ∘ u| of group `index`'s last step, (runs, layers)."""
        signal, dens, scales = self._last[index][2:]
        x = signal if dens is None else torch._foreach_div(signal, dens)
        scale = torch.tensor(scales, dtype=torch.float64)
        return _run_sums(x, self.runs, absolute=True) * scale

    def update_abs_sum(self) -> Tensor:
        """Σ|M_eff ∘ u| of the last step per run and layer, shape (runs, layers);
        cheap enough to call at every step (the rest of `layer_stats` is not)."""
        parts = [self._update_sums(i) for i in sorted(self._last)]
        return torch.cat(parts, 1) if parts else torch.zeros(self.runs, 0)

    def measurements(self, run: int = 0) -> dict[str, Any]:
        """SPEC §1.7 after the last step, for one run, as plain numbers.

        Per layer: `update_abs_sum` Σ|M_eff∘u| (the masked Adam direction, or
        the masked gradient for placement="grad": the paper's "gradients
        propagating"), `active_mask` (share of entries with M = 1),
        `active_momentum` (share with M_ζ ≥ 0.5; equals active_mask without a
        momentum matrix), `mean_momentum` (mean of M_ζ: the share of the
        update let through), `active_neurons`/`neurons` (rows with any M = 1;
        a row is an output neuron of a weight matrix, or one entry of a bias).
        Also λ, η and the number of mask recomputations of each group.
        """
        _check(0 <= run < self.runs, "run", f"in [0, {self.runs})", run)
        stats = {k: v[run].tolist() for k, v in self.layer_stats().items()}
        layers, i = [], 0
        for gi in sorted(self._last):
            group = self.param_groups[gi]
            names = group.get("param_names")
            position = {id(q): j for j, q in enumerate(group["params"])}
            for p in self._last[gi][0]:
                pi = position[id(p)]
                row = {
                    "name": names[pi] if names else f"group{gi}.param{pi}",
                    "numel": p.numel() // self.runs,
                }
                row.update({k: v[i] for k, v in stats.items()})
                row["active_neurons"] = int(row["active_neurons"])
                row["neurons"] = int(row["neurons"])
                row["lam"] = group["gm_state"][run]["lam"]
                layers.append(row)
                i += 1
        keys = ("lam", "eta", "recomputations", "lam_updates")
        groups = [
            {"eta_start": st["start"], **{k: st[k] for k in keys}}
            for st in (g["gm_state"][run] for g in self.param_groups)
        ]
        return {
            "lam": groups[0]["lam"],
            "eta": groups[0]["eta"],
            "update_abs_sum": sum(L["update_abs_sum"] for L in layers),
            "groups": groups,
            "layers": layers,
        }


class GMAdam(_GMBase):
    r"""Adam with gradient monitoring (GM): WOGM, F-WGM, U-WGM, M-WGM, AM-WGM.

    For each parameter tensor ("layer") W with gradient g, at step t
    (SPEC §1; the paper's eq. 3–5 and Algorithms 1–2):

    .. math::
        \begin{aligned}
        & m_t = \beta_1 m_{t-1} + (1-\beta_1) g_t,\quad
          v_t = \beta_2 v_{t-1} + (1-\beta_2) g_t^2
          \qquad\text{(raw, unmasked } g\text{)} \\
        & u_t = \hat m_t / (\sqrt{\hat v_t} + \epsilon) \\
        & D_t = |u_t / W_t| \;\;(\text{or } |W_t/u_t|,\ |u_t \circ W_t|),\quad
          \mu_t = \operatorname{mean}(D_t) \;(\text{or a percentile}) \\
        & M = H(D_t - \lambda \mu_t),\quad H(x) = 1 \text{ for } x \ge 0 \text{ else } 0 \\
        & \text{F-WGM, U-WGM: } M \text{ recomputed at } \eta = \eta_{start} + k\,\eta_{repeat},
          \text{ held in between, none before } \eta_{start};
          \text{ U-WGM: } \lambda \leftarrow \lambda/2 \text{ at each recomputation after the first} \\
        & \text{M-WGM, AM-WGM: } M \text{ every step},\quad
          M_\zeta \leftarrow \zeta M_\zeta + (1-\zeta) M,\quad M_\zeta(0) = \text{mask\_init} \\
        & \text{AM-WGM: at } \eta \ge \eta_{start},\ (\eta-\eta_{start}) \bmod \eta_{repeat} = 0:
          \lambda \leftarrow \operatorname{clamp}(\lambda \mp \alpha, 0, 1) \text{ (see schedule.adapt\_lambda)} \\
        & W_{t} = W_{t-1} - \text{lr}\,(M_{\text{eff}} \circ u_t),\qquad
          M_{\text{eff}} = M \text{ (F/U)},\ M_\zeta \text{ (M/AM)},\ 1 \text{ (WOGM)}
        \end{aligned}

    With ``placement="grad"`` the mask is computed from and applied to g
    instead (D = |g/W|, ...), and Adam then steps on the masked gradient;
    note that a zeroed gradient does not freeze a weight under Adam, since
    its moments keep moving it.

    The threshold (`gmrl_lite.masks`): μ of a run is one float64 mean (or
    percentile) over that run's slice of the layer, and D is compared with
    λμ in float64.  D is computed from m_t / (√v̂_t + ε), which is u_t
    times the positive bias correction (1 − β₁ᵗ): a mean or percentile
    threshold does not see a common positive factor, so the mask is that of
    the formula (up to rounding, and to DIV_EPS beside |u| in ``"w/u"``).  Adam's arithmetic is `torch.optim.Adam`'s, op for op
    (``foreach``), and the step is ``W ← W − lr/(1−β₁ᵗ) · (M_eff ∘ m) /
    (√v̂ + ε)``: with λ = 0 (M = 1) and ``mask_init=1`` every method is bit
    for bit ``torch.optim.Adam``, whatever its Adam options.

    **Many runs**: with ``runs=S`` each parameter stacks S independent runs
    along its first dimension (S seeds of one network as one batched
    network), each with its own μ, mask, M_ζ, λ and schedule: (on one torch
    thread) every run's weights, masks and λ are bit for bit those of S
    separate optimizers fed the same gradients.  η advances only through
    :meth:`end_iteration` (which runs ended an episode or rollout).

    Args:
        params: parameters, named parameters, or param-group dicts.
        lr: learning rate (the paper: 1e-3 WOGM, 2e-3 GM on the robot cell).
        method: one of ``"wogm"``, ``"f-wgm"``, ``"u-wgm"``, ``"m-wgm"``, ``"am-wgm"``.
        lam: λ ≥ 0, the learning factor scaling the threshold (0.5 in the paper).
        zeta: ζ in [0, 1), the masking momentum (0.999 robot cell).
        alpha: α in [0, 1], AM-WGM's change of λ (0.001 robot cell).
        eta_start: first schedule point (an iteration count) or ``"first_success"``.
        eta_repeat: iterations between schedule points, ≥ 1.
        mask_init: initial value of M_ζ, in [0, 1] (1 MuJoCo, 0 Atari).
        placement: ``"update"`` (mask Adam's u, the paper) or ``"grad"`` (mask g).
        decision: ``"u/w"``, ``"w/u"`` or ``"u*w"``.
        threshold: ``"mean"`` or a percentile in [0, 100].
        rule: AM-WGM rule, ``"improvement"`` (default: sign-safe) or ``"paper"``.
        runs: S ≥ 1, the independent runs every parameter stacks (dim 0).
        **adam_kwargs: ``betas``, ``eps``, ``weight_decay`` (L2, as Adam),
            ``amsgrad``, ``maximize``.

    Example:
        >>> import torch
        >>> from gmrl_lite import GMAdam
        >>> w = torch.nn.Parameter(torch.randn(3, 4, 5))  # 3 runs of a 4×5 layer
        >>> opt = GMAdam([w], lr=1e-2, method="m-wgm", runs=3)
        >>> w.pow(2).sum().backward(); opt.step()
        >>> opt.end_iteration(mean_reward=[1.0, 0.5], runs=[0, 2])
        >>> [opt.run_state(k)["eta"] for k in range(3)]
        [1, 0, 1]
    """

    _checks = {**GM_CHECKS, **ADAM_CHECKS}
    _moments = ("exp_avg", "exp_avg_sq")

    def __init__(
        self,
        params: Iterable,
        lr: float = 1e-3,
        method: str = "m-wgm",
        lam: float = 0.5,
        zeta: float = 0.999,
        alpha: float = 0.001,
        eta_start: int | str = 0,
        eta_repeat: int = 1,
        mask_init: float = 1.0,
        placement: str = "update",
        decision: str = "u/w",
        threshold: str | float = "mean",
        rule: str = "improvement",
        runs: int = 1,
        **adam_kwargs: Any,
    ) -> None:
        unknown = sorted(set(adam_kwargs) - set(ADAM_KWARGS))
        if unknown:
            raise ValueError(
                f"unknown argument {unknown[0]!r}: GMAdam takes, besides its GM "
                f"arguments, the Adam arguments {sorted(ADAM_KWARGS)}"
            )
        lr = float(lr) if isinstance(lr, Tensor) else lr
        gm = {k: v for k, v in locals().items() if k in GM_CHECKS}
        defaults = dict(lr=lr, **gm, **{**ADAM_KWARGS, **adam_kwargs})
        if isinstance(defaults["betas"], list):
            defaults["betas"] = tuple(defaults["betas"])
        super().__init__(params, defaults)

    def _step_group(
        self, group: dict, params: list[Tensor], states: list[dict]
    ) -> tuple:
        """The masked Adam step of one group; returns what measuring it
        needs: the signal, its divisors (or None) and scales per layer."""
        beta1, beta2 = group["betas"]
        lr, placement = group["lr"], group["placement"]
        grads = [p.grad for p in params]
        if group["maximize"]:
            grads = torch._foreach_neg(grads)
        if group["weight_decay"] != 0:
            grads = torch._foreach_add(grads, params, alpha=group["weight_decay"])
        signal = None
        if placement == "grad":
            effective = self._mask(group, states, grads, params)
            if effective is not None:
                grads = torch._foreach_mul(grads, effective)
            signal = grads

        # Adam, as torch.optim.Adam (foreach) writes it
        for st in states:
            st["step"] += 1
        bias_correction1 = [1 - beta1 ** st["step"] for st in states]
        bias_correction2 = [1 - beta2 ** st["step"] for st in states]
        exp_avgs = [st["exp_avg"] for st in states]
        exp_avg_sqs = [st["exp_avg_sq"] for st in states]
        torch._foreach_lerp_(exp_avgs, grads, 1 - beta1)
        torch._foreach_mul_(exp_avg_sqs, beta2)
        torch._foreach_addcmul_(exp_avg_sqs, grads, grads, 1 - beta2)
        if group["amsgrad"]:
            max_sqs = [st["max_exp_avg_sq"] for st in states]
            torch._foreach_maximum_(max_sqs, exp_avg_sqs)
            denom = torch._foreach_sqrt(max_sqs)
        else:
            denom = torch._foreach_sqrt(exp_avg_sqs)
        torch._foreach_div_(denom, [bc**0.5 for bc in bias_correction2])
        torch._foreach_add_(denom, group["eps"])
        step_size = [lr / bc for bc in bias_correction1]

        numerator = exp_avgs
        if placement == "update":

            def direction() -> list[Tensor]:  # m / (√v̂ + ε) = (1 − β₁ᵗ) u
                return torch._foreach_div(exp_avgs, denom)

            effective = self._mask(group, states, direction, params)
            if effective is not None:
                numerator = torch._foreach_mul(exp_avgs, effective)
        # W ← W − lr/(1 − β₁ᵗ) · (M_eff ∘ m) / (√v̂ + ε)  =  W − lr · M_eff ∘ u
        torch._foreach_addcdiv_(params, numerator, denom, [-s for s in step_size])
        if signal is None:  # measured on request: Σ|M_eff ∘ m / denom| / (1 − β₁ᵗ)
            return numerator, denom, [1 / bc for bc in bias_correction1]
        return signal, None, [1.0] * len(params)


_GMADAM_ARGS = inspect.signature(GMAdam).parameters
GM_DEFAULTS = {k: _GMADAM_ARGS[k].default for k in GM_CHECKS if k != "placement"}
"""GMAdam's GM arguments and their defaults (GradientMonitor's too)."""


class GradientMonitor(_GMBase):
    """Gradient monitoring for any torch optimizer: masks `.grad` in place.

    Call :meth:`step` after ``loss.backward()`` and before the optimizer's
    own ``step()``; call :meth:`end_iteration` at the end of each episode or
    rollout.  The mask is computed from the gradient (D = |g/W| by default)
    with the same schedules and code as GMAdam (``placement="grad"``).  The
    monitor changes no weight itself; with a momentum optimizer (Adam, SGD
    with momentum) a masked-out weight still moves with its moments.

    Example:
        >>> import torch
        >>> from gmrl_lite import GradientMonitor
        >>> net = torch.nn.Linear(4, 3)
        >>> opt = torch.optim.SGD(net.parameters(), lr=0.1)
        >>> monitor = GradientMonitor(net.parameters(), method="m-wgm", lam=0.5, zeta=0.9)
        >>> net(torch.randn(8, 4)).pow(2).mean().backward()
        >>> monitor.step(); opt.step()
        >>> 0.0 <= monitor.measurements()["layers"][0]["active_mask"] <= 1.0
        True
    """

    def __init__(self, params: Iterable, **gm_kwargs: Any) -> None:
        """`gm_kwargs`: GMAdam's GM arguments, with their defaults (the
        placement is "grad")."""
        unknown = sorted(set(gm_kwargs) - set(GM_DEFAULTS) - {"placement"})
        _check(not unknown, "an argument", f"one of {sorted(GM_DEFAULTS)}", unknown)
        _check(
            gm_kwargs.get("placement", "grad") == "grad",
            "placement",
            "'grad'",
            gm_kwargs.get("placement"),
        )
        # lr is unused; it lets torch's lr schedulers attach without error
        defaults = dict(lr=0.0, **{**GM_DEFAULTS, **gm_kwargs, "placement": "grad"})
        super().__init__(params, defaults)

    def _step_group(
        self, group: dict, params: list[Tensor], states: list[dict]
    ) -> tuple:
        """Mask the gradients of the group's parameters in place."""
        grads = [p.grad for p in params]
        effective = self._mask(group, states, grads, params)
        if effective is not None:
            torch._foreach_mul_(grads, effective)
        kept = torch._foreach_abs(grads)  # |M_eff ∘ g|, kept for the measurements
        return kept, None, [1.0] * len(params)
