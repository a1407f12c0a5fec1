"""Loss values on hand-made descriptors."""

from __future__ import annotations

import pytest
import torch

from cadon_viz.model.loss import (
    PairTerm,
    descriptor_distance,
    gather_descriptors,
    match_loss,
    nonmatch_loss,
    total_loss,
)


def _at_distances(distances: list[float]) -> tuple[torch.Tensor, torch.Tensor]:
    d_a = torch.zeros(len(distances), 3)
    d_b = torch.zeros(len(distances), 3)
    d_b[:, 1] = torch.tensor(distances)
    return d_a, d_b


def test_match_loss_is_mean_squared_distance():
    d_a = torch.tensor([[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]])
    d_b = torch.zeros(3, 2)
    assert match_loss(d_a, d_b).item() == pytest.approx((0 + 1 + 4) / 3)
    w = torch.tensor([1.0, 1.0, 0.0])
    assert match_loss(d_a, d_b, w).item() == pytest.approx(0.5)
    assert match_loss(torch.zeros(0, 2), torch.zeros(0, 2)).item() == 0.0


def test_nonmatch_loss_divides_by_hard_negatives_only():
    d_a, d_b = _at_distances([0.1, 0.3, 0.6, 2.0])
    # hinges 0.4, 0.2, 0, 0 -> (0.16 + 0.04) / 2
    assert nonmatch_loss(d_a, d_b, margin=0.5).item() == pytest.approx(0.1, abs=1e-5)
    assert nonmatch_loss(d_a, d_b, margin=1.0).item() == pytest.approx(
        (0.81 + 0.49 + 0.16) / 3, abs=1e-5
    )
    far_a, far_b = _at_distances([0.7, 3.0])
    assert nonmatch_loss(far_a, far_b).item() == 0.0


def test_nonmatch_loss_over_all_pairs_fades_as_pairs_clear_the_margin():
    d_a, d_b = _at_distances([0.1, 0.3, 0.6, 2.0])
    # hinges 0.4, 0.2, 0, 0 -> (0.16 + 0.04) / 4: the two cleared pairs count
    assert nonmatch_loss(d_a, d_b, 0.5, normalise="all").item() == pytest.approx(
        0.05, abs=1e-5)
    w = torch.tensor([1.0, 0.5, 1.0, 0.0])  # the zero-weight pair does not count
    assert nonmatch_loss(d_a, d_b, 0.5, w, normalise="all").item() == pytest.approx(
        (0.16 + 0.02) / 3, abs=1e-5)


def test_weighted_nonmatch_loss_scales_pairs_and_ignores_zero_weights():
    d_a, d_b = _at_distances([0.1, 0.3, 0.6])
    w = torch.tensor([1.0, 0.5, 1.0])
    assert nonmatch_loss(d_a, d_b, 0.5, w).item() == pytest.approx((0.16 + 0.02) / 2, abs=1e-5)
    w0 = torch.tensor([0.0, 1.0, 1.0])
    assert nonmatch_loss(d_a, d_b, 0.5, w0).item() == pytest.approx(0.04, abs=1e-5)


def test_gradients_stay_finite_for_identical_descriptors():
    d = torch.ones(4, 5, requires_grad=True)
    loss = nonmatch_loss(d, d.detach().clone()) + match_loss(d, d.detach().clone())
    loss.backward()
    assert torch.isfinite(d.grad).all()
    assert descriptor_distance(d, d).max().item() < 1e-5


def test_gather_descriptors_is_bilinear_and_exact_on_pixel_centres():
    h, w = 4, 6
    v, u = torch.meshgrid(torch.arange(h).float(), torch.arange(w).float(), indexing="ij")
    desc = torch.stack([u, v, u * 2 + v]).unsqueeze(0).repeat(2, 1, 1, 1)
    desc[1] += 100
    uv = torch.tensor([[0.0, 0.0], [5.0, 3.0], [2.25, 1.5], [4.5, 2.75]])
    index = torch.tensor([0, 0, 1, 1])
    got = gather_descriptors(desc, index, uv)
    expect = torch.stack([uv[:, 0], uv[:, 1], 2 * uv[:, 0] + uv[:, 1]], -1)
    expect[2:] += 100
    assert torch.allclose(got, expect, atol=1e-5)


def test_total_loss_sums_scaled_terms_and_survives_empty_terms():
    desc = torch.zeros(2, 2, 3, 3, requires_grad=True)
    with torch.no_grad():
        desc[1, 0] = 1.0  # image 1 differs by 1 in channel 0 everywhere
    uv = torch.tensor([[1.0, 1.0]])
    one, zero = torch.tensor([1]), torch.tensor([0])
    match = PairTerm("match", "match", zero, uv, one, uv, scale=2.0)
    nonmatch = PairTerm("nonmatch", "nonmatch", zero, uv, zero, uv)  # distance 0: hinge 0.5
    empty = PairTerm("empty", "nonmatch", zero[:0], uv[:0], zero[:0], uv[:0])
    total, parts = total_loss(desc, (match, nonmatch, empty), margin=0.5)
    assert parts["match"].item() == pytest.approx(1.0)
    assert parts["nonmatch"].item() == pytest.approx(0.25, abs=1e-5)
    assert parts["empty"].item() == 0.0
    assert total.item() == pytest.approx(2.25, abs=1e-5)
    only_empty, _ = total_loss(desc, (empty,))
    only_empty.backward()  # still part of the graph
    assert desc.grad is not None


# --------------------------------------------------------------------------- distributional loss


def test_softmax_match_loss_is_low_at_the_true_cell_and_high_elsewhere():
    from cadon_viz.model.loss import softmax_match_loss

    descriptors = torch.zeros(2, 2, 16, 16)  # image 1: 2x2 cells of 8 px
    descriptors[1, 0, 8:, :8] = 3.0  # cell (row 1, col 0) of image 1 differs
    d_a = torch.tensor([[3.0, 0.0]])
    index_b = torch.tensor([1])
    right = softmax_match_loss(d_a, descriptors, index_b, torch.tensor([[2.0, 12.0]]))
    wrong = softmax_match_loss(d_a, descriptors, index_b, torch.tensor([[12.0, 2.0]]))
    assert right < 0.01 < 5.0 < wrong


def test_softmax_term_trains_the_descriptors():
    from cadon_viz.model.loss import PairTerm, term_loss

    descriptors = torch.randn(2, 4, 16, 24, requires_grad=True)
    term = PairTerm("match", "softmax", torch.tensor([0, 0]), torch.tensor([[1.0, 1.0],
                    [5.0, 9.0]]), torch.tensor([1, 1]), torch.tensor([[3.0, 2.0], [20.0, 12.0]]))
    loss = term_loss(descriptors, term)
    loss.backward()
    assert loss > 0 and descriptors.grad[1].abs().sum() > 0
    empty = PairTerm("match", "softmax", torch.zeros(0, dtype=torch.long), torch.zeros(0, 2),
                     torch.zeros(0, dtype=torch.long), torch.zeros(0, 2))
    assert term_loss(descriptors, empty) == 0


def test_loss_config_refuses_what_it_does_not_know():
    from cadon_viz.model.loss import LossConfig

    with pytest.raises(ValueError, match="--loss.match"):
        LossConfig(match="cosine")
    with pytest.raises(ValueError, match="--loss.temperature"):
        LossConfig(temperature=0)
