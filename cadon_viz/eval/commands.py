"""``cadon-viz eval correspondence | classify | tsne`` and ``cadon-viz benchmark``."""

from __future__ import annotations

from pathlib import Path


def _model_name(path: Path, meta: dict) -> str:
    variant = meta.get("variant")
    stem = path.name if path.is_dir() else path.stem
    return f"{variant}:{stem}" if variant and variant not in stem else stem


def correspondence(
    benchmark: Path,
    models: tuple[Path, ...] = (),
    daisy: bool = False,
    dataset: Path | None = None,
    out: Path = Path("results/correspondence"),
    max_pairs: int = 2000,
    seed: int = 0,
) -> int:
    """Best-match keypoint errors of each model (and DAISY): CDF figure and metrics JSON.

    Args:
        benchmark: keypoints.json (from `cadon-viz benchmark` or `cadon-label export`).
        models: Trained runs or checkpoints to compare.
        daisy: Add the DAISY baseline (scikit-image).
        dataset: Dataset root of the images (default: recorded in the benchmark, else its
            folder).
        out: Folder for cdf.png and metrics.json.
        max_pairs: Evaluate at most this many pairs per target kind (seeded sample).
        seed: Seed of the pair sample.
    """
    import json

    from cadon_viz.data import Dataset, DatasetError
    from cadon_viz.data.layout import atomic_write_text
    from cadon_viz.eval.correspondence import evaluate, plot_cdfs
    from cadon_viz.eval.daisy import Daisy
    from cadon_viz.eval.keypoints import load_keypoints
    from cadon_viz.model.infer import DescriptorModel

    try:
        content = load_keypoints(benchmark)
        root = dataset or _dataset_root(benchmark, content.dataset)
        ds = Dataset.open(root)
        methods = {}
        for path in models:
            model = DescriptorModel.load(path)
            methods[_model_name(path, model.meta)] = model
    except (DatasetError, FileNotFoundError, ValueError) as e:
        print(f"ERROR {e}")
        return 1
    if daisy:
        methods["DAISY"] = Daisy()
    if not methods:
        print("ERROR nothing to evaluate: pass --models and/or --daisy")
        return 1
    results, metrics = {}, {}
    for kind in ("single_object", "multi_object"):
        res = evaluate(ds, content, methods, kind, max_pairs=max_pairs, seed=seed)
        if any(r.errors.size for r in res.values()):
            results[kind] = res
            metrics[kind] = {name: r.metrics() for name, r in res.items()}
    if not results:
        print(f"ERROR {benchmark}: no evaluation pairs (needs single-object query images)")
        return 1
    out.mkdir(parents=True, exist_ok=True)
    plot_cdfs(results, out / "cdf.png")
    atomic_write_text(out / "metrics.json", json.dumps(metrics, indent=1) + "\n")
    for kind, per_method in metrics.items():
        for name, m in per_method.items():
            print(f"{kind:14s} {name:28s} pairs={m['pairs']:5d} <0.05={m['under_0.05']:.3f} "
                  f"median={m['median']:.4f} auc={m['auc_0.10']:.3f}")
    print(f"wrote {out / 'cdf.png'} and {out / 'metrics.json'}")
    return 0


def _dataset_root(benchmark: Path, recorded: str | None) -> Path:
    if recorded:
        p = Path(recorded)
        return p if p.is_absolute() else (benchmark.parent / p)
    return benchmark.parent
