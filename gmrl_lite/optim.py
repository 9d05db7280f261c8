"""Gradient-monitoring optimizers: `GMAdam`, and `GradientMonitor`, which
masks the gradients of any torch optimizer.

Both keep the state of each param group's parameters in a few *flat*
buffers (one per dtype/device/step count), so a masked step over a whole
network is a fixed handful of tensor operations instead of a Python loop
over layers; the per-parameter entries of `optimizer.state` are views into
those buffers, so `state_dict()` looks like torch's Adam plus `mask` and
`momentum` entries.  A bucket of few large layers is not gathered: its
gradients and weights are read where they are, and GMAdam's masked step runs
in two fused passes per layer (`gmrl_lite.kernels`); with λ > 0 the first
pass updates Adam's moments too.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable
from typing import Any

import torch
from torch import Tensor
from torch.optim import Optimizer

from gmrl_lite import kernels, schedule
from gmrl_lite.masks import (
    DECISIONS,
    DIV_EPS,
    Segments,
    decision_matrix,
    heaviside_mask,
    segment_threshold,
)

METHODS = ("wogm", "f-wgm", "u-wgm", "m-wgm", "am-wgm")
PLACEMENTS = ("update", "grad")
ADAM_KWARGS = {
    "betas": (0.9, 0.999),
    "eps": 1e-8,
    "weight_decay": 0.0,
    "amsgrad": False,
    "maximize": False,
}
MOMENTUM_METHODS = ("m-wgm", "am-wgm")
SCHEDULED_METHODS = ("f-wgm", "u-wgm")


def _fail(name: str, allowed: str, value: Any) -> None:
    raise ValueError(f"{name} must be {allowed}, got {value!r}")


def _validate_gm(group: dict) -> None:
    """Check every gradient-monitoring hyperparameter of a param group."""
    method = group["method"]
    if method not in METHODS:
        _fail("method", f"one of {METHODS}", method)
    lam = group["lam"]
    if (
        isinstance(lam, bool)
        or not isinstance(lam, int | float)
        or not lam >= 0
        or lam == float("inf")
    ):
        _fail("lam", "a finite number >= 0", lam)
    if method == "am-wgm" and lam > 1:
        _fail("lam", "in [0, 1] for am-wgm (it is clamped there)", lam)
    zeta = group["zeta"]
    if isinstance(zeta, bool) or not isinstance(zeta, int | float) or not 0 <= zeta < 1:
        _fail("zeta", "a number in [0, 1)", zeta)
    alpha = group["alpha"]
    if (
        isinstance(alpha, bool)
        or not isinstance(alpha, int | float)
        or not 0 <= alpha <= 1
    ):
        _fail("alpha", "a number in [0, 1]", alpha)
    start = group["eta_start"]
    if start != "first_success" and (
        isinstance(start, bool) or not isinstance(start, int) or start < 0
    ):
        _fail("eta_start", "an integer >= 0 or 'first_success'", start)
    repeat = group["eta_repeat"]
    if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
        _fail("eta_repeat", "an integer >= 1", repeat)
    init = group["mask_init"]
    if (
        isinstance(init, bool)
        or not isinstance(init, int | float)
        or not 0 <= init <= 1
    ):
        _fail("mask_init", "a number in [0, 1]", init)
    if group["placement"] not in PLACEMENTS:
        _fail("placement", f"one of {PLACEMENTS}", group["placement"])
    if group["decision"] not in DECISIONS:
        _fail("decision", f"one of {DECISIONS}", group["decision"])
    thr = group["threshold"]
    if thr != "mean" and (
        isinstance(thr, bool) or not isinstance(thr, int | float) or not 0 <= thr <= 100
    ):
        _fail("threshold", "'mean' or a percentile in [0, 100]", thr)
    if group["rule"] not in schedule.RULES:
        _fail("rule", f"one of {schedule.RULES}", group["rule"])


def _validate_adam(group: dict) -> None:
    lr = float(group["lr"])
    if not 0.0 <= lr:
        _fail("lr", "a number >= 0", group["lr"])
    betas = group["betas"]
    if not (
        isinstance(betas, tuple | list)
        and len(betas) == 2
        and all(0 <= b < 1 for b in betas)
    ):
        _fail("betas", "a pair of numbers in [0, 1)", betas)
    if not group["eps"] >= 0:
        _fail("eps", "a number >= 0", group["eps"])
    if not group["weight_decay"] >= 0:
        _fail("weight_decay", "a number >= 0", group["weight_decay"])


class _Bucket:
    """Parameters of one group sharing dtype, device and step count, with
    their optimizer state in flat buffers (state[p][key] are views)."""

    def __init__(
        self, params: list[Tensor], state: dict, keys: dict[str, float]
    ) -> None:
        self.params = params
        self.sizes = [p.numel() for p in params]
        p0 = params[0]
        n = sum(self.sizes)
        self.segments = Segments(self.sizes, p0.device)
        rows = [p.shape[0] if p.dim() > 0 and p.numel() > 0 else 1 for p in params]
        self.rows_per_layer = torch.tensor(rows, device=p0.device)
        self.row_lengths = torch.tensor(
            [
                n // r
                for p, r in zip(params, rows, strict=True)
                for n in [p.numel()]
                for _ in range(r)
            ],
            device=p0.device,
        )
        self.flat: dict[str, Tensor] = {}
        for key, fill in keys.items():
            parts = [
                state[p][key].reshape(-1)
                if key in state[p]
                else torch.full((p.numel(),), fill, dtype=p.dtype, device=p.device)
                for p in params
            ]
            flat = torch.cat(parts) if len(parts) > 1 else parts[0].clone()
            self.flat[key] = flat
            for p, view in zip(params, self.views(flat), strict=True):
                state[p][key] = view
        self.states = [state[p] for p in params]
        self.step = self.states[0].get("step", 0)
        for st in self.states:
            st["step"] = self.step

        def buffer() -> Tensor:
            return torch.empty(n, dtype=p0.dtype, device=p0.device)

        # scratch space reused at every step: no large allocation in the hot path
        self.g, self.w, self.denom, self.dir, self.d, self.work = (
            buffer() for _ in range(6)
        )
        self.g_views, self.w_views = self.views(self.g), self.views(self.w)
        self.mu = torch.empty(len(params), dtype=p0.dtype)  # λμ per layer (kernels)
        self.work_views = self.views(self.work)
        self.denom_views = self.views(self.denom)
        self.exp_avg_views = (
            self.views(self.flat["exp_avg"]) if "exp_avg" in self.flat else None
        )
        self.exp_avg_sq_views = (
            self.views(self.flat["exp_avg_sq"]) if "exp_avg_sq" in self.flat else None
        )
        self.arrays: dict[str, list] | None = None  # numpy views, for the kernels
        self.flat_np: dict[str, Any] | None = None
        self.effective_views = {
            key: self.views(self.flat[key])
            for key in ("mask", "momentum")
            if key in self.flat
        }
        self._signal_abs = torch.zeros(len(params), dtype=p0.dtype, device=p0.device)
        self.step_abs: Tensor | None = None
        self.lazy: tuple | None = (
            None  # what measuring the last step needs, until asked
        )

    @property
    def signal_abs(self) -> Tensor:
        """Σ|M_eff ∘ x| per layer of the last step; computed on first request
        (from buffers that stay valid until the next step), so a step that is
        not measured does not pay for it."""
        if self.lazy is not None:
            bias_correction1, lr, effective = self.lazy
            # u · (1 − β₁ᵗ) = m / denom, from the buffers of the last step
            magnitude = torch.div(self.flat["exp_avg"], self.denom, out=self.dir).abs_()
            sums = (
                self.segments.dots(magnitude, effective)
                if effective is not None
                else self.segments.sums(magnitude)
            )
            self._signal_abs = sums.div_(bias_correction1)
            self.step_abs = self._signal_abs * lr
            self.lazy = None
        return self._signal_abs

    @signal_abs.setter
    def signal_abs(self, value: Tensor) -> None:
        self._signal_abs, self.lazy = value, None

    def views(self, flat: Tensor) -> list[Tensor]:
        return [
            v.view_as(p)
            for v, p in zip(flat.split(self.sizes), self.params, strict=True)
        ]

    def stats(self) -> dict[str, Tensor]:
        """SPEC §1.7 per layer of this bucket, as tensors of one entry per layer."""
        sizes = self.segments.lengths.to(self._signal_abs.dtype)
        signal = self.signal_abs  # first: it may fill step_abs
        mask, momentum = self.flat.get("mask"), self.flat.get("momentum")
        if mask is None:
            active = torch.ones_like(sizes)
            neurons = self.rows_per_layer.to(sizes.dtype)
        else:
            active = self.segments.sums(mask) / sizes
            row_any = torch.segment_reduce(mask, "max", lengths=self.row_lengths)
            neurons = torch.segment_reduce(row_any, "sum", lengths=self.rows_per_layer)
        if momentum is None:
            active_momentum = mean_momentum = active
        else:
            active_momentum = (
                self.segments.sums((momentum >= 0.5).to(momentum.dtype)) / sizes
            )
            mean_momentum = self.segments.sums(momentum) / sizes
        return {
            "update_abs_sum": signal,
            "step_abs_sum": self.step_abs
            if self.step_abs is not None
            else torch.full_like(sizes, float("nan")),
            "active_mask": active,
            "active_momentum": active_momentum,
            "mean_momentum": mean_momentum,
            "active_neurons": neurons,
            "neurons": self.rows_per_layer.to(sizes.dtype),
        }

    def layer_arrays(self) -> dict[str, list]:
        """Per layer, numpy views of the flat buffers the fused kernels use."""
        if self.arrays is None:
            self.arrays = {
                key: [kernels.array(v) for v in self.views(flat)]
                for key, flat in self._named().items()
            }
        return self.arrays

    def flat_arrays(self) -> dict[str, Any]:
        """Numpy views of the whole flat buffers, and the layer lengths."""
        if self.flat_np is None:
            self.flat_np = {k: kernels.array(v) for k, v in self._named().items()}
            self.flat_np["w"] = kernels.array(self.w)
            self.flat_np["mu"] = kernels.array(self.mu)
            self.flat_np["lengths"] = self.segments.lengths.cpu().numpy()
        return self.flat_np

    def _named(self) -> dict[str, Tensor]:
        return {"d": self.d, "denom": self.denom, "work": self.work, **self.flat}

    def gather(self, tensors: list[Tensor], views: list[Tensor], out: Tensor) -> Tensor:
        """The tensors, flattened: copied into `out` (through its `views`), or
        a view of the tensor itself when there is only one."""
        if len(tensors) == 1:
            return tensors[0].reshape(-1)
        torch._foreach_copy_(views, tensors)
        return out


class _GMBase(Optimizer):
    """What GMAdam and GradientMonitor share: param groups with GM
    hyperparameters and a schedule, flat buckets, masks and measurements."""

    _state_keys: dict[str, float] = {}

    def __init__(self, params: Iterable, defaults: dict) -> None:
        self._buckets: dict[int, tuple[tuple, list[_Bucket]]] = {}
        super().__init__(params, defaults)

    # -- param groups -------------------------------------------------------
    def add_param_group(self, param_group: dict) -> None:
        super().add_param_group(param_group)
        group = self.param_groups[-1]
        self._validate(group)
        for p in group["params"]:
            if p.is_complex():
                raise ValueError(
                    "params must be real tensors; complex parameters are not supported"
                )
        group.setdefault("gm_state", schedule.new_state(group["eta_start"]))
        self._buckets.clear()

    def _validate(self, group: dict) -> None:
        _validate_gm(group)

    def _keys(self, group: dict) -> dict[str, float]:
        keys = dict(self._state_keys)
        if group["method"] != "wogm":
            keys["mask"] = 1.0
        if group["method"] in MOMENTUM_METHODS:
            keys["momentum"] = float(group["mask_init"])
        return keys

    def state_dict(self) -> dict[str, Any]:
        sd = super().state_dict()
        for g in sd["param_groups"]:
            g["gm_state"] = copy.deepcopy(g["gm_state"])
        return sd

    def __setstate__(self, state: dict[str, Any]) -> None:
        super().__setstate__(state)
        self._buckets = {}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        super().load_state_dict(state_dict)
        for group in self.param_groups:
            self._validate(group)
        self._buckets.clear()

    # -- the iteration-level schedule --------------------------------------
    def end_iteration(
        self, mean_reward: float | None = None, success: bool = False, steps: float = 1
    ) -> None:
        """Tell the optimizer that a training iteration (an episode, a rollout)
        ended: its mean reward per step, whether it succeeded, and (optional)
        how many steps it had, which weights its reward in AM-WGM's window."""
        if mean_reward is not None and not float("-inf") < float(mean_reward) < float(
            "inf"
        ):
            _fail("mean_reward", "a finite number or None", mean_reward)
        if not steps > 0:
            _fail("steps", "a number > 0", steps)
        for group in self.param_groups:
            schedule.end_iteration(group, mean_reward, bool(success), float(steps))

    # -- buckets --------------------------------------------------------------
    def _group_buckets(self, index: int, group: dict) -> list[_Bucket]:
        live = [p for p in group["params"] if p.grad is not None]
        key = tuple(id(p) for p in live)
        cached = self._buckets.get(index)
        if cached is not None and cached[0] == key:
            return cached[1]
        for p in live:
            if p.grad.is_sparse:
                raise ValueError(
                    f"{type(self).__name__} does not support sparse gradients"
                )
        split: dict[tuple, list[Tensor]] = {}
        for p in live:
            split.setdefault(
                (p.device, p.dtype, self.state[p].get("step", 0)), []
            ).append(p)
        keys = self._keys(group)
        buckets = [_Bucket(ps, self.state, keys) for ps in split.values()]
        self._buckets[index] = (key, buckets)
        return buckets

    def _mask(
        self, group: dict, b: _Bucket, signal: Tensor | None, weights: Tensor | None
    ) -> Tensor | None:
        """Update the bucket's mask (and momentum) from `signal`, and return the
        effective mask to multiply the signal with (None: no masking)."""
        method = group["method"]
        if method == "wogm":
            return None
        st = group["gm_state"]
        if method in SCHEDULED_METHODS and not st["mask_due"]:
            return b.flat["mask"] if st["recomputations"] else None
        d = decision_matrix(signal, weights, group["decision"], out=b.d, scratch=b.work)
        mu = segment_threshold(d, b.segments, group["threshold"])
        mask = heaviside_mask(d, mu, group["lam"], b.segments, out=b.flat["mask"])
        if method in SCHEDULED_METHODS:
            return mask
        momentum = b.flat["momentum"]
        momentum.lerp_(mask, 1.0 - group["zeta"])  # ζ·M_ζ + (1−ζ)·M, exact at 0 and 1
        return momentum

    @torch.no_grad()
    def step(self, closure=None):  # noqa: ANN001 - torch's signature
        """One step over every parameter that has a gradient (GMAdam: the
        masked Adam step; GradientMonitor: mask the gradients)."""
        loss = None
        if closure is not None:
            with torch.enable_grad():
                loss = closure()
        for index, group in enumerate(self.param_groups):
            due = self._begin_group(group)
            for b in self._group_buckets(index, group):
                self._step_bucket(group, b)
            self._end_group(group, due)
        return loss

    def _step_bucket(self, group: dict, b: _Bucket) -> None:
        raise NotImplementedError

    def _begin_group(self, group: dict) -> bool:
        """Before a group's step: U-WGM halves λ at each recomputation after the first."""
        st = group["gm_state"]
        due = group["method"] in SCHEDULED_METHODS and st["mask_due"]
        if due and group["method"] == "u-wgm" and st["recomputations"] >= 1:
            group["lam"] = group["lam"] / 2
        return due

    def _end_group(self, group: dict, due: bool) -> None:
        if due:
            group["gm_state"]["mask_due"] = False
            group["gm_state"]["recomputations"] += 1

    # -- measurements ----------------------------------------------------------
    def _layer_names(self) -> dict[Tensor, str]:
        names = {}
        for gi, group in enumerate(self.param_groups):
            given = group.get("param_names")
            for pi, p in enumerate(group["params"]):
                names[p] = given[pi] if given else f"group{gi}.param{pi}"
        return names

    def _ordered_buckets(self) -> list[tuple[dict, _Bucket]]:
        return [
            (self.param_groups[index], b)
            for index, (_, buckets) in sorted(self._buckets.items())
            for b in buckets
        ]

    def update_abs_sum(self) -> Tensor:
        """Σ|M_ζ ∘ u| of the last step, one entry per layer that stepped, in
        `measurements()["layers"]` order; cheap enough to call at every step."""
        parts = [b.signal_abs for _, b in self._ordered_buckets()]
        return torch.cat(parts) if parts else torch.zeros(0)

    def layer_stats(self) -> dict[str, Tensor]:
        """The per-layer measurements of `measurements()` as tensors (one entry
        per layer that stepped, in the same order): a few tensor operations,
        for trainers that record them often."""
        parts = [b.stats() for _, b in self._ordered_buckets()]
        if not parts:
            return {}
        return {k: torch.cat([part[k] for part in parts]) for k in parts[0]}

    def measurements(self) -> dict[str, Any]:
        """SPEC §1.7 after the last step, as plain numbers.

        Per layer: `update_abs_sum` Σ|M_ζ∘u| (the masked Adam direction, or the
        masked gradient for placement="grad": the paper's "gradients
        propagating"), `step_abs_sum` Σ|Δw| (that times lr; NaN for
        GradientMonitor), `active_mask` (share of entries with M = 1),
        `active_momentum` (share with M_ζ ≥ 0.5; equals active_mask without a
        momentum matrix), `mean_momentum` (mean of M_ζ: the share of the update
        let through), `active_neurons`/`neurons` (rows with any M = 1; a row is
        an output neuron of a weight matrix, or one entry of a bias).
        Also λ, η and the number of mask recomputations of each group.
        """
        names = self._layer_names()
        layers = []
        for group, b in self._ordered_buckets():
            stats = {k: v.tolist() for k, v in b.stats().items()}
            for i, p in enumerate(b.params):
                row = {"name": names[p], "numel": p.numel()}
                row.update({k: v[i] for k, v in stats.items()})
                row["active_neurons"] = int(row["active_neurons"])
                row["neurons"] = int(row["neurons"])
                row["lam"] = float(group["lam"])
                layers.append(row)
        groups = [
            {
                "lam": float(g["lam"]),
                "eta": g["gm_state"]["eta"],
                "eta_start": g["gm_state"]["start"],
                "recomputations": g["gm_state"]["recomputations"],
                "lam_updates": g["gm_state"]["lam_updates"],
            }
            for g in self.param_groups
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

    The step is written exactly as ``torch.optim.Adam`` writes it, so with
    λ = 0 (M = 1) and ``mask_init=1`` every method is bit for bit Adam.  (On
    few large layers with λ > 0, Adam's moments run inside the fused kernel,
    whose √ rounds correctly where torch's does not: that step agrees with
    the eager one to float rounding; ``kernels.FUSED_ADAM = False`` restores
    torch's moments.)  D is
    computed from m_t/(√v̂_t + ε), which is u_t times the positive bias
    correction (1 − β₁ᵗ); the mean or a percentile threshold does not see a
    common positive factor, so the mask is that of the formula above.

    η, the iteration count, advances only through :meth:`end_iteration`,
    which the trainer calls at the end of each episode or rollout.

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
        **adam_kwargs: ``betas``, ``eps``, ``weight_decay`` (L2, as Adam),
            ``amsgrad``, ``maximize``.
    """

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
        **adam_kwargs: Any,
    ) -> None:
        unknown = sorted(set(adam_kwargs) - set(ADAM_KWARGS))
        if unknown:
            raise ValueError(
                f"unknown argument {unknown[0]!r}: GMAdam takes, besides its GM "
                f"arguments, the Adam arguments {sorted(ADAM_KWARGS)}"
            )
        if isinstance(lr, Tensor):
            lr = float(lr)
        defaults = dict(
            lr=lr,
            method=method,
            lam=lam,
            zeta=zeta,
            alpha=alpha,
            eta_start=eta_start,
            eta_repeat=eta_repeat,
            mask_init=mask_init,
            placement=placement,
            decision=decision,
            threshold=threshold,
            rule=rule,
            **{**ADAM_KWARGS, **adam_kwargs},
        )
        if isinstance(defaults["betas"], list):
            defaults["betas"] = tuple(defaults["betas"])
        super().__init__(params, defaults)

    def _validate(self, group: dict) -> None:
        _validate_gm(group)
        _validate_adam(group)

    def _keys(self, group: dict) -> dict[str, float]:
        keys = {"exp_avg": 0.0, "exp_avg_sq": 0.0}
        if group["amsgrad"]:
            keys["max_exp_avg_sq"] = 0.0
        return {**keys, **super()._keys(group)}

    def _step_bucket(self, group: dict, b: _Bucket) -> None:
        beta1, beta2 = group["betas"]
        lr = float(group["lr"])
        method, placement = group["method"], group["placement"]
        st = group["gm_state"]
        # few large layers: read grads and weights where they are (no gather)
        in_place = b.segments.loop and placement == "update"
        grads = [p.grad for p in b.params]
        w = None  # the weights, flat, once gathered
        if in_place:
            g: Tensor | list[Tensor] = grads
            if group["maximize"]:
                g = torch._foreach_neg(g)
            if group["weight_decay"]:
                g = torch._foreach_add(g, b.params, alpha=group["weight_decay"])
        else:
            g = b.gather(grads, b.g_views, b.g)
            if group["maximize"]:
                g = torch.neg(g, out=b.g)
            if group["weight_decay"]:
                w = b.gather(b.params, b.w_views, b.w)
                g = torch.add(g, w, alpha=group["weight_decay"], out=b.g)
        if placement == "grad":
            w = b.gather(b.params, b.w_views, b.w) if method != "wogm" else None
            effective = self._mask(group, b, g, w)
            if effective is not None:
                g = torch.mul(g, effective, out=b.g)
            b.signal_abs = b.segments.abs_sums(g)

        fresh = method in MOMENTUM_METHODS or st["mask_due"]
        masked = method != "wogm" and (fresh or st["recomputations"])
        layered = (  # few large layers, mean threshold: the per-layer kernels
            masked
            and in_place
            and group["threshold"] == "mean"
            and kernels.applies(b.params, kernels.MIN_LAYER)
        )
        # a fresh mask with λ > 0: Adam's moments too in one kernel pass, whose
        # √ is correctly rounded (λ = 0 stays torch's Adam, bit for bit)
        fused = (
            layered
            and fresh
            and float(group["lam"]) > 0
            and not group["amsgrad"]
            and kernels.FUSED_ADAM
            and kernels.applies(g)
        )

        # Adam, written as torch.optim.Adam writes it (bit for bit at M = 1)
        b.step += 1
        for state in b.states:
            state["step"] = b.step
        exp_avg, exp_avg_sq = b.flat["exp_avg"], b.flat["exp_avg_sq"]
        # fused: m, v and the denominator are made in layer_fused_decide, below
        if not fused and in_place:
            torch._foreach_lerp_(b.exp_avg_views, g, 1 - beta1)
            exp_avg_sq.mul_(beta2)
            torch._foreach_addcmul_(b.exp_avg_sq_views, g, g, value=1 - beta2)
        elif not fused:
            exp_avg.lerp_(g, 1 - beta1)
            exp_avg_sq.mul_(beta2).addcmul_(g, g, value=1 - beta2)
        bias_correction1 = 1 - beta1**b.step
        bias_correction2 = 1 - beta2**b.step
        step_size = lr / bias_correction1
        if group["amsgrad"]:
            torch.maximum(
                b.flat["max_exp_avg_sq"], exp_avg_sq, out=b.flat["max_exp_avg_sq"]
            )
            exp_avg_sq = b.flat["max_exp_avg_sq"]
        if not fused:
            torch.sqrt(exp_avg_sq, out=b.denom)  # √v̂ · √(1−β₂ᵗ); finished below
        if layered:  # the kernels finish the denominator and step the weights
            effective = self._layer_kernel_step(
                group, b, fresh, bias_correction2**0.5, -step_size, g if fused else None
            )
            b.lazy = (bias_correction1, lr, effective)
            return
        b.denom.div_(bias_correction2**0.5).add_(group["eps"])
        if placement == "grad":
            b.step_abs = b.segments.abs_sums(
                torch.div(exp_avg, b.denom, out=b.dir)
            ).mul_(step_size)
            torch._foreach_addcdiv_(
                b.params, b.exp_avg_views, b.denom_views, -step_size
            )
            return
        if not masked:
            b.lazy = (bias_correction1, lr, None)  # no mask (yet): the Adam step
            numerator = b.exp_avg_views
        elif fresh and kernels.applies([b.work]):
            w = b.gather(b.params, b.w_views, b.w) if w is None else w
            effective = self._flat_kernel_mask(group, b, w)  # and b.work = M_eff ∘ m
            b.lazy = (bias_correction1, lr, effective)
            numerator = b.work_views
        else:
            direction = torch.div(exp_avg, b.denom, out=b.dir) if fresh else None
            if fresh and w is None:
                w = b.gather(b.params, b.w_views, b.w)
            effective = self._mask(group, b, direction, w)
            b.lazy = (bias_correction1, lr, effective)
            torch.mul(exp_avg, effective, out=b.work)
            numerator = b.work_views
        # W ← W − lr/(1 − β₁ᵗ) · (M_eff ∘ m) / (√v̂ + ε)  =  W − lr · M_eff ∘ u
        torch._foreach_addcdiv_(b.params, numerator, b.denom_views, -step_size)

    def _flat_kernel_mask(self, group: dict, b: _Bucket, w: Tensor) -> Tensor:
        """A fresh mask (and M_ζ) over the bucket's flat buffers from the flat
        weights W, and b.work = M_eff ∘ m, by the kernels: the numbers of `_mask`."""
        a = b.flat_arrays()
        momentum = group["method"] in MOMENTUM_METHODS
        w_np = a["w"] if w is b.w else kernels.array(w)
        if group["threshold"] == "mean" and not b.segments.loop:
            kernels.flat_mask(
                a["exp_avg"],
                a["denom"],
                w_np,
                group["decision"],
                DIV_EPS,
                a["lengths"],
                float(group["lam"]),
                a["mask"],
                a["momentum"] if momentum else None,
                1.0 - group["zeta"],
                a["work"],
                a["d"],
                a["mu"],
            )
            return b.flat["momentum"] if momentum else b.flat["mask"]
        kernels.decide(
            a["exp_avg"], a["denom"], w_np, group["decision"], DIV_EPS, a["d"]
        )
        # one large layer's mean, or a percentile: torch's
        thr = segment_threshold(b.d, b.segments, group["threshold"]).mul(group["lam"])
        kernels.masked_numerator(
            a["d"],
            kernels.array(thr),
            a["lengths"],
            a["mask"],
            a["momentum"] if momentum else None,
            1.0 - group["zeta"],
            a["exp_avg"],
            a["work"],
        )
        return b.flat["momentum"] if momentum else b.flat["mask"]

    def _layer_kernel_step(
        self,
        group: dict,
        b: _Bucket,
        fresh: bool,
        bias_correction2_sqrt: float,
        neg_step: float,
        grads: list[Tensor] | None = None,
    ) -> Tensor:
        """The masked step of each large layer by the kernels (kernels.py):
        b.denom holds √v on entry and the finished denominator after.  If
        FRESH, recompute the mask (and M_ζ) with the mean threshold; else
        step with the held mask.  With GRADS, Adam's moments are not yet
        updated and b.denom holds nothing: `layer_fused_decide` does both.
        Returns the effective mask."""
        a = b.layer_arrays()
        weights = [kernels.array(p) for p in b.params]
        eps, decision = group["eps"], group["decision"]
        if not fresh:  # F-/U-WGM between recomputations
            for i, w in enumerate(weights):
                kernels.layer_held_step(
                    a["mask"][i],
                    a["exp_avg"][i],
                    a["denom"][i],
                    w,
                    bias_correction2_sqrt,
                    eps,
                    neg_step,
                )
            return b.flat["mask"]
        momentum = a.get("momentum") if group["method"] in MOMENTUM_METHODS else None
        lam = float(group["lam"])
        for i, (w, size) in enumerate(zip(weights, b.sizes, strict=True)):
            m, den = a["exp_avg"][i], a["denom"][i]
            if grads is None:
                total = kernels.layer_decide(
                    m, den, w, bias_correction2_sqrt, eps, decision, DIV_EPS
                )
            else:
                total = kernels.layer_fused_decide(
                    kernels.array(grads[i]),
                    m,
                    a["exp_avg_sq"][i],
                    den,
                    w,
                    group["betas"],
                    bias_correction2_sqrt,
                    eps,
                    decision,
                    DIV_EPS,
                )
            kernels.layer_masked_step(
                m,
                den,
                w,
                a["mask"][i],
                None if momentum is None else momentum[i],
                lam * (total / size if size else 0.0),
                1.0 - group["zeta"],
                decision,
                DIV_EPS,
                neg_step,
            )
        return b.flat["momentum"] if momentum is not None else b.flat["mask"]


class GradientMonitor(_GMBase):
    """Gradient monitoring for any torch optimizer: masks `.grad` in place.

    Call :meth:`step` after ``loss.backward()`` and before the optimizer's
    own ``step()``; call :meth:`end_iteration` at the end of each episode or
    rollout.  The mask is computed from the gradient (D = |g/W| by default)
    with the same schedules as GMAdam (``placement="grad"``).  The monitor
    changes no weight itself; with a momentum optimizer (Adam, SGD with
    momentum) a masked-out weight still moves with its moments.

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

    def __init__(
        self,
        params: Iterable,
        method: str = "m-wgm",
        lam: float = 0.5,
        zeta: float = 0.999,
        alpha: float = 0.001,
        eta_start: int | str = 0,
        eta_repeat: int = 1,
        mask_init: float = 1.0,
        decision: str = "u/w",
        threshold: str | float = "mean",
        rule: str = "improvement",
    ) -> None:
        defaults = dict(
            lr=0.0,  # unused; lets torch's lr schedulers attach without error
            method=method,
            lam=lam,
            zeta=zeta,
            alpha=alpha,
            eta_start=eta_start,
            eta_repeat=eta_repeat,
            mask_init=mask_init,
            placement="grad",
            decision=decision,
            threshold=threshold,
            rule=rule,
        )
        super().__init__(params, defaults)

    def _step_bucket(self, group: dict, b: _Bucket) -> None:
        """Mask the gradients of the bucket's parameters in place."""
        grads = [p.grad for p in b.params]
        g = b.gather(grads, b.g_views, b.g)
        effective = self._mask(group, b, g, b.gather(b.params, b.w_views, b.w))
        magnitude = torch.abs(g, out=b.work)
        if effective is None:
            b.signal_abs = b.segments.sums(magnitude)
            return
        b.signal_abs = b.segments.dots(magnitude, effective)
        key = "momentum" if effective is b.flat.get("momentum") else "mask"
        torch._foreach_mul_(grads, b.effective_views[key])
