"""Quality against wall time of the dilated network and the feature-pyramid decoder.

Reads the correspondence metrics of checkpoints named ``don:dilated-STEP`` and
``don:fpn-STEP`` (one metrics.json per seed) and the step-time ratio of
``bench/network_cost.py`` (its last line), and plots the fraction of pairs within 0.05 of
the diagonal, single- and multi-object, against the wall time in dilated-step units.

    python scripts/network_curve.py \
        --metrics docs/results/clutter/network/cans-books/seed*/metrics.json \
        --cost docs/results/clutter/network/network_cost.txt \
        --out docs/results/clutter/network/curve.png
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import tyro  # noqa: E402


@dataclass(frozen=True)
class CurveConfig:
    metrics: tuple[Path, ...]
    """metrics.json of `cadon-viz eval correspondence`, one per seed."""
    cost: Path
    """Output of bench/network_cost.py (its last line is JSON)."""
    out: Path = Path("docs/results/clutter/network/curve.png")
    """The figure."""
    size: str = "160x120"
    """The resolution whose step-time ratio converts FPN steps to wall time."""


def main() -> None:
    args = tyro.cli(CurveConfig, description=__doc__.splitlines()[0])
    cost = json.loads(args.cost.read_text().strip().splitlines()[-1])
    ratio = {"dilated": 1.0, "fpn": cost[args.size]["fpn-batch"]["step_ratio"]}
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharex=True)
    for seed, path in enumerate(args.metrics):
        metrics = json.loads(path.read_text())
        for ax, kind in zip(axes, ("single_object", "multi_object"), strict=True):
            for net, colour in (("dilated", "tab:blue"), ("fpn", "tab:orange")):
                points = sorted(
                    (int(name.rsplit("-", 1)[1]) * ratio[net], row["under_0.05"])
                    for name, row in metrics[kind].items() if name.startswith(f"don:{net}-"))
                ax.plot(*zip(*points, strict=True), marker="o", color=colour, alpha=0.8,
                        ls="-" if seed == 0 else "--", label=f"{net}, {path.parent.name}")
    for ax, title in zip(axes, ("single-object", "multi-object (clutter)"), strict=True):
        ax.set_title(f"{title}: pairs within 0.05 of the diagonal")
        ax.set_xlabel(f"wall time, in steps of the dilated network (FPN step = x{ratio['fpn']})")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
