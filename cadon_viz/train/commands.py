"""``cadon-viz train``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import tyro

from cadon_viz.train.config import DEFAULT_CONFIG, TrainConfig
from cadon_viz.train.variants import VARIANTS

VariantName = Literal[VARIANTS.names()]  # type: ignore[valid-type]
"""The choices of ``--variant``: the names registered in :data:`VARIANTS` on import."""


def train(
    dataset: tyro.conf.Positional[Path],
    out: Path,
    variant: VariantName = "don",
    config: Annotated[TrainConfig, tyro.conf.arg(name="")] = DEFAULT_CONFIG,
    rerun: Path | None = None,
    rerun_live: bool = False,
    no_progress: bool = False,
) -> int:
    """Trains a dense descriptor network (resumes if OUT already holds checkpoints).

    Multi-GPU: launch the same command with ``torchrun --nproc-per-node N -m cadon_viz.cli``.

    Args:
        dataset: Dataset folder in the Dense Object Nets layout.
        out: Run folder for checkpoints and the final model.safetensors / model.json.
        variant: don (Dense Object Nets), don-hard / don-soft (class-aware, self-supervised
            through the similarity graph), don-gt / don-soft-gt (ground-truth classes).
        config: Training configuration (paper defaults).
        rerun: Log losses, descriptor images and matches to this .rrd file.
        rerun_live: Log to a live Rerun viewer (spawned if none is running).
        no_progress: Hide the progress bar.
    """
    import logging

    from cadon_viz.errors import writable_dir, writable_file
    from cadon_viz.train.loop import check_device, run_training

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    check_device(config.device)  # before the run folder is made
    writable_dir(out)  # every problem below is a UserError: one ERROR line (cadon_viz.cli)
    if rerun is not None:
        writable_file(rerun, "--rerun")
    try:
        result = run_training(
            dataset, out, variant, config, rerun=rerun, rerun_live=rerun_live,
            progress=not no_progress,
        )
    except ValueError as e:  # settings the variants reject (graph, class count)
        print(f"ERROR {e}")
        return 1
    if result.start_step >= result.final_step and result.start_step > 0:
        print(f"already trained to step {result.final_step}: {result.model_path}")
    else:
        print(
            f"trained steps {result.start_step}..{result.final_step}, loss "
            f"{result.first_loss:.4f} -> {result.final_loss:.4f}: {result.model_path}"
        )
    return 0
