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


class Segments:
    """Layers laid one after another in a flat tensor: their sizes, and the
    per-layer reductions GM needs.  Many small layers are reduced with one
    `segment_reduce`; a few large ones layer by layer, which is faster."""

    LOOP_SIZE = 4096  # mean layer size from which a loop over layers wins

    def __init__(self, sizes: list[int], device: torch.device | None = None) -> None:
        self.sizes = list(sizes)
        self.n = sum(self.sizes)
        self.lengths = torch.tensor(self.sizes, device=device)
        self.loop = len(self.sizes) == 1 or self.n >= self.LOOP_SIZE * len(self.sizes)
        self.ids = (
            None
            if self.loop
            else torch.repeat_interleave(
                torch.arange(len(self.sizes), device=device),
                self.lengths,
                output_size=self.n,
            )
        )

    def split(self, x: Tensor) -> tuple[Tensor, ...]:
        return x.split(self.sizes)

    def sums(self, x: Tensor) -> Tensor:
        """Σ x of each layer."""
        if len(self.sizes) == 1:
            return x.sum().reshape(1)
        if self.loop:
            return torch.stack([s.sum() for s in self.split(x)])
        return torch.segment_reduce(x, "sum", lengths=self.lengths)

    def abs_sums(self, x: Tensor) -> Tensor:
        """Σ |x| of each layer."""
        if self.loop:
            return torch.stack(torch._foreach_norm(list(self.split(x)), 1))
        return torch.segment_reduce(x.abs(), "sum", lengths=self.lengths)

    def dots(self, x: Tensor, y: Tensor) -> Tensor:
        """Σ x·y of each layer."""
        if self.loop:
            return torch.stack(
                [
                    torch.dot(a, b)
                    for a, b in zip(self.split(x), self.split(y), strict=True)
                ]
            )
        return torch.segment_reduce(x * y, "sum", lengths=self.lengths)

    def at_least(self, d: Tensor, thr: Tensor, out: Tensor) -> Tensor:
        """out = (d ≥ thr of its layer), written as 0/1 in out's dtype."""
        if len(self.sizes) == 1:
            return torch.ge(d, thr, out=out)
        if self.loop:
            for ds, os, t in zip(
                self.split(d), self.split(out), thr.tolist(), strict=True
            ):
                torch.ge(ds, t, out=os)
            return out
        return torch.ge(d, thr.index_select(0, self.ids), out=out)


def decision_matrix(
    x: Tensor,
    w: Tensor,
    decision: str = "u/w",
    out: Tensor | None = None,
    scratch: Tensor | None = None,
) -> Tensor:
    """D for the monitored signal `x` (Adam's update u, or the gradient) and
    the weights `w`, element by element; always finite and ≥ 0 for finite
    inputs.  `out` and `scratch` are optional buffers of x's shape."""
    out = torch.empty_like(x) if out is None else out
    scratch = torch.empty_like(x) if scratch is None else scratch
    if decision == "u/w":
        torch.abs(w, out=scratch).add_(DIV_EPS)
        return torch.abs(x, out=out).div_(scratch)
    if decision == "w/u":
        torch.abs(x, out=scratch).add_(DIV_EPS)
        return torch.abs(w, out=out).div_(scratch)
    if decision == "u*w":
        return torch.mul(x, w, out=out).abs_()
    raise ValueError(f"decision must be one of {DECISIONS}, got {decision!r}")


def segment_threshold(
    d: Tensor, segments: Segments, threshold: str | float = "mean"
) -> Tensor:
    """μ of each layer of `d`: its mean, or its `threshold`-th percentile (0–100)."""
    if threshold == "mean":
        if len(segments.sizes) == 1:
            return d.mean().reshape(1)
        if segments.loop:
            return torch.stack([s.mean() for s in segments.split(d)])
        return torch.segment_reduce(d, "mean", lengths=segments.lengths)
    q = float(threshold) / 100.0
    return torch.stack([torch.quantile(p, q) for p in segments.split(d)])


def heaviside_mask(
    d: Tensor,
    mu: Tensor,
    lam: float,
    segments: Segments | None = None,
    out: Tensor | None = None,
) -> Tensor:
    """M = H(D − λμ) with H(0) = 1, as a float tensor of 0s and 1s; `mu`
    holds one threshold per layer of `segments` (default: one layer)."""
    segments = Segments([d.numel()], d.device) if segments is None else segments
    out = torch.empty_like(d) if out is None else out
    return segments.at_least(d, mu.mul(lam), out)


def gm_mask(
    x: Tensor,
    w: Tensor,
    lam: float,
    *,
    decision: str = "u/w",
    threshold: str | float = "mean",
    sizes: list[int] | None = None,
) -> Tensor:
    """The mask of one layer (or of flat layers of the given sizes): H(D(x, W) − λ μ(D))."""
    d = decision_matrix(x.reshape(-1), w.reshape(-1), decision)
    segments = Segments([d.numel()] if sizes is None else sizes, d.device)
    mu = segment_threshold(d, segments, threshold)
    return heaviside_mask(d, mu, lam, segments).reshape(x.shape)


def active_rows(mask: Tensor) -> tuple[int, int]:
    """(active, total) rows of one layer's mask: a row (an output neuron of a
    weight matrix, or an entry of a bias) is active when any entry in it is."""
    rows = mask.reshape(mask.shape[0], -1) if mask.dim() > 1 else mask.reshape(-1, 1)
    return int((rows > 0).any(dim=1).sum()), rows.shape[0]
