"""Fused CPU kernels for GMAdam's masked step (numba).

An eager masked step reads and writes its arrays once per tensor operation:
D alone takes five, the mask, M_ζ and the masked update four more, on top of
Adam's seven.  On small networks that is dispatch overhead; on a layer of a
million weights, memory traffic, since the arrays do not stay in cache
between operations.  These kernels do the GM part in few passes:

Few large layers (`MIN_LAYER`), per layer, with the mean threshold:

1. `layer_decide`: finish Adam's denominator (√v̂ → √v̂/√(1−β₂ᵗ) + ε, as
   torch does it) and sum D = |u/W| (or |W/u|, |u∘W|);
2. `layer_masked_step`: D again, M = H(D − λμ), M_ζ ← lerp(M_ζ, M, 1 − ζ)
   (momentum methods), and W ← W − lr · M_eff ∘ u;
   `layer_held_step`: the denominator and the step with a held mask (F-/U-WGM
   between recomputations).

Many small layers, over the bucket's flat buffers: `decide` writes D,
`segment_mean` takes the per-layer mean (as torch's ``segment_reduce``),
`masked_numerator` writes M, M_ζ and M_eff ∘ m (`flat_mask`: all three in
one call); torch's ``addcdiv`` steps.
These give exactly the eager numbers.

With λ > 0 and a fresh mask, `layer_fused_decide` also updates Adam's
moments and denominator in the first pass (`FUSED_ADAM`); its √ rounds
correctly (torch's float32 √ does not: 0.6% of 1M elements differ), so a
step agrees with the eager one to rounding.  Otherwise Adam's moments and
√v̂ stay with torch, so at M = 1 (λ = 0) the step is bit for bit
``torch.optim.Adam``: the denominator's division and addition, the update
(W + (−step·(M∘m))/denom, as torch's ``addcdiv`` writes it) and the lerp (one
fused multiply-add, as torch's) are written to round as torch rounds; the
tests check it.  u is carried as m/denom, u times the positive bias
correction 1 − β₁ᵗ, which the threshold does not see (SPEC §1).

numba is imported, and each kernel compiled (cached on disk), on first use.
Without numba, or for tensors that are not contiguous float32/float64 CPU
tensors, GMAdam takes its eager path; ``ENABLED = False`` forces that path.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import torch
from torch import Tensor

ENABLED = True
"""Use the kernels where they apply (tests switch this off to compare)."""
MIN_LAYER = 4096
"""Mean layer size from which the per-layer kernels are used."""
FUSED_ADAM = True
"""λ > 0 on large layers: Adam's moments and √v̂ in the kernel pass too
(`layer_fused_decide`: about a third less memory traffic than torch's Adam).
Its √ is correctly rounded and torch's is not, so the step agrees with the
eager one to float rounding, not bit for bit; False keeps torch's moments."""
DECISION_CODES = {"u/w": 0, "w/u": 1, "u*w": 2}
_DTYPES = (torch.float32, torch.float64)
_compiled: SimpleNamespace | None = None
_missing = False


def applies(tensors: list[Tensor], min_layer: int = 0) -> bool:
    """The kernels run on these tensors: contiguous CPU tensors of one dtype
    (float32 or float64), of mean size ≥ MIN_LAYER, and numba importable."""
    if not ENABLED or _missing or not tensors:
        return False
    dtype = tensors[0].dtype
    return (
        dtype in _DTYPES
        and sum(t.numel() for t in tensors) >= min_layer * len(tensors)
        and all(
            t.device.type == "cpu" and t.dtype == dtype and t.is_contiguous()
            for t in tensors
        )
        and _kernels() is not None
    )


def array(t: Tensor) -> np.ndarray:
    """A flat numpy view of a contiguous CPU tensor (no copy)."""
    return t.detach().reshape(-1).numpy()


# -- many small layers: over the flat buffers --------------------------------------
def decide(
    m: np.ndarray,
    den: np.ndarray,
    w: np.ndarray,
    decision: str,
    eps: float,
    d: np.ndarray,
) -> None:
    """d ← D, element by element (u = m/den, W = w)."""
    _kernels().decide(m, den, w, d.dtype.type(eps), DECISION_CODES[decision], d)


def segment_mean(d: np.ndarray, lengths: np.ndarray, out: np.ndarray) -> None:
    """out ← the mean of each flat layer of d, computed as torch.segment_reduce
    computes it (a sequential sum in d's precision, then a division): the same
    bits, in a third of its time."""
    _kernels().segment_mean(d, lengths, out)


def masked_numerator(
    d: np.ndarray,
    thr: np.ndarray,
    lengths: np.ndarray,
    mask: np.ndarray,
    momentum: np.ndarray | None,
    weight: float,
    m: np.ndarray,
    work: np.ndarray,
) -> None:
    """For flat layers of the given LENGTHS, one threshold each: mask ←
    (d ≥ thr); momentum ← lerp(momentum, mask, weight) if given; work ←
    M_eff ∘ m."""
    f = d.dtype.type
    _kernels().masked_numerator(
        d, thr, lengths, mask, _or_empty(momentum, d), f(weight), f(1.0), m, work
    )


def flat_mask(
    m: np.ndarray,
    den: np.ndarray,
    w: np.ndarray,
    decision: str,
    eps: float,
    lengths: np.ndarray,
    lam: float,
    mask: np.ndarray,
    momentum: np.ndarray | None,
    weight: float,
    work: np.ndarray,
    d: np.ndarray,
    mu: np.ndarray,
) -> None:
    """`decide`, `segment_mean`, the thresholds λμ (as torch's ``mu.mul(λ)``,
    in mu) and `masked_numerator` in one call: on a small network the calls,
    not the arithmetic, are what a step costs."""
    f = d.dtype.type
    _kernels().flat_mask(
        m,
        den,
        w,
        DECISION_CODES[decision],
        f(eps),
        lengths,
        f(lam),
        mask,
        _or_empty(momentum, d),
        f(weight),
        f(1.0),
        work,
        d,
        mu,
    )


# -- few large layers: one layer, in place -----------------------------------------
def layer_decide(
    m: np.ndarray,
    den: np.ndarray,
    w: np.ndarray,
    bias_correction2_sqrt: float,
    adam_eps: float,
    decision: str,
    div_eps: float,
) -> float:
    """den ← den/√(1−β₂ᵗ) + ε (den holds √v on entry); returns Σ D (float64)."""
    f = den.dtype.type
    return float(
        _kernels().layer_decide(
            m,
            den,
            w,
            f(bias_correction2_sqrt),
            f(adam_eps),
            DECISION_CODES[decision],
            f(div_eps),
        )
    )


def layer_fused_decide(
    g: np.ndarray,
    m: np.ndarray,
    v: np.ndarray,
    den: np.ndarray,
    w: np.ndarray,
    betas: tuple[float, float],
    bias_correction2_sqrt: float,
    adam_eps: float,
    decision: str,
    div_eps: float,
) -> float:
    """Adam's moments and denominator in one pass: m ← lerp(m, g, 1 − β₁),
    v ← β₂v + (1 − β₂)g², den ← √v/√(1−β₂ᵗ) + ε; returns Σ D (float64).
    √ is correctly rounded here (torch's is not), so the numbers agree with
    torch's to rounding, not bit for bit: GMAdam uses it for λ > 0 only."""
    f = den.dtype.type
    beta1, beta2 = betas
    return float(
        _kernels().layer_fused_decide(
            g,
            m,
            v,
            den,
            w,
            f(1.0 - beta1),
            f(beta2),
            f(1.0 - beta2),
            f(1.0),
            f(bias_correction2_sqrt),
            f(adam_eps),
            DECISION_CODES[decision],
            f(div_eps),
        )
    )


def layer_masked_step(
    m: np.ndarray,
    den: np.ndarray,
    p: np.ndarray,
    mask: np.ndarray,
    momentum: np.ndarray | None,
    thr: float,
    weight: float,
    decision: str,
    div_eps: float,
    neg_step: float,
) -> None:
    """mask ← (D ≥ thr); momentum ← lerp(momentum, mask, weight) if given;
    p ← p + neg_step · (M_eff ∘ m)/den, with M_eff = momentum, else mask."""
    f = p.dtype.type
    _kernels().layer_masked_step(
        m,
        den,
        p,
        mask,
        _or_empty(momentum, p),
        f(thr),
        f(weight),
        f(1.0),
        DECISION_CODES[decision],
        f(div_eps),
        f(neg_step),
    )


def layer_held_step(
    eff: np.ndarray,
    m: np.ndarray,
    den: np.ndarray,
    p: np.ndarray,
    bias_correction2_sqrt: float,
    adam_eps: float,
    neg_step: float,
) -> None:
    """den ← den/√(1−β₂ᵗ) + ε (den holds √v on entry); p ← p + neg_step ·
    (eff ∘ m)/den."""
    f = p.dtype.type
    _kernels().layer_held_step(
        eff, m, den, p, f(bias_correction2_sqrt), f(adam_eps), f(neg_step)
    )


def _or_empty(a: np.ndarray | None, like: np.ndarray) -> np.ndarray:
    return np.empty(0, like.dtype) if a is None else a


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


def _compile(numba) -> SimpleNamespace:  # noqa: ANN001, C901 - the numba module
    # error_model="numpy": IEEE division (no ZeroDivisionError check), which
    # lets the loops vectorise; "contract" (on the function that multiplies
    # and adds) fuses the lerp's multiply-add, as torch's lerp does; "reassoc"
    # lets a float64 sum vectorise.  The lerp is torch's: exact at both ends.
    jit = numba.njit(cache=True, error_model="numpy", nogil=True)
    fma = numba.njit(cache=True, error_model="numpy", nogil=True, fastmath={"contract"})
    summing = numba.njit(
        cache=True, error_model="numpy", nogil=True, fastmath={"reassoc"}
    )

    @jit
    def d_of(m, den, w, code, eps):  # noqa: ANN001, ANN202
        u = m / den
        if code == 0:
            return abs(u) / (abs(w) + eps)
        if code == 1:
            return abs(w) / (abs(u) + eps)
        return abs(u * w)

    @jit
    def decide(m, den, w, eps, code, d):  # noqa: ANN001, ANN202
        for i in range(d.shape[0]):
            d[i] = d_of(m[i], den[i], w[i], code, eps)

    @jit
    def segment_mean(d, lengths, out):  # noqa: ANN001, ANN202
        start = 0
        for s in range(lengths.shape[0]):
            acc = d.dtype.type(0.0)
            for i in range(start, start + lengths[s]):
                acc += d[i]
            out[s] = acc / d.dtype.type(lengths[s])
            start += lengths[s]

    @fma
    def mask_segment(d, t, mask, momentum, weight, one, m, work):  # noqa: ANN001, ANN202
        # one loop per case, so that each vectorises (no branch inside)
        zero = one - one
        if momentum.shape[0] == 0:
            for i in range(d.shape[0]):
                k = one if d[i] >= t else zero
                mask[i] = k
                work[i] = m[i] * k
        elif weight < 0.5:
            for i in range(d.shape[0]):
                k = one if d[i] >= t else zero
                mask[i] = k
                z = momentum[i] + weight * (k - momentum[i])
                momentum[i] = z
                work[i] = m[i] * z
        else:
            for i in range(d.shape[0]):
                k = one if d[i] >= t else zero
                mask[i] = k
                z = k - (k - momentum[i]) * (one - weight)
                momentum[i] = z
                work[i] = m[i] * z

    @jit
    def masked_numerator(d, thr, lengths, mask, momentum, weight, one, m, work):  # noqa: ANN001, ANN202
        start = 0
        for s in range(lengths.shape[0]):
            end = start + lengths[s]
            mask_segment(
                d[start:end],
                thr[s],
                mask[start:end],
                momentum[start:end] if momentum.shape[0] else momentum,
                weight,
                one,
                m[start:end],
                work[start:end],
            )
            start = end

    @jit
    def flat_mask(
        m, den, w, code, eps, lengths, lam, mask, momentum, weight, one, work, d, mu
    ):  # noqa: ANN001, ANN202, E501
        decide(m, den, w, eps, code, d)
        segment_mean(d, lengths, mu)
        for s in range(mu.shape[0]):
            mu[s] = mu[s] * lam  # the threshold λμ of each layer
        masked_numerator(d, mu, lengths, mask, momentum, weight, one, m, work)

    @summing
    def layer_decide(m, den, w, bc2, adam_eps, code, div_eps):  # noqa: ANN001, ANN202
        s = 0.0
        for i in range(m.shape[0]):
            q = den[i] / bc2 + adam_eps
            den[i] = q
            s += d_of(m[i], q, w[i], code, div_eps)
        return s

    @fma
    def adam_moments(g, m, v, w1, b2, c2, one):  # noqa: ANN001, ANN202
        # torch's lerp (exact at both ends) and β₂v + (1 − β₂)g²
        d = g - m
        m1 = m + w1 * d if w1 < 0.5 else g - d * (one - w1)
        return m1, v * b2 + c2 * g * g

    @jit
    def adam_denominator(v, bc2, adam_eps):  # noqa: ANN001, ANN202
        # its own function: the caller's "reassoc" (for its sum) stays off it
        return np.sqrt(v) / bc2 + adam_eps

    @summing
    def layer_fused_decide(g, m, v, den, w, w1, b2, c2, one, bc2, adam_eps, code, eps):  # noqa: ANN001, ANN202, E501
        s = 0.0
        for i in range(m.shape[0]):
            mi, vi = adam_moments(g[i], m[i], v[i], w1, b2, c2, one)
            m[i] = mi
            v[i] = vi
            q = adam_denominator(vi, bc2, adam_eps)
            den[i] = q
            s += d_of(mi, q, w[i], code, eps)
        return s

    @fma
    def layer_masked_step(  # noqa: ANN202
        m,
        den,
        p,
        mask,
        momentum,
        thr,
        weight,
        one,
        code,
        div_eps,
        neg_step,  # noqa: ANN001
    ):
        # one loop per case, so that each vectorises (no branch inside)
        zero = one - one
        if momentum.shape[0] == 0:
            for i in range(m.shape[0]):
                k = one if d_of(m[i], den[i], p[i], code, div_eps) >= thr else zero
                mask[i] = k
                p[i] = p[i] + (neg_step * (m[i] * k)) / den[i]
        elif weight < 0.5:
            for i in range(m.shape[0]):
                k = one if d_of(m[i], den[i], p[i], code, div_eps) >= thr else zero
                mask[i] = k
                z = momentum[i] + weight * (k - momentum[i])
                momentum[i] = z
                p[i] = p[i] + (neg_step * (m[i] * z)) / den[i]
        else:
            for i in range(m.shape[0]):
                k = one if d_of(m[i], den[i], p[i], code, div_eps) >= thr else zero
                mask[i] = k
                z = k - (k - momentum[i]) * (one - weight)
                momentum[i] = z
                p[i] = p[i] + (neg_step * (m[i] * z)) / den[i]

    @jit
    def layer_held_step(eff, m, den, p, bc2, adam_eps, neg_step):  # noqa: ANN001, ANN202
        for i in range(p.shape[0]):
            q = den[i] / bc2 + adam_eps
            den[i] = q
            p[i] = p[i] + (neg_step * (m[i] * eff[i])) / q

    return SimpleNamespace(
        decide=decide,
        segment_mean=segment_mean,
        masked_numerator=masked_numerator,
        flat_mask=flat_mask,
        layer_decide=layer_decide,
        layer_fused_decide=layer_fused_decide,
        layer_masked_step=layer_masked_step,
        layer_held_step=layer_held_step,
    )
