"""Training through the Python package: a tiny network on a tiny synthetic dataset made by
the rayonet tool, a few steps, the progress callback, and the checkpoint it leaves."""
import math
import subprocess

import numpy as np
import pytest

import rayonet

# A small network and few rays, so that 2 steps with a validation take a few seconds.
TINY = ["model.image_size=64", "model.widths=[8,8,16,16]", "model.global_dim=16", "model.local_dim=16",
        "model.hidden_dim=16", "model.mixer_blocks=2", "model.decoder_blocks=2", "train.batch_images=2",
        "train.rays_per_image=32", "train.val_every=2", "train.val_rays_per_image=32",
        "train.checkpoint_every=2", "train.steps=2"]


@pytest.fixture(scope="module")
def dataset(rayonet_tool, tmp_path_factory):
    root = tmp_path_factory.mktemp("dataset")
    subprocess.run([rayonet_tool, "synth", str(root / "meshes"), "--per-category", "5", "--categories", "chair,table",
                    "--seed", "3", "--prepare", str(root / "data"), "--views", "2", "--rays", "100",
                    "--eval-points", "200", "--threads", "2"],
                   check=True, stdout=subprocess.DEVNULL)
    return root / "data"


def test_trains_reports_progress_and_leaves_a_model(dataset, tmp_path):
    run = tmp_path / "run"
    trainer = rayonet.Trainer(dataset, run, overrides=TINY)
    assert trainer.step == 0
    reports = []
    best = trainer.train(progress=reports.append)
    assert [p.step for p in reports] == [1, 2]
    assert all(p.steps == 2 and math.isfinite(p.loss) and p.loss > 0 for p in reports)
    assert all(math.isfinite(p.grad_norm) and p.grad_norm > 0 and p.rays_per_s > 0 for p in reports)
    assert reports[-1].validated and 0.0 <= reports[-1].val_iou <= 1.0 and reports[-1].val_loss > 0
    assert best == reports[-1].best_val_iou
    assert trainer.step == 2
    assert (run / "last.safetensors").is_file() and (run / "log.jsonl").is_file()

    r = rayonet.Reconstructor(trainer.best_checkpoint).reconstruct(np.full((40, 30, 3), 0.5), resolution=8, grid_size=16)
    assert r.probabilities.shape[:2] == (8, 8)


def test_an_error_in_the_callback_stops_training(dataset, tmp_path):
    def fail(progress):
        raise KeyError("stop at step %d" % progress.step)

    with pytest.raises(KeyError, match="stop at step 1"):
        rayonet.Trainer(dataset, tmp_path / "run", overrides=TINY).train(progress=fail)


def test_errors_carry_the_cpp_message(dataset, tmp_path):
    with pytest.raises(rayonet.Error, match="nosuch"):
        rayonet.Trainer(tmp_path / "nosuch", tmp_path / "run", overrides=TINY)
    with pytest.raises(rayonet.Error, match="train.nosuchkey"):
        rayonet.Trainer(dataset, tmp_path / "run2", overrides=TINY + ["train.nosuchkey=1"])
    with pytest.raises(rayonet.Error, match="cannot initialise the encoder from '.*nosuch.safetensors'"):
        rayonet.Trainer(dataset, tmp_path / "run3", overrides=TINY, init_encoder=tmp_path / "nosuch.safetensors")
