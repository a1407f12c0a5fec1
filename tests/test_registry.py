"""The lazy registry behind commands, variants and featurisers, and docs/training.md's
example of registering a variant, which runs as written."""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import get_args

import numpy as np
import pytest
import torch

from cadon_viz.data import Dataset
from cadon_viz.model.network import NetworkConfig
from cadon_viz.registry import LazyRegistry, resolve
from cadon_viz.train.config import TrainConfig
from cadon_viz.train.loop import run_training
from cadon_viz.train.variants import (
    VARIANTS,
    VariantContext,
    make_variant,
    step_random,
    variant_names,
)

DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_strings_resolve_on_use_only():
    table = LazyRegistry("thing", {"join": "os.path:join", "one": 1})
    assert table.names() == ("join", "one") and "join" in table and len(table) == 2
    assert table.peek("join") == "os.path:join"  # nothing imported yet
    import os.path

    assert table.get("join") is os.path.join and table.peek("join") == "os.path:join"
    assert table.get("one") == 1
    with pytest.raises(KeyError):
        table.get("nope")
    with pytest.raises(ValueError, match="not 'module:attribute'"):
        resolve("os.path.join")


def test_a_name_registers_once_unless_replacing():
    table = LazyRegistry("thing", {"a": 1})
    with pytest.raises(ValueError, match="thing 'a' is registered twice"):
        table.add("a", 2)

    @table.register("b")
    def b():
        return "b"

    assert table.get("b") is b and table.names() == ("a", "b")
    table.remove("b")
    assert "b" not in table
    loose = LazyRegistry("thing", {"a": 1}, allow_replace=True)
    loose.add("a", 2)
    assert loose.get("a") == 2


def test_variant_choices_come_from_the_registry():
    from cadon_viz.train.commands import VariantName

    assert get_args(VariantName) == VARIANTS.names()
    assert set(variant_names()) == {"don", "don-hard", "don-soft", "don-gt", "don-soft-gt"}


def test_featurisers_and_commands_are_registries():
    from cadon_viz.cli import COMMANDS
    from cadon_viz.graph.commands import graph
    from cadon_viz.graph.features import FEATURISERS

    assert isinstance(FEATURISERS, LazyRegistry) and "shape-colour" in FEATURISERS
    assert isinstance(COMMANDS, LazyRegistry) and isinstance(COMMANDS.peek("eval"), LazyRegistry)
    assert COMMANDS.get("graph") is graph


def test_docs_example_registers_a_variant_that_trains(tiny_sim, tmp_path):
    text = (DOCS / "training.md").read_text()
    section = text.split("## Adding a variant", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    module = type(sys)("docs_training_example")
    try:
        exec(compile(code, str(DOCS / "training.md"), "exec"), module.__dict__)
        assert "don-matches-only" in variant_names()
        config = TrainConfig(iterations=1, height=48, width=64, checkpoint_every=1000,
                             network=NetworkConfig(backbone="resnet18", imagenet=False))
        result = run_training(tiny_sim, tmp_path / "run", "don-matches-only", config,
                              progress=False)
        assert result.final_step == 1
        sampler = make_variant("don-matches-only", VariantContext(
            Dataset.open(tiny_sim), config, torch.device("cpu")))
        batch = sampler.sample(0, step_random(0, 0, 0, torch.device("cpu")))
        assert [t.name for t in batch.terms] == ["match"] and np.isfinite(
            batch.images.numpy()).all()
    finally:
        VARIANTS.remove("don-matches-only")


PACKAGES = ("data", "model", "graph", "eval", "train", "sim", "recon", "viz", "label")


def test_every_public_name_of_every_package_resolves():
    import importlib

    for package in PACKAGES:
        module = importlib.import_module(f"cadon_viz.{package}")
        assert module.__all__, package
        for name in module.__all__:
            assert getattr(module, name) is not None, f"cadon_viz.{package}.{name}"
        with pytest.raises(AttributeError, match="no attribute"):
            module.not_a_public_name  # noqa: B018


def test_importing_the_packages_imports_neither_torch_nor_viser():
    import subprocess
    import sys

    code = ("import sys\n" + "".join(f"import cadon_viz.{p}\n" for p in PACKAGES)
            + "print('torch' in sys.modules, 'viser' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
