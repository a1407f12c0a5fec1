"""``cadon-viz eval pair``: its command function, apart from :mod:`cadon_viz.eval.commands`
so that pairing saved evaluations loads neither torch nor a network."""

from __future__ import annotations

from pathlib import Path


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
