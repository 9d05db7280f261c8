"""Fused CPU kernels for GMAdam's masked step on large layers (numba).

An eager masked step reads and writes each layer's arrays once per tensor
operation: D alone takes five, the mask, M_ζ and the masked update four more,
on top of Adam's seven, and a layer of a million weights does not stay in
cache between them.  These kernels do the GM part in two passes per layer:

1. `decide`: D = |u/W| (or |W/u|, |u∘W|) element by element, written out,
   and its sum (for μ, the mean);
2. `masked_step`: M = H(D − λμ), M_ζ ← lerp(M_ζ, M, 1 − ζ) (momentum
   methods), and W ← W − lr · M_eff ∘ m̂/(√v̂ + ε);
   `held_step` is that step with a held mask (F-/U-WGM between recomputations).

Adam's moments stay with torch, so at M = 1 the step is bit for bit
``torch.optim.Adam``: the update is written as torch's ``addcdiv`` writes it,
W + (−step·(M∘m))/denom, and the lerp as torch's (one fused multiply-add);
both are tested.  u is carried as m/denom, u times the positive bias
correction 1 − β₁ᵗ, which the threshold does not see (SPEC §1).

The kernels pay from layers of a few thousand weights (`MIN_LAYER`); numba
is imported, and each kernel compiled (cached on disk), on first use, so
small networks never load it.  Without numba, or for tensors that are not
contiguous float32/float64 CPU tensors, GMAdam takes its eager path, which
computes the same; ``ENABLED = False`` forces that path.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import torch
from torch import Tensor

ENABLED = True
"""Use the kernels where they apply (tests switch this off to compare)."""
MIN_LAYER = 4096
"""Mean layer size from which the fused kernels beat the eager ops."""
DECISION_CODES = {"u/w": 0, "w/u": 1, "u*w": 2}
_DTYPES = (torch.float32, torch.float64)
_compiled: SimpleNamespace | None = None
_missing = False


def applies(tensors: list[Tensor]) -> bool:
    """The kernels run on these layers: large enough, contiguous CPU tensors
    of one dtype (float32 or float64), and numba importable."""
    if not ENABLED or _missing or not tensors:
        return False
    dtype = tensors[0].dtype
    return (
        dtype in _DTYPES
        and sum(t.numel() for t in tensors) >= MIN_LAYER * len(tensors)
        and all(
            t.device.type == "cpu" and t.dtype == dtype and t.is_contiguous()
            for t in tensors
        )
        and _kernels() is not None
    )


def array(t: Tensor) -> np.ndarray:
    """A flat numpy view of a contiguous CPU tensor (no copy)."""
    return t.detach().reshape(-1).numpy()


def decide(
    m: np.ndarray,
    den: np.ndarray,
    w: np.ndarray,
    decision: str,
    eps: float,
    d: np.ndarray,
) -> float:
    """D of one layer into d (u = m/den, W = w); returns Σ D (in float64)."""
    k = _kernels()
    k.decide(m, den, w, d.dtype.type(eps), DECISION_CODES[decision], d)
    return float(k.total(d))


def masked_step(
    d: np.ndarray,
    thr: float,
    mask: np.ndarray,
    momentum: np.ndarray | None,
    weight: float,
    m: np.ndarray,
    den: np.ndarray,
    p: np.ndarray,
    neg_step: float,
) -> None:
    """mask ← (d ≥ thr); momentum ← lerp(momentum, mask, weight) if given;
    p ← p + neg_step · (M_eff ∘ m)/den, with M_eff = momentum, else mask."""
    f = d.dtype.type
    _kernels().masked_step(
        d,
        f(thr),
        mask,
        np.empty(0, d.dtype) if momentum is None else momentum,
        f(weight),
        f(1.0),
        m,
        den,
        p,
        f(neg_step),
    )


def held_step(
    eff: np.ndarray, m: np.ndarray, den: np.ndarray, p: np.ndarray, neg_step: float
) -> None:
    """p ← p + neg_step · (eff ∘ m)/den."""
    _kernels().held_step(eff, m, den, p, p.dtype.type(neg_step))


def _kernels() -> SimpleNamespace | None:
    """The compiled kernels (numba imported on first call); None without numba."""
    global _compiled, _missing
    if _compiled is None and not _missing:
        try:
            import numba
        except ImportError:
            _missing = True
            return None
        _compiled = _compile(numba)
    return _compiled


def _compile(numba) -> SimpleNamespace:  # noqa: ANN001 - the numba module
    # error_model="numpy": IEEE division (no Python ZeroDivisionError check),
    # which lets the loops vectorise
    jit = numba.njit(cache=True, error_model="numpy", nogil=True)

    @numba.njit(cache=True, error_model="numpy", nogil=True, fastmath={"reassoc"})
    def total(d):  # noqa: ANN001, ANN202
        s = 0.0  # float64 accumulator; reassociation lets it vectorise
        for i in range(d.shape[0]):
            s += d[i]
        return s

    @jit
    def decide(m, den, w, eps, code, d):  # noqa: ANN001, ANN202
        if code == 0:  # |u/W|
            for i in range(d.shape[0]):
                d[i] = abs(m[i] / den[i]) / (abs(w[i]) + eps)
        elif code == 1:  # |W/u|
            for i in range(d.shape[0]):
                d[i] = abs(w[i]) / (abs(m[i] / den[i]) + eps)
        else:  # |u∘W|
            for i in range(d.shape[0]):
                d[i] = abs((m[i] / den[i]) * w[i])

    # contract: the lerp as one fused multiply-add, as torch computes it
    @numba.njit(cache=True, error_model="numpy", nogil=True, fastmath={"contract"})
    def masked_step(d, thr, mask, momentum, weight, one, m, den, p, neg_step):  # noqa: ANN001, ANN202
        zero = one - one
        use_momentum = momentum.shape[0] > 0
        small = weight < 0.5  # torch's lerp: exact at both ends
        for i in range(d.shape[0]):
            k = one if d[i] >= thr else zero
            mask[i] = k
            if use_momentum:
                z = momentum[i]
                z = z + weight * (k - z) if small else k - (k - z) * (one - weight)
                momentum[i] = z
                k = z
            p[i] = p[i] + (neg_step * (m[i] * k)) / den[i]

    @jit
    def held_step(eff, m, den, p, neg_step):  # noqa: ANN001, ANN202
        for i in range(p.shape[0]):
            p[i] = p[i] + (neg_step * (m[i] * eff[i])) / den[i]

    return SimpleNamespace(
        total=total, decide=decide, masked_step=masked_step, held_step=held_step
    )
