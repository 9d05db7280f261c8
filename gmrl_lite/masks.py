"""The gradient-monitoring mask: decision matrix D, threshold μ and mask
M = H(D − λμ)  (SPEC §1.2–1.4).

The functions work on *flat* tensors, the layers laid one after another
(`flatten`), so that a network is masked in a handful of tensor operations.
A layer may stack S runs along its first dimension (`runs=S`): each
(layer, run) slice is a *segment* with its own μ.  One rule makes the
threshold, whatever S and wherever a segment lies: μ is the segment's
float64 sum (one `segment_reduce`) over its length, λμ is formed in float64
and D is compared with it in float64; a run's mask is the same alone or in
an ensemble.
"""

from __future__ import annotations

from functools import lru_cache

import torch
from torch import Tensor
from torch._utils import _flatten_dense_tensors, _unflatten_dense_tensors

DECISIONS = ("u/w", "w/u", "u*w")
"""Decision matrices: |u/W| (the paper's choice), |W/u| and |u∘W|."""

DIV_EPS = 1e-12
"""Added to the absolute divisor of |u/W| and |W/u|, so that a zero weight (or
a zero update) gives a large but finite D, never inf or NaN."""


def flatten(tensors: list[Tensor]) -> Tensor:
    """The tensors laid one after another in one flat tensor (one copy)."""
    return _flatten_dense_tensors(tensors)


def unflatten(flat: Tensor, like: list[Tensor]) -> list[Tensor]:
    """Views of `flat` shaped like the tensors `like` (the inverse of `flatten`)."""
    return list(_unflatten_dense_tensors(flat, like))


@lru_cache(maxsize=256)
def segment_lengths(sizes: tuple[int, ...], runs: int = 1) -> Tensor:
    """The lengths of the (layer, run) segments of layers of these sizes."""
    return torch.tensor([n // runs for n in sizes]).repeat_interleave(runs)


def decision_matrix(x: Tensor, w: Tensor, decision: str = "u/w") -> Tensor:
    """D for the monitored signal `x` (Adam's update u, or the gradient) and
    the weights `w`, entry by entry; finite and ≥ 0 for finite inputs."""
    if decision == "u/w":
        return x.abs().div_(w.abs().add_(DIV_EPS))
    if decision == "w/u":
        return w.abs().div_(x.abs().add_(DIV_EPS))
    if decision == "u*w":
        return torch.mul(x, w).abs_()
    raise ValueError(f"decision must be one of {DECISIONS}, got {decision!r}")


def thresholds(d: Tensor, lengths: Tensor, threshold: str | float = "mean") -> Tensor:
    """μ of each segment of flat `d`, float64: its mean, or its
    `threshold`-th percentile (0–100)."""
    d = d.to(torch.float64)
    if threshold == "mean":
        return torch.segment_reduce(d, "sum", lengths=lengths).div_(lengths)
    q = float(threshold) / 100.0
    parts = d.split(lengths.tolist())
    return torch.stack([torch.quantile(p, q) for p in parts])


def heaviside_mask(d: Tensor, lam_mu: Tensor, lengths: Tensor | None = None) -> Tensor:
    """M = H(D − λμ) with H(0) = 1, as a bool tensor of d's shape; `lam_mu`
    holds λμ of each segment of flat `d` (default: of each run stacked along
    d's first dimension, or of d), and the comparison is made in float64."""
    lam_mu = lam_mu.to(torch.float64).reshape(-1)
    if lengths is None:
        lengths = segment_lengths((d.numel(),), lam_mu.numel())
    per_entry = torch.repeat_interleave(lam_mu, lengths, output_size=d.numel())
    return torch.ge(d.reshape(-1).to(torch.float64), per_entry).reshape(d.shape)


def run_threshold(d: Tensor, runs: int = 1, threshold: str | float = "mean") -> Tensor:
    """μ of each of the `runs` runs stacked in one layer `d`: float64, (runs,)."""
    return thresholds(d.reshape(-1), segment_lengths((d.numel(),), runs), threshold)


def gm_mask(
    x: Tensor,
    w: Tensor,
    lam: float,
    *,
    decision: str = "u/w",
    threshold: str | float = "mean",
    runs: int = 1,
) -> Tensor:
    """The mask of one layer (of `runs` stacked runs, each with this λ), as
    0s and 1s in x's dtype: H(D(x, W) − λ μ(D))."""
    d = decision_matrix(x.reshape(-1), w.reshape(-1), decision)
    lengths = segment_lengths((d.numel(),), runs)
    lam_mu = thresholds(d, lengths, threshold).mul_(lam)
    return heaviside_mask(d, lam_mu, lengths).reshape(x.shape).to(x.dtype)
