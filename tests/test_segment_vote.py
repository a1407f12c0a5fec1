"""scripts/segment_vote.py: depth segments cut at depth steps, each segment's vote, the match
inside the best-voted segment, and the script end to end on the tiny preset."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "segment_vote.py"
spec = importlib.util.spec_from_file_location("segment_vote", SCRIPT)
vote = importlib.util.module_from_spec(spec)
spec.loader.exec_module(vote)


def two_boxes() -> tuple[np.ndarray, np.ndarray]:
    """A 20x30 depth image: table at 1.0 m, a box at 0.9 m (columns 2-9), another at 0.85 m
    touching it (columns 10-17), and a 2x2 speck; the mask of what stands above the table."""
    depth = np.full((20, 30), 1.0, np.float32)
    depth[5:15, 2:10] = 0.9
    depth[5:15, 10:18] = 0.85
    depth[1:3, 25:27] = 0.9
    return depth, depth < 0.99


def test_touching_objects_are_cut_at_their_depth_step_and_specks_dropped():
    depth, above = two_boxes()
    labels = vote.depth_segments(depth, above, jump=0.01, min_pixels=10)
    left, right = labels[10, 4], labels[10, 14]
    assert left > 0 and right > 0 and left != right
    assert labels[2, 25] == 0  # the speck is under min_pixels
    assert (labels[~above] == 0).all()
    # a step under the threshold does not cut
    joined = vote.depth_segments(depth, above, jump=0.1, min_pixels=10)
    assert joined[10, 4] == joined[10, 14] > 0


def test_votes_are_segment_means_and_the_pick_stays_in_the_best_segment():
    labels = np.zeros((4, 6), np.int32)
    labels[:, :3], labels[:, 3:5] = 1, 2
    likeness = np.where(labels == 1, 3.0, 1.0).astype(np.float32)
    likeness[0, 5] = 0.0  # no segment: never a vote
    votes = vote.segment_votes(labels, likeness)
    assert votes[0] == np.inf and votes[1] == pytest.approx(3.0) and votes[2] == pytest.approx(1.0)
    score = np.full((4, 6), 5.0, np.float32)
    score[2, 1] = 0.0  # the best pixel lies in the worse segment
    score[1, 4] = 1.0
    assert vote.vote_match(score, labels, votes, None) == (4, 1)
    # soft: 0 + 0.1 * 3 beats 1 + 0.1 * 1; with a large weight the better segment wins
    assert vote.vote_match(score, labels, votes, 0.1) == (1, 2)
    assert vote.vote_match(score, labels, votes, 10.0) == (4, 1)
    # no segment at all: the plain best pixel
    none = np.zeros_like(labels)
    assert vote.vote_match(score, none, vote.segment_votes(none, likeness), None) == (1, 2)


def test_the_script_scores_every_rule_on_the_same_clicks(tiny_sim, tiny_don, tmp_path):
    vote.main(tiny_sim, tiny_don, out=tmp_path / "vote", softs=(2.0,))
    rows = json.loads((tmp_path / "vote" / "vote.json").read_text())["rows"]
    assert list(rows) == ["plain", "context", "depth-pick", "depth-soft 2", "truth-pick",
                          "truth-soft 2"]
    assert rows["context"]["versus_context"]["difference"] == 0
    for r in rows.values():
        shares = [r[o] for o in ("same_instance", "same_category", "other_category",
                                 "distractor", "background")]
        assert sum(shares) == pytest.approx(1.0)
        assert r["clicks"] == pytest.approx(shares[0] + shares[1])
    assert "truth-pick" in (tmp_path / "vote" / "vote.md").read_text()
