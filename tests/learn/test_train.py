"""Smoke training of every stage on a tiny synthetic store: each must lower its validation loss."""

import json

import pytest
import torch

from grasptune_sdk.errors import CheckpointError, InvalidInputError
from grasptune_sdk.learn.checkpoint import load_checkpoint
from grasptune_sdk.learn.dataset import load_dataset
from grasptune_sdk.learn.train import train_stage
from grasptune_sdk.learn.trainutil import Budget, cosine_lr

from .conftest import TINY

BUDGET = Budget(stage1_epochs=8, stage2_epochs=8, distill_epochs=8, ppo_steps=0, batch_size=16)


@pytest.fixture(scope="module")
def pipeline(tiny_store, tmp_path_factory):
    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("run")
    data = load_dataset(tiny_store)
    results = {s: train_stage(s, data, out, budget=BUDGET, encoder_config=TINY, show_progress=False)
               for s in (1, 2, 3)}
    return out, data, results


# Stage II's epsilon loss falls slowly at diffusion_policy's lr 1e-4 (and is read from the lagging EMA);
# the Stage III warm start on a barely trained teacher distils near-noise labels, so only its training
# loss must fall here (test_bc_warm_start_lowers_validation_loss covers a learnable teacher)
@pytest.mark.parametrize("stage,factor", [(1, 0.8), (2, 0.95), (3, None)])
def test_stage_lowers_its_loss(pipeline, stage, factor):
    out, _, results = pipeline
    h = results[stage].history
    assert len(h["train"]) == len(h["val"]) == 8
    if factor is not None:
        assert h["val"][-1] < factor * h["val_initial"][0], h
    assert h["train"][-1] < h["train"][0]
    assert results[stage].curves_png.stat().st_size > 1000
    assert json.loads((out / f"stage{stage}_history.json").read_text())["history"]["val"] == h["val"]


def test_checkpoints_chain(pipeline):
    out, _, results = pipeline
    assert load_checkpoint(results[1].checkpoint).kind == "stage1"
    assert load_checkpoint(results[2].checkpoint).kind == "diffusion"
    warm = load_checkpoint(results[3].checkpoint)
    assert warm.kind == "actor" and warm.meta["ablation"]["name"] == "full"
    stage1_enc = load_checkpoint(results[1].checkpoint).modules["encoder"].state_dict()
    for k, v in warm.modules["encoder"].state_dict().items():  # Stage II/III keep the encoder frozen
        torch.testing.assert_close(v, stage1_enc[k])


def test_ablation_mismatch_and_variants(pipeline, tmp_path):
    out, data, _ = pipeline
    with pytest.raises(CheckpointError, match="ablation"):
        train_stage(2, data, tmp_path, ablation="no-semantic", budget=BUDGET, show_progress=False,
                    previous=out / "stage1.pt")
    fresh = train_stage(3, data, tmp_path, ablation="no-pretraining", show_progress=False, previous=out / "stage1.pt")
    assert fresh.history == {}
    none = train_stage(3, data, out, ablation="no-adaptation", show_progress=False)
    assert load_checkpoint(none.checkpoint).kind == "diffusion"
    with pytest.raises(InvalidInputError, match="preset"):
        train_stage(1, data, tmp_path, preset="huge")
    with pytest.raises(InvalidInputError, match="ablation"):
        train_stage(1, data, tmp_path, ablation="no-such")


def test_bc_warm_start_lowers_validation_loss(pipeline, tmp_path):
    out, data, _ = pipeline
    bc = train_stage(3, data, tmp_path, ablation="bc-ppo", budget=BUDGET, show_progress=False,
                     previous=out / "stage1.pt")
    assert bc.history["val"][-1] < 0.8 * bc.history["val_initial"][0], bc.history
    assert load_checkpoint(bc.checkpoint).meta["ablation"]["warm_start"] == "bc"


def test_no_semantic_stage1_trains(tiny_store, tmp_path):
    r = train_stage(1, tiny_store, tmp_path, ablation="no-semantic", budget=Budget(2, 1, 1, 0), encoder_config=TINY,
                    bf16=True, show_progress=False)  # also exercises the bf16 autocast path
    enc = load_checkpoint(r.checkpoint).modules["encoder"]
    assert not enc.config.use_queries and all(v == 0 for v in r.history["val_sem"])


def test_cosine_lr_shape():
    assert cosine_lr(0, 100, 10) == pytest.approx(0.1)
    assert cosine_lr(10, 100, 10) == pytest.approx(1.0)
    assert cosine_lr(55, 100, 10) == pytest.approx(0.5)
    assert cosine_lr(100, 100, 10) == pytest.approx(0.0)
