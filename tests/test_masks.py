"""The mask of one layer on small hand-computed tensors (SPEC §1.2–1.4)."""

import pytest
import torch

from gmrl_lite.masks import (
    DIV_EPS,
    decision_matrix,
    gm_mask,
    heaviside_mask,
    run_threshold,
)


def test_decision_matrices_by_hand():
    u = torch.tensor([0.2, -0.3, 0.0, 1.0])
    w = torch.tensor([0.1, 0.6, 2.0, -0.5])
    torch.testing.assert_close(
        decision_matrix(u, w, "u/w"),
        torch.tensor([2.0, 0.5, 0.0, 2.0]),
        rtol=1e-6,
        atol=0,
    )
    torch.testing.assert_close(
        decision_matrix(u, w, "w/u"),
        torch.tensor([0.5, 2.0, 2.0 / DIV_EPS, 0.5]),
        rtol=1e-6,
        atol=0,
    )
    torch.testing.assert_close(
        decision_matrix(u, w, "u*w"),
        torch.tensor([0.02, 0.18, 0.0, 0.5]),
        rtol=1e-6,
        atol=0,
    )


def test_division_by_zero_is_finite():
    zeros = torch.zeros(5)
    other = torch.tensor([0.0, 1.0, -1.0, 1e-30, 3.0])
    for decision in ("u/w", "w/u", "u*w"):
        for x, w in ((zeros, other), (other, zeros), (zeros, zeros)):
            d = decision_matrix(x, w, decision)
            assert torch.isfinite(d).all() and (d >= 0).all(), (decision, x, w, d)


def test_unknown_decision_is_rejected():
    with pytest.raises(ValueError, match="decision must be one of"):
        decision_matrix(torch.ones(2), torch.ones(2), "u+w")


def test_mean_threshold_and_ties_are_active():
    d = torch.tensor([1.0, 2.0, 3.0, 6.0])  # mean 3
    mu = run_threshold(d)
    assert mu.dtype == torch.float64 and mu.tolist() == [3.0]
    # λ = 1: the threshold is 3, and the tie D = 3 is kept, H(0) = 1
    assert heaviside_mask(d, mu * 1.0).tolist() == [0.0, 0.0, 1.0, 1.0]
    assert heaviside_mask(d, mu * 0.5).tolist() == [0.0, 1.0, 1.0, 1.0]
    assert heaviside_mask(d, mu * 0.0).tolist() == [1.0, 1.0, 1.0, 1.0]
    assert heaviside_mask(d, mu * 2.0).tolist() == [0.0, 0.0, 0.0, 1.0]


def test_all_equal_entries_are_all_active():
    d = torch.full((3, 3), 0.25)
    assert (
        gm_mask(d, torch.ones(3, 3), 1.0).sum() == 9
    )  # every entry ties with the mean


def test_runs_are_thresholded_separately():
    d = torch.tensor([[1.0, 3.0, 2.0], [10.0, 20.0, 30.0]])  # two runs
    mu = run_threshold(d, runs=2)
    assert mu.tolist() == [2.0, 20.0]
    assert heaviside_mask(d, mu).tolist() == [[0.0, 1.0, 1.0], [0.0, 1.0, 1.0]]
    assert gm_mask(d, torch.ones(2, 3), 1.0, runs=2).tolist() == [
        [0.0, 1.0, 1.0],
        [0.0, 1.0, 1.0],
    ]


def test_comparison_is_made_in_float64():
    """D = 0.1 (float32, slightly above 0.1) against λμ = 0.1 exactly: in
    float32 the threshold would round to D itself and tie; in float64 D is
    above it.  And one ulp below: masked, whatever the threshold's form."""
    d = torch.tensor([0.1], dtype=torch.float32)
    assert float(d) > 0.1
    assert heaviside_mask(d, torch.tensor([0.1], dtype=torch.float64)).item() == 1.0
    above = torch.tensor([float(d)], dtype=torch.float64) + 1e-12
    assert heaviside_mask(d, above).item() == 0.0  # a float32 compare would tie


def test_a_run_alone_and_in_an_ensemble_get_the_same_mask():
    g = torch.Generator().manual_seed(0)
    x, w = torch.randn(7, 10, 29, generator=g), torch.randn(7, 10, 29, generator=g)
    together = gm_mask(x, w, 0.7, runs=7)
    for k in range(7):
        assert torch.equal(together[k], gm_mask(x[k], w[k], 0.7))


def test_percentile_threshold():
    d = torch.arange(1.0, 11.0)  # 1..10
    mu = run_threshold(d, threshold=50)
    assert mu.item() == pytest.approx(5.5)
    assert heaviside_mask(d, mu).sum().item() == 5


def test_gm_mask_of_a_layer_by_hand():
    u = torch.tensor([[0.4, 0.1], [0.05, 0.3]])
    w = torch.tensor([[1.0, 1.0], [0.5, 0.1]])
    # D = [[0.4, 0.1], [0.1, 3.0]], mean 0.9; λ = 0.5 → threshold 0.45
    assert gm_mask(u, w, 0.5).tolist() == [[0.0, 0.0], [0.0, 1.0]]
    # λ = 0.4 → threshold 0.36: 0.4 and 3.0 pass
    assert gm_mask(u, w, 0.4).tolist() == [[1.0, 0.0], [0.0, 1.0]]
