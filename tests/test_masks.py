"""The mask of one layer on small hand-computed tensors (SPEC §1.2–1.4)."""

import pytest
import torch

from gmrl_lite.masks import (
    DIV_EPS,
    Segments,
    active_rows,
    decision_matrix,
    gm_mask,
    heaviside_mask,
    segment_threshold,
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
    mu = segment_threshold(d, Segments([4]))
    assert mu.tolist() == [3.0]
    # λ = 1: the threshold is 3, and the tie D = 3 is kept, H(0) = 1
    assert heaviside_mask(d, mu, 1.0).tolist() == [0.0, 0.0, 1.0, 1.0]
    assert heaviside_mask(d, mu, 0.5).tolist() == [0.0, 1.0, 1.0, 1.0]
    assert heaviside_mask(d, mu, 0.0).tolist() == [1.0, 1.0, 1.0, 1.0]
    assert heaviside_mask(d, mu, 2.0).tolist() == [0.0, 0.0, 0.0, 1.0]


def test_all_equal_entries_are_all_active():
    d = torch.full((3, 3), 0.25)
    assert (
        gm_mask(d, torch.ones(3, 3), 1.0).sum() == 9
    )  # every entry ties with the mean


def test_segments_are_thresholded_separately():
    d = torch.tensor([1.0, 3.0, 10.0, 20.0, 30.0])
    for loop in (False, True):  # one segment_reduce, or a loop over layers
        segments = Segments([2, 3])
        segments.loop = loop
        mu = segment_threshold(d, segments)
        assert mu.tolist() == [2.0, 20.0]
        assert heaviside_mask(d, mu, 1.0, segments).tolist() == [
            0.0,
            1.0,
            0.0,
            1.0,
            1.0,
        ]
        assert segments.abs_sums(-d).tolist() == [4.0, 60.0]
    assert gm_mask(d, torch.ones(5), 1.0, sizes=[2, 3]).tolist() == [
        0.0,
        1.0,
        0.0,
        1.0,
        1.0,
    ]


def test_percentile_threshold():
    d = torch.arange(1.0, 11.0)  # 1..10
    mu = segment_threshold(d, Segments([10]), threshold=50)
    assert mu.item() == pytest.approx(5.5)
    assert heaviside_mask(d, mu, 1.0).sum().item() == 5


def test_gm_mask_of_a_layer_by_hand():
    u = torch.tensor([[0.4, 0.1], [0.05, 0.3]])
    w = torch.tensor([[1.0, 1.0], [0.5, 0.1]])
    # D = [[0.4, 0.1], [0.1, 3.0]], mean 0.9; λ = 0.5 → threshold 0.45
    assert gm_mask(u, w, 0.5).tolist() == [[0.0, 0.0], [0.0, 1.0]]
    # λ = 0.4 → threshold 0.36: 0.4 and 3.0 pass
    assert gm_mask(u, w, 0.4).tolist() == [[1.0, 0.0], [0.0, 1.0]]


def test_active_rows():
    mask = torch.tensor([[0.0, 1.0], [0.0, 0.0], [1.0, 1.0]])
    assert active_rows(mask) == (2, 3)
    assert active_rows(torch.tensor([1.0, 0.0, 1.0])) == (2, 3)
