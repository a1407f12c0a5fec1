"""Paired differences between methods scored by different evaluations (``cadon-viz eval pair``).

Each method is named ``NAME=FOLDER``: a method of an ``eval correspondence`` or ``eval
landing`` run and that run's ``--out`` folder (its errors.npz or outcomes.npz,
:mod:`cadon_viz.eval.outcomes`). The differences are those the evaluations take within one
run, on the pairs or clicks both scored: correspondence as
:func:`cadon_viz.eval.intervals.paired_differences` (query keypoints resampled whole), clicks
as :func:`cadon_viz.eval.landing_rates.paired_rate_difference` over the held-out clicks.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cadon_viz.errors import UserError
from cadon_viz.eval.intervals import paired_differences
from cadon_viz.eval.landing_rates import LandingResult, paired_rate_difference
from cadon_viz.eval.metrics import summarise
from cadon_viz.eval.outcomes import ERRORS_FILE, LANDING_FILE, Scored, load_scored


@dataclass(frozen=True)
class Named:
    """One method of one evaluation: its name and the parts of the run's files it is in."""

    name: str
    folder: Path
    files: tuple[Scored, ...]


def parse_named(spec: str) -> tuple[str, Path]:
    """``"NAME=FOLDER"`` -> ``(NAME, FOLDER)`` (names may hold ``:`` and ``@``, not ``=``).

    Raises:
        UserError: naming the spec when it has no ``=`` or an empty side.
    """
    name, sep, folder = spec.partition("=")
    if not sep or not name or not folder:
        raise UserError(f"{spec!r}: expected NAME=FOLDER (a method name and the --out folder "
                        "of the evaluation that scored it)")
    return name, Path(folder)


def open_named(spec: str) -> Named:
    """The method of ``spec`` with the results files of its folder that score it.

    Raises:
        UserError: when the folder holds neither file, or neither scores the method (the
            message lists the methods it does score).
    """
    name, folder = parse_named(spec)
    paths = [folder / f for f in (ERRORS_FILE, LANDING_FILE) if (folder / f).is_file()]
    if not paths:
        raise UserError(f"{folder}: holds neither {ERRORS_FILE} nor {LANDING_FILE} (the --out "
                        "folder of `cadon-viz eval correspondence` or `eval landing`)")
    files = tuple(load_scored(p) for p in paths)
    scoring = tuple(f for f in files if any(name in m for m in f.arrays.values()))
    if not scoring:
        known = sorted({n for f in files for m in f.arrays.values() for n in m})
        raise UserError(f"{folder}: scores no method {name!r}; it scores {', '.join(known)}")
    return Named(name, folder, scoring)


def _parts(named: Named) -> dict[str, tuple[Scored, np.ndarray]]:
    return {part: (f, methods[named.name]) for f in named.files
            for part, methods in f.arrays.items() if named.name in methods}


def pair_part(part: str, reference: tuple[Scored, np.ndarray], model: tuple[Scored, np.ndarray],
              seed: int = 0) -> dict[str, dict[str, float]]:
    """``model - reference`` on one part, as the evaluation reports it within one run, with
    each method's own figure beside the difference (``reference``, ``model``).

    Correspondence parts give ``{statistic: {difference, low, high, reference, model}}``;
    landing parts give ``{"category": {...}}`` (the rate of matches on the clicked category).
    """
    (ref_file, ref), (_, values) = reference, model
    if ref_file.what == "correspondence":
        clusters = ref_file.extra.get(part, {}).get("clusters")
        paired = paired_differences(ref, values, seed=seed, clusters=clusters)
        own = summarise(ref), summarise(values)
        return {name: {**d, "reference": own[0][name], "model": own[1][name]}
                for name, d in paired.items()}
    held = ~ref_file.extra[part]["training"]
    ref_result = LandingResult("reference", ref).subset(held)
    model_result = LandingResult("model", values).subset(held)
    return {"category": {**paired_rate_difference(model_result.hits, ref_result.hits,
                                                  ref_result.totals, seed=seed),
                         "reference": ref_result.rate, "model": model_result.rate}}


def pair_methods(reference: Named, models: Sequence[Named], seed: int = 0
                 ) -> dict[str, dict[str, dict[str, dict[str, float]]]]:
    """``{"M - R": {part: differences}}`` over the parts both scored.

    Raises:
        UserError: when a model shares no part with the reference, or a shared part was
            scored on other pairs or clicks (the two files' keys differ).
    """
    ref_parts = _parts(reference)
    out = {}
    for model in models:
        parts = _parts(model)
        common = [p for p in ref_parts if p in parts]
        if not common:
            raise UserError(f"{model.folder}: {model.name!r} and {reference.name!r} "
                            f"({reference.folder}) were scored on no common part "
                            f"({', '.join(parts)} against {', '.join(ref_parts)})")
        for part in common:
            if ref_parts[part][0].keys[part] != parts[part][0].keys[part]:
                raise UserError(f"{model.folder}: {part} was scored on other pairs or clicks "
                                f"than in {reference.folder} (another benchmark, dataset, "
                                "--max-pairs, --seed or click sample); they cannot be paired")
        out[f"{model.name} - {reference.name}"] = {
            part: pair_part(part, ref_parts[part], parts[part], seed) for part in common}
    return out


def markdown(paired: Mapping[str, Mapping[str, Mapping[str, Mapping[str, float]]]],
             figures: Sequence[str] = ("under_0.05", "category")) -> str:
    """One row per pairing and part: each figure of the reference and the model, and their
    difference with its 95% interval."""
    lines = ["| pairing | part | figure | reference -> model | difference [95%] |",
             "|---|---|---|---|---|"]
    for label, parts in paired.items():
        for part, stats in parts.items():
            for figure in figures:
                if figure in stats:
                    d = stats[figure]
                    lines.append(f"| {label} | {part} | {figure} | {d['reference']:.3f} -> "
                                 f"{d['model']:.3f} | {d['difference']:+.3f} "
                                 f"[{d['low']:+.3f}, {d['high']:+.3f}] |")
    return "\n".join(lines)
