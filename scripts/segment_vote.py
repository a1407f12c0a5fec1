"""An object-level vote in clutter: which segment of the target looks most like the clicked
object, and the best match searched inside it; measured on one model's held-out clicks
(``cadon-viz eval landing``'s) beside the plain search and the object context.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/segment_vote.py --dataset /tmp/cb320 \
        --model RUN_OR_CHECKPOINT --out results/segment_vote

Segments are the pieces of the target's pixels above its table plane (its depth, no labels)
cut at depth steps of more than ``--jump`` metres between neighbouring pixels (``depth``), or,
to report how far the vote could go with perfect segments, the ground-truth instances
(``truth``: labels used to report only). A segment's vote is the mean over its pixels of the
likeness to the clicked object (:func:`cadon_viz.model.context.likeness_image`). Rules:
``SEG-pick`` searches the segment of best vote only (with the object context);
``SEG-soft V`` adds ``V x`` the pixel's segment vote to the context score (pixels outside
every segment take the worst vote). Each rule's clicks on the clicked category come with a
95% interval over clicks and the paired difference to the object context search on the same
clicks. Writes OUT/vote.md and OUT/vote.json; the last line printed is the JSON.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import torch
import tyro
from tqdm import tqdm

from cadon_viz.data import Dataset
from cadon_viz.data.foreground import frame_above_table
from cadon_viz.eval.landing import clicks_by_source, outcome, sample_clicks
from cadon_viz.eval.landing_rates import OUTCOMES, category_rate, paired_rate_difference
from cadon_viz.eval.methods import load_methods
from cadon_viz.model.context import ObjectContext, clicked_object, context_image, likeness_image
from cadon_viz.model.scale import describe_as


def depth_segments(depth: np.ndarray, above: np.ndarray, jump: float = 0.01,
                   min_pixels: int = 30) -> np.ndarray:
    """``int32 (H, W)`` segment labels (0: none): the pixels above the table, cut where the
    depth steps by more than ``jump`` to a 4-neighbour, split into 4-connected pieces of at
    least ``min_pixels``."""
    d = np.where(np.isfinite(depth), depth, 0).astype(np.float32)
    edge = np.zeros(d.shape, bool)
    step_x = np.abs(np.diff(d, axis=1)) > jump
    step_y = np.abs(np.diff(d, axis=0)) > jump
    edge[:, 1:] |= step_x
    edge[:, :-1] |= step_x
    edge[1:] |= step_y
    edge[:-1] |= step_y
    count, labels = cv2.connectedComponents((above & ~edge).astype(np.uint8), connectivity=4)
    sizes = np.bincount(labels.ravel(), minlength=count)
    small = sizes < min_pixels
    small[0] = True
    labels[small[labels]] = 0
    return labels.astype(np.int32)


def segment_votes(labels: np.ndarray, likeness: np.ndarray) -> np.ndarray:
    """``float (L,)``: each label's mean likeness (label 0 and empty labels: +inf)."""
    n = int(labels.max()) + 1
    counts = np.bincount(labels.ravel(), minlength=n)
    sums = np.bincount(labels.ravel(), weights=likeness.ravel().astype(np.float64), minlength=n)
    votes = np.full(n, np.inf)
    votes[counts > 0] = sums[counts > 0] / counts[counts > 0]
    votes[0] = np.inf
    return votes


def vote_match(score: np.ndarray, labels: np.ndarray, votes: np.ndarray,
               soft: float | None) -> tuple[int, int]:
    """The match: inside the best-voted segment (``soft`` None), or with ``soft x`` each
    pixel's segment vote added (pixels of no segment take the worst finite vote)."""
    finite = votes[np.isfinite(votes)]
    if finite.size == 0:
        flat = int(np.argmin(score))
    elif soft is None:
        flat = int(np.argmin(np.where(labels == int(np.argmin(votes)), score, np.inf)))
    else:
        per_label = np.where(np.isfinite(votes), votes, finite.max())
        flat = int(np.argmin(score + np.float32(soft) * per_label[labels]))
    return flat % score.shape[1], flat // score.shape[1]


