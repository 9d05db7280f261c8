"""The gradient-monitoring mask of one or more layers: decision matrix D,
threshold μ and mask M = H(D − λμ)  (SPEC §1.2–1.4).

Every function works on a *flat* tensor holding several layers one after the
other ("segments" of the given lengths), so that a whole network is masked
in a handful of tensor operations; a single layer is one segment.
"""

from __future__ import annotations

import torch
from torch import Tensor

DECISIONS = ("u/w", "w/u", "u*w")
"""Decision matrices: |u/W| (the paper's choice), |W/u| and |u∘W|."""

DIV_EPS = 1e-12
"""Added to the absolute divisor of |u/W| and |W/u|, so that a zero weight (or
a zero update) gives a large but finite D, never inf or NaN."""


def decision_matrix(x: Tensor, w: Tensor, decision: str = "u/w") -> Tensor:
    """D for the monitored signal `x` (Adam's update u, or the gradient) and
    the weights `w`, element by element; always finite and ≥ 0 for finite inputs."""
    if decision == "u/w":
        return x.abs().div_(w.abs().add_(DIV_EPS))
    if decision == "w/u":
        return w.abs().div_(x.abs().add_(DIV_EPS))
    if decision == "u*w":
        return x.mul(w).abs_()
    raise ValueError(f"decision must be one of {DECISIONS}, got {decision!r}")


def segment_threshold(
    d: Tensor, lengths: Tensor, threshold: str | float = "mean"
) -> Tensor:
    """μ of each segment of `d`: its mean, or its `threshold`-th percentile (0–100)."""
    if threshold == "mean":
        if lengths.numel() == 1:
            return d.mean().reshape(1)
        return torch.segment_reduce(d, "mean", lengths=lengths)
    q = float(threshold) / 100.0
    parts = d.split(lengths.tolist())
    return torch.stack([torch.quantile(p, q) for p in parts])


def heaviside_mask(
    d: Tensor,
    mu: Tensor,
    lam: float,
    segment_ids: Tensor | None = None,
    out: Tensor | None = None,
) -> Tensor:
    """M = H(D − λμ) with H(0) = 1, as a float tensor of 0s and 1s.

    `mu` holds one threshold per segment; `segment_ids` maps each element of
    `d` to its segment (omit it for a single segment).
    """
    thr = mu.mul(lam)
    thr = thr.index_select(0, segment_ids) if segment_ids is not None else thr
    if out is None:
        return torch.ge(d, thr).to(d.dtype)
    return torch.ge(d, thr, out=out)


def gm_mask(
    x: Tensor,
    w: Tensor,
    lam: float,
    *,
    decision: str = "u/w",
    threshold: str | float = "mean",
    lengths: Tensor | None = None,
    segment_ids: Tensor | None = None,
) -> Tensor:
    """The mask of one layer (or of flat segments): H(D(x, W) − λ μ(D))."""
    d = decision_matrix(x.reshape(-1), w.reshape(-1), decision)
    if lengths is None:
        lengths = torch.tensor([d.numel()])
    mu = segment_threshold(d, lengths, threshold)
    return heaviside_mask(d, mu, lam, segment_ids).reshape(x.shape)


def active_rows(mask: Tensor) -> tuple[int, int]:
    """(active, total) rows of one layer's mask: a row (an output neuron of a
    weight matrix, or an entry of a bias) is active when any entry in it is."""
    rows = mask.reshape(mask.shape[0], -1) if mask.dim() > 1 else mask.reshape(-1, 1)
    return int((rows > 0).any(dim=1).sum()), rows.shape[0]
