"""Training end to end on generated data: the loss falls and best matches improve;
a killed run resumes; variants plug in through the registry."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from cadon_viz.data import Dataset
from cadon_viz.model.correspondences import SamplingConfig, sample_correspondences
from cadon_viz.model.infer import DescriptorModel
from cadon_viz.model.network import DenseObjectNet, NetworkConfig
from cadon_viz.testing.textured import write_textured_scene
from cadon_viz.train.config import TrainConfig
from cadon_viz.train.frames import FrameStore
from cadon_viz.train.loop import run_training
from cadon_viz.train.variants import make_variant, register_variant, variant_names

W, H = 80, 64
REPO = Path(__file__).resolve().parents[1]
FAST = TrainConfig(
    iterations=150, lr=1e-3, batch_size=2, augment=False, checkpoint_every=1000,
    log_every=10, network=NetworkConfig(backbone="resnet18", imagenet=False),
)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("train_data")
    write_textured_scene(root / "sphere", n_frames=12, width=W, height=H, hfov_deg=36.0)
    return root


def best_match_errors(model: DescriptorModel, root: Path) -> torch.Tensor:
    """Pixel errors of best matches (within B's mask) for true matches of fixed pairs."""
    store = FrameStore(list(Dataset.open(root).scenes), None, None)
    errors = []
    for i, j in [(0, 2), (3, 5), (6, 8), (9, 11), (1, 4), (7, 10)]:
        a, b = store.get(0, i), store.get(0, j)
        corr = sample_correspondences(
            a.depth, a.mask, a.K, a.T_world_camera, b.depth, b.mask, b.K, b.T_world_camera,
            SamplingConfig(num_matches=200), torch.Generator().manual_seed(i),
        )
        desc = model.describe(torch.cat([a.rgb, b.rgb]).float() / 255.0)
        uv_a = corr.matches.uv_a.long()
        queries = desc[0][:, uv_a[:, 1], uv_a[:, 0]].T
        dist = torch.cdist(queries, desc[1].flatten(1).T)
        dist[:, ~b.mask.flatten()] = float("inf")
        best = dist.argmin(1)
        found = torch.stack([best % W, best // W], -1).float()
        errors.append((found - corr.matches.uv_b).norm(dim=-1))
    return torch.cat(errors)


@pytest.mark.slow
def test_short_training_lowers_loss_and_improves_best_matches(dataset, tmp_path):
    torch.manual_seed(FAST.seed)  # the same initialisation the run starts from
    untrained = DescriptorModel.wrap(DenseObjectNet(FAST.network), "cpu")
    before = best_match_errors(untrained, dataset)
    started = time.time()
    result = run_training(dataset, tmp_path / "run", "don", FAST, progress=False)
    assert result.final_loss < 0.5 * result.first_loss
    after = best_match_errors(DescriptorModel.load(tmp_path / "run", "cpu"), dataset)
    print(f"median best-match error {before.median():.2f} px -> {after.median():.2f} px; "
          f"within 4 px {(before < 4).float().mean():.2f} -> {(after < 4).float().mean():.2f}")
    assert after.median() < 0.6 * before.median()
    assert (after < 4).float().mean() > (before < 4).float().mean() + 0.15
    meta = json.loads((tmp_path / "run" / "model.json").read_text())
    assert meta["step"] == 150 and meta["variant"] == "don"
    assert 0 < meta["metrics"]["train_seconds"] < time.time() - started


def _cli(dataset: Path, out: Path, iterations: int, *extra: str) -> list[str]:
    return [
        sys.executable, "-m", "cadon_viz.cli", "train", str(dataset), "--out", str(out),
        "--iterations", str(iterations), "--network.backbone", "resnet18",
        "--network.no-imagenet", "--checkpoint-every", "3", "--height", "48", "--width", "64",
        "--no-progress", *extra,
    ]


@pytest.mark.slow
def test_killed_run_resumes_from_its_last_checkpoint(dataset, tmp_path):
    out = tmp_path / "run"
    env = dict(os.environ, PYTHONPATH=str(REPO), OMP_NUM_THREADS="1")
    proc = subprocess.Popen(_cli(dataset, out, 400), cwd=REPO, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    first = out / "checkpoints" / "step_000003.json"
    deadline = time.time() + 120
    while not first.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert first.exists(), proc.stdout.read().decode()[-2000:]
    assert not (out / "model.json").exists()  # it really died mid-run
    steps = sorted(int(p.stem[5:]) for p in (out / "checkpoints").glob("step_*.json"))
    last = out / "checkpoints" / f"step_{steps[-1]:06d}.json"
    record = json.loads(last.read_text())
    assert record["metrics"]["train_seconds"] > 0
    record["metrics"]["train_seconds"] = 1000.0  # the resumed run adds its own seconds to it
    last.write_text(json.dumps(record))
    done = subprocess.run(_cli(dataset, out, steps[-1] + 4, "--rerun", str(out / "log.rrd")),
                          cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    assert f"resumed from {out / 'checkpoints'}" in done.stderr
    assert f"trained steps {steps[-1]}..{steps[-1] + 4}" in done.stdout
    meta = json.loads((out / "model.json").read_text())
    assert meta["step"] == steps[-1] + 4
    assert 1000.0 < meta["metrics"]["train_seconds"] < 1000.0 + 300
    assert (out / "log.rrd").stat().st_size > 0
    again = subprocess.run(_cli(dataset, out, steps[-1] + 4), cwd=REPO, env=env,
                           capture_output=True, text=True, timeout=300)
    assert "already trained" in again.stdout


def test_variants_plug_in_through_the_registry(dataset, tmp_path):
    assert "don" in variant_names()
    calls = []

    @register_variant("test-only-matches")
    def _make(context):
        don = make_variant("don", context)

        class OnlyMatches:
            def sample(self, step, random):
                batch = don.sample(step, random)
                calls.append(step)
                return type(batch)(batch.images, batch.masks, batch.terms[:1], batch.info)

        return OnlyMatches()

    config = TrainConfig(iterations=2, height=32, width=40, checkpoint_every=1000,
                         network=NetworkConfig(backbone="resnet18", imagenet=False))
    result = run_training(dataset, tmp_path / "run", "test-only-matches", config,
                          progress=False)
    assert calls == [0, 1] and result.final_step == 2
    with pytest.raises(ValueError, match="unknown training variant"):
        run_training(dataset, tmp_path / "run2", "nope", config, progress=False)
    with pytest.raises(ValueError, match="registered twice"):
        register_variant("don")(_make)


def test_resume_refuses_changed_loss_settings(dataset, tmp_path):
    import dataclasses

    from cadon_viz.model.checkpoint import CheckpointError
    from cadon_viz.train.config import resume_conflicts

    config = dataclasses.replace(FAST, iterations=2, checkpoint_every=1)
    run_training(dataset, tmp_path / "run", "don", config, progress=False)
    changed = dataclasses.replace(config, iterations=4, margin=0.7)
    with pytest.raises(CheckpointError, match=r"margin: 0\.5 -> 0\.7"):
        run_training(dataset, tmp_path / "run", "don", changed, progress=False)
    soft = dataclasses.replace(config.class_aware, soft_warmup=100, soft_normalise="all")
    saved = config.to_dict()
    assert resume_conflicts(saved, dataclasses.replace(config, class_aware=soft).to_dict()) == [
        "class_aware.soft_warmup: 0 -> 100", "class_aware.soft_normalise: 'hard' -> 'all'"]
    longer = dataclasses.replace(config, iterations=9, keep_checkpoints=1).to_dict()
    assert resume_conflicts(saved, longer) == []
    del saved["class_aware"]  # an older run without the record is not compared
    assert resume_conflicts(saved, dataclasses.replace(config, class_aware=soft).to_dict()) == []