@torch.no_grad()
def main(dataset: Path, model: Path, out: Path = Path("results/segment_vote"),
         clutter_scale: float = 2.0, softs: tuple[float, ...] = (2.0, 8.0), jump: float = 0.01,
         seed: int = 0) -> None:
    """Scores every rule on the same clicks; see the module docstring."""
    ds = Dataset.open(dataset)
    methods = load_methods((model,), False, (clutter_scale,) if clutter_scale != 1 else ())
    name, method = list(methods.items())[-1]
    base = ObjectContext()
    rules = ["plain", "context"] + [f"{s}-{r}" for s in ("depth", "truth")
                                    for r in ["pick", *(f"soft {v:g}" for v in softs)]]
    clicks, targets, frames = sample_clicks(ds, 4, 10, seed, 0)
    target_desc, segments = [], []
    for t in targets:
        frame = frames[(t.scene, t.frame)]
        target_desc.append(describe_as(method, frame.rgb()[None], True)[0].float())
        segments.append({"depth": depth_segments(np.asarray(frame.depth()), t.above_table,
                                                 jump),
                         "truth": np.asarray(t.instance_mask, np.int32)})
    codes = {r: np.full((len(clicks), len(targets)), -1, np.int8) for r in rules}
    by_source = clicks_by_source(clicks)
    for key, members in tqdm(by_source.items(), desc=f"{name} clicks", unit="frame"):
        source = method.describe(frames[key].rgb()[None])[0].float()
        objects = clicked_object(source, frame_above_table(frames[key]), base)
        for j, t in enumerate(targets):
            wanted = [i for i in members if clicks[i].clicked.category in t.shows]
            if not wanted:
                continue
            like = likeness_image(target_desc[j], objects)
            ctx = context_image(like, base.radius_px(*like.shape))
            votes = {s: segment_votes(lab, like) for s, lab in segments[j].items()}
            for i in wanted:
                u, v = clicks[i].uv
                query = source[:, v, u][:, None, None]
                squared = (target_desc[j] - query).pow(2).sum(0).numpy()
                score = squared + np.float32(base.weight) * ctx
                for r in rules:
                    if r == "plain":
                        flat = int(np.argmin(squared))
                        mu, mv = flat % squared.shape[1], flat // squared.shape[1]
                    elif r == "context":
                        flat = int(np.argmin(score))
                        mu, mv = flat % score.shape[1], flat // score.shape[1]
                    else:
                        seg, rule = r.split("-")
                        soft = None if rule == "pick" else float(rule.split()[1])
                        mu, mv = vote_match(score, segments[j][seg], votes[seg], soft)
                    codes[r][i, j] = OUTCOMES.index(outcome(t.instance_mask[mv, mu], t.objects,
                                                            clicks[i].clicked))
    totals = (codes["plain"] >= 0).sum(1)
    hits = {r: ((c == 0) | (c == 1)).sum(1) for r, c in codes.items()}
    rows = {}
    for r in rules:
        rate, low, high = category_rate(hits[r], totals, seed=seed)
        shares = {o: float((codes[r] == k).sum() / max(totals.sum(), 1))
                  for k, o in enumerate(OUTCOMES)}
        rows[r] = {"clicks": rate, "clicks_ci95": [low, high], **shares,
                   "versus_context": paired_rate_difference(hits[r], hits["context"], totals,
                                                            seed=seed)}
    lines = [f"{name}: {int((totals > 0).sum())} clicks; segments cut at depth steps of {jump} m",
             "", "| rule | clicks on the clicked category [95%] | - context [95%] | "
             + " | ".join(o.replace("_", " ") for o in OUTCOMES) + " |",
             "|---|---|---|" + "---|" * len(OUTCOMES)]
    for r, row in rows.items():
        d = row["versus_context"]
        lines.append(f"| {r} | {row['clicks']:.3f} [{row['clicks_ci95'][0]:.3f}, "
                     f"{row['clicks_ci95'][1]:.3f}] | {d['difference']:+.3f} [{d['low']:+.3f}, "
                     f"{d['high']:+.3f}] | " + " | ".join(f"{row[o]:.3f}" for o in OUTCOMES)
                     + " |")
    out.mkdir(parents=True, exist_ok=True)
    (out / "vote.md").write_text("\n".join(lines) + "\n")
    (out / "vote.json").write_text(json.dumps({"model": name, "jump": jump, "rows": rows},
                                              indent=1) + "\n")
    print("\n".join(lines))
    print(json.dumps({"model": name, "rows": rows}))


if __name__ == "__main__":
    tyro.cli(main)
