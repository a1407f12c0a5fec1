"""``cadon-viz eval correspondence | classify | tsne | landing | pair``, ``cadon-viz benchmark`` and
``cadon-viz report``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import tyro

from cadon_viz.eval.methods import (
    SearchOptions,
    clutter_variants,
    load_methods,
    methods_under,
    reference_name,
)

# the query-time settings' fields as top-level options (--clutter-scales, --object-context, ...)
Search = Annotated[SearchOptions, tyro.conf.arg(name="")]
DEFAULT_SEARCH = SearchOptions()


def _record(out: Path) -> None:
    """Writes the exact command line beside the results (``cadon-viz report`` quotes it)."""
    from cadon_viz.cli import invocation
    from cadon_viz.data.files import atomic_write_text

    atomic_write_text(out / "command.txt", invocation() + "\n")


def correspondence(
    benchmark: Path,
    models: tuple[Path, ...] = (),
    daisy: bool = False,
    dataset: Path | None = None,
    out: Path = Path("results/correspondence"),
    max_pairs: int = 2000,
    reference: str | None = None,
    seed: int = 0,
    search: Search = DEFAULT_SEARCH,
) -> int:
    """Best-match keypoint errors of each model (and DAISY): CDF figure and metrics JSON.

    Every figure comes with a 95% bootstrap interval that resamples query keypoints (each with
    all its pairs; ``ci95``), and
    every method with its paired difference to ``--reference`` on the same pairs
    (``metrics.json["paired"]``); single-object pairs are also scored apart by whether the
    target shows the query's own instance or another instance of its category.

    Args:
        benchmark: keypoints.json (from `cadon-viz benchmark` or `cadon-label export`).
        models: Trained runs or checkpoints to compare.
        daisy: Add the DAISY baseline (scikit-image).
        dataset: Dataset root of the images (default: recorded in the benchmark, else its
            folder).
        out: Folder for cdf.png and metrics.json.
        max_pairs: Evaluate at most this many pairs per target kind (seeded sample).
        reference: Method name the paired differences are taken against (default: ``don``
            when a model is named so, else none are taken).
        seed: Seed of the pair sample and of the bootstrap.
        search: Query-time settings every model is evaluated again with
            (``--clutter-scales``, ``--object-context``, ``--context-radius``:
            :class:`~cadon_viz.eval.methods.SearchOptions`).
    """
    import json

    from cadon_viz.data import Dataset
    from cadon_viz.data.files import atomic_write_text
    from cadon_viz.data.keypoints import load_keypoints
    from cadon_viz.errors import at_least, writable_dir
    from cadon_viz.eval.consistency import check_against_dataset
    from cadon_viz.eval.correspondence import evaluate, plot_cdfs
    from cadon_viz.eval.intervals import (
        kind_metrics,
        paired_table,
        query_clusters,
        split_metrics,
    )
    from cadon_viz.eval.measure_stats import add_measures, plot_measure_cdfs
    from cadon_viz.eval.metrics import metric_lines
    from cadon_viz.eval.outcomes import ERRORS_FILE, Scored, pairs_key, save_scored
    from cadon_viz.eval.pairs import evaluation_pairs, same_instance

    # every check before the first pair is computed; a UserError is one ERROR line (cli)
    at_least("--max-pairs", max_pairs, 1)
    writable_dir(out)
    content = load_keypoints(benchmark)
    root = dataset or _dataset_root(benchmark, content.dataset)
    ds = Dataset.open(root)
    check_against_dataset(content, ds, benchmark)
    methods = methods_under(models, daisy, search)
    if not methods:
        print("ERROR nothing to evaluate: pass --models and/or --daisy")
        return 1
    reference = reference_name(reference, methods)
    results, metrics, paired = {}, {}, {}
    keys, per_pair, shared = {}, {}, {}  # each pair's error, kept for `eval pair`
    for kind in ("single_object", "multi_object"):
        res = evaluate(ds, content, methods, kind, max_pairs=max_pairs, seed=seed)
        if any(r.errors.size for r in res.values()):
            results[kind] = res
            errors = {name: r.errors for name, r in res.items()}
            pairs = evaluation_pairs(content, kind, max_pairs, seed)  # the pairs just scored
            clusters = query_clusters(pairs)  # resample whole query keypoints
            keys[kind], per_pair[kind], shared[kind] = pairs_key(pairs), errors, {
                "clusters": clusters}
            metrics[kind] = kind_metrics(errors, {n: r.metrics() for n, r in res.items()}, seed,
                                         clusters)
            paired[kind] = paired_table(errors, reference, seed=seed, clusters=clusters)
            for scaled, base in clutter_variants(errors):  # each scale against its model
                if base != reference:
                    paired[kind] |= paired_table({base: errors[base], scaled: errors[scaled]},
                                                 base, seed=seed, clusters=clusters)
            add_measures(metrics[kind], paired[kind], res, reference, clusters, seed)  # DON's
            if kind == "single_object":  # same-instance and cross-instance pairs apart
                same = same_instance(content, pairs)
                for tag, mask in (("same_instance", same), ("cross_instance", ~same)):
                    if mask.any():
                        metrics[f"{kind}_{tag}"] = split_metrics(errors, mask, seed, clusters)
                        add_measures(metrics[f"{kind}_{tag}"], {}, res, reference, clusters,
                                     seed, mask)
    if not results:
        print(f"ERROR {benchmark}: no evaluation pairs (needs single-object query images)")
        return 1
    plot_cdfs(results, out / "cdf.png")
    plot_measure_cdfs(results, out)  # cdf_<measure>.png
    metrics["paired"] = {k: v for k, v in paired.items() if v}
    atomic_write_text(out / "metrics.json", json.dumps(metrics, indent=1) + "\n")
    save_scored(out / ERRORS_FILE, Scored("correspondence", keys, per_pair, shared))
    _record(out)
    print("\n".join(metric_lines(metrics)))
    print(f"wrote {out / 'cdf.png'}, {out / 'metrics.json'} and {ERRORS_FILE}")
    return 0


def _dataset_root(benchmark: Path, recorded: str | None) -> Path:
    if recorded:
        p = Path(recorded)
        return p if p.is_absolute() else (benchmark.parent / p)
    return benchmark.parent


def classify(
    dataset: tyro.conf.Positional[Path],
    featurisers: tuple[str, ...] | None = None,
    weights: Path | None = None,
    imagenet_weights: Path | None = None,
    n_train: int = 600,
    n_test: int = 2000,
    no_full_model: bool = False,
    out: Path = Path("results/classify"),
    seed: int = 0,
    n_global: int = 300,
) -> int:
    """The input-type table: class discovery accuracy (Hungarian), NMI and ARI per input.

    Two rows per input: the full model (the similarity graph of the training sequences,
    the projection net trained on its triplets, K-means) and K-means on the features
    themselves. Ground-truth labels are read only to score.

    Args:
        dataset: Dataset with labelled single-object sequences (two or more per instance).
        featurisers: Inputs to compare (see `cadon-viz graph --help`); default every one
            that needs no weights file (raw, resnet50-random, contrastive, shape-colour), plus
            masked-descriptor with --weights and resnet50-imagenet with --imagenet-weights.
        weights: A DON checkpoint for masked-descriptor.
        imagenet_weights: A local torchvision ResNet-50 ImageNet weights file.
        n_train: Training images (from training sequences).
        n_test: Test images (from held-out sequences of known instances).
        no_full_model: Only the K-means-on-features rows.
        out: Folder for table.md and metrics.json.
        seed: Seed of the image samples, the graph, the projection net and K-means.
        n_global: N_g of the full model's similarity graph (the paper's 300; capped by the
            number of the graph's frames).
    """
    import json

    from tqdm import tqdm

    from cadon_viz.data import Dataset, DatasetError
    from cadon_viz.data.files import atomic_write_text
    from cadon_viz.errors import writable_dir
    from cadon_viz.eval.classify import classify_table, markdown_table
    from cadon_viz.graph.features import FeaturiserConfig, FeaturiserError, make_featuriser

    writable_dir(out)  # before any input is scored
    if featurisers is None:
        featurisers = ("raw", "resnet50-random", "contrastive", "shape-colour")
        featurisers += ("masked-descriptor",) if weights is not None else ()
        featurisers += ("resnet50-imagenet",) if imagenet_weights is not None else ()
    try:
        ds = Dataset.open(dataset)
        built = {}
        for name in featurisers:
            chosen = imagenet_weights if name == "resnet50-imagenet" else weights
            built[name] = make_featuriser(name, FeaturiserConfig(seed=seed, weights=chosen))
        with tqdm(total=len(built), desc="inputs scored", unit="input") as bar:
            results = classify_table(
                ds, built, n_train, n_test, seed, full_model=not no_full_model,
                progress=lambda name: (bar.set_postfix_str(name), bar.update(1)),
                n_global=n_global,
            )
    except (DatasetError, FeaturiserError, ValueError) as e:
        print(f"ERROR {e}")
        return 1
    out.mkdir(parents=True, exist_ok=True)
    table = markdown_table(results)
    atomic_write_text(out / "table.md", table)
    atomic_write_text(out / "metrics.json", json.dumps(results, indent=1) + "\n")
    _record(out)
    print(table)
    print(f"wrote {out / 'table.md'}")
    return 0


def tsne(
    dataset: tyro.conf.Positional[Path],
    models: tuple[Path, ...],
    n_images: int = 50,
    n_pixels: int = 400,
    out: Path = Path("results/tsne"),
    seed: int = 0,
) -> int:
    """TSNE of on-object descriptors per model, coloured by category and by instance.

    Args:
        dataset: Dataset with labelled single-object sequences.
        models: Trained runs or checkpoints (e.g. DON, DON+GT, DON+Hard, DON+Soft).
        n_images: Images sampled per model.
        n_pixels: On-object pixels sampled per image.
        out: Folder for one PNG per model and tsne_all.png side by side.
        seed: Seed of the samples and TSNE.
    """
    from cadon_viz.data import Dataset
    from cadon_viz.errors import at_least, writable_dir
    from cadon_viz.eval.tsne import embed, plot_tsne, sample_pixels

    at_least("--n-images", n_images, 1)
    at_least("--n-pixels", n_pixels, 1)
    writable_dir(out)
    ds = Dataset.open(dataset)
    panels = []
    for name, model in load_methods(models, daisy=False).items():
        sample = sample_pixels(ds, model, n_images, n_pixels, seed)
        xy = embed(sample.descriptors, seed)
        panels.append((name, xy, sample))
        safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in name)
        print(f"wrote {plot_tsne([panels[-1]], out / f'tsne_{safe}.png')}")
    if panels:
        print(f"wrote {plot_tsne(panels, out / 'tsne_all.png')}")
        _record(out)
    return 0


def landing(
    dataset: tyro.conf.Positional[Path],
    models: tuple[Path, ...] = (),
    daisy: bool = False,
    out: Path = Path("results/landing"),
    frames_per_scene: int = 4,
    clicks_per_frame: int = 10,
    reference: str | None = None,
    seed: int = 0,
    training_sequences: int | None = None,
    search: Search = DEFAULT_SEARCH,
) -> int:
    """Where a click lands: the object under each best match in the clutter scenes.

    Clicks are seeded object pixels of the held-out single-object frames. Each is matched into
    every clutter frame that shows its category, and the ground-truth mask under the match
    says whether it landed on the clicked instance, another instance of its category, another
    category, a distractor or the background (truth used to report only). Split rows follow
    (landing.json "splits"): held-out against training instances (with extra clicks on
    training sequences), the clicked category's visible area in the clutter frame (terciles),
    and the best match searched over object pixels only.

    Args:
        dataset: Dataset with held-out single-object sequences and multi-object scenes.
        models: Trained runs or checkpoints.
        daisy: Add the DAISY baseline (scikit-image).
        out: Folder for landing.md, landing.json and landing.png.
        frames_per_scene: Frames taken from each source sequence and clutter scene.
        clicks_per_frame: Clicks drawn on each source frame's object.
        reference: Model name the paired differences of the category rate are taken against
            (default: ``don`` when a model is named so, else none are taken).
        seed: Seed of the clicks and of the bootstrap.
        training_sequences: Training sequences clicked too, for the split rows only
            (default: as many as the held-out sources; 0: none).
        search: Query-time settings every model is evaluated again with
            (``--clutter-scales``, ``--object-context``, ``--context-radius``:
            :class:`~cadon_viz.eval.methods.SearchOptions`); the clutter scale describes
            the clutter frames (the targets) larger.
    """
    import json

    from tqdm import tqdm

    from cadon_viz.data import Dataset
    from cadon_viz.data.files import atomic_write_text
    from cadon_viz.errors import UserError, at_least, writable_dir
    from cadon_viz.eval.landing import landing as land
    from cadon_viz.eval.landing import sample_clicks
    from cadon_viz.eval.landing_rates import plot_landing
    from cadon_viz.eval.landing_split import landing_report, training_objects
    from cadon_viz.eval.outcomes import LANDING_FILE, landing_scored, save_scored

    at_least("--frames-per-scene", frames_per_scene, 1)
    at_least("--clicks-per-frame", clicks_per_frame, 1)
    if training_sequences is not None:
        at_least("--training-sequences", training_sequences, 0)
    writable_dir(out)
    ds = Dataset.open(dataset)
    methods = methods_under(models, daisy, search)
    if not methods:
        print("ERROR nothing to evaluate: pass --models and/or --daisy")
        return 1
    reference = reference_name(reference, methods)
    try:
        clicks, targets, frames = sample_clicks(ds, frames_per_scene, clicks_per_frame, seed,
                                                training_sequences)
    except ValueError as e:
        raise UserError(str(e)) from None
    results = [land(method.describe, name, clicks, targets, frames,
                    progress=lambda xs, n=name: tqdm(xs, desc=n, unit="frame"),
                    describe_clutter=getattr(method, "describe_clutter", None),
                    context=getattr(method, "context", None))
               for name, method in methods.items()]
    content, table = landing_report(results, clicks, targets, training_objects(ds), reference,
                                    clutter_variants([r.model for r in results]), seed)
    atomic_write_text(out / "landing.md", table + "\n")
    atomic_write_text(out / "landing.json", json.dumps(content, indent=1) + "\n")
    plot_landing(content["models"], out / "landing.png")
    save_scored(out / LANDING_FILE, landing_scored(results, clicks, targets))  # `eval pair`
    _record(out)
    print(table)
    print(f"wrote {out / 'landing.md'}, landing.json, landing.png and {LANDING_FILE}")
    return 0


def benchmark(
    dataset: tyro.conf.Positional[Path],
    out: Path = Path("keypoints.json"),
    frames_per_scene: int = 4,
) -> int:
    """Writes keypoints.json from simulated ground truth (held-out sequences + clutter scenes).

    Args:
        dataset: A generated dataset (`cadon-viz generate`).
        out: The keypoints.json to write.
        frames_per_scene: Frames taken per scene, evenly spread.
    """
    from cadon_viz.data import Dataset
    from cadon_viz.data.keypoints import save_keypoints
    from cadon_viz.errors import at_least, writable_file
    from cadon_viz.eval.benchmark import build_benchmark
    from cadon_viz.eval.pairs import evaluation_pairs

    at_least("--frames-per-scene", frames_per_scene, 1)
    writable_file(out)
    content = build_benchmark(Dataset.open(dataset), frames_per_scene)
    save_keypoints(out, content)
    single = len(evaluation_pairs(content, "single_object"))
    multi = len(evaluation_pairs(content, "multi_object"))
    print(f"wrote {out}: {len(content.images)} images, {len(content.keypoints)} keypoints, "
          f"{single} single-object and {multi} multi-object evaluation pairs")
    return 0


def pair(
    reference: str,
    models: tuple[str, ...],
    seed: int = 0,
    out: Path | None = None,
) -> int:
    """Paired differences of methods scored by different evaluations, on the pairs or clicks
    both scored (each run's errors.npz or outcomes.npz).

    A model evaluated alone is paired with a reference evaluated earlier, without describing
    the reference's images again; the figures are those the evaluation reports within one
    run (same bootstrap, held-out clicks only).

    Args:
        reference: ``NAME=FOLDER``: a method and the ``--out`` folder of the `cadon-viz eval
            correspondence` or `eval landing` run that scored it.
        models: ``NAME=FOLDER`` each, paired with the reference.
        seed: Seed of the bootstrap (the evaluations' default, 0, repeats their intervals).
        out: Optional JSON file for the differences.
    """
    import json

    from cadon_viz.data.files import atomic_write_text
    from cadon_viz.errors import writable_file
    from cadon_viz.eval.pair_runs import markdown, open_named, pair_methods

    if out is not None:
        writable_file(out)
    paired = pair_methods(open_named(reference), [open_named(m) for m in models], seed)
    print(markdown(paired))
    if out is not None:
        atomic_write_text(out, json.dumps(paired, indent=1) + "\n")
        print(f"wrote {out}")
    print(json.dumps(paired))
    return 0


def report(
    results: Path = Path("results"),
    out: Path = Path("docs/results/report.md"),
    title: str = "cadon-viz results",
) -> int:
    """Assembles one markdown report (figures, tables, exact commands) from eval outputs.

    Args:
        results: Folder holding the --out folders of `cadon-viz eval ...` (and notes.md).
        out: The report to write; figures are copied beside it.
        title: The report's title.
    """
    from cadon_viz.eval.report import build_report

    try:
        path = build_report(results, out, title)
    except FileNotFoundError as e:
        print(f"ERROR {e}")
        return 1
    print(f"wrote {path}")
    return 0
