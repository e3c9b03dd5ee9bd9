"""`hepi render --run <run dir>`: a trained policy's rollout to MP4 (tiny real training run)."""

import imageio.v3 as iio
import pytest

from hepi.eval import render
from hepi.rl import train_cli

TINY = ["preset=cpu", "num_envs=2", "rollout_steps=100", "epochs=1", "minibatch_size=100",
        "model=gnn", "model.options.hidden=8", "critic.hidden=8", "eval.every=0", "eval.num_envs=2",
        "tensorboard=false", "total_frames=200"]


def test_render_a_trained_run(tmp_path):
    assert train_cli.main([*TINY, f"runs_root={tmp_path / 'runs'}"]) == 0
    (run_dir,) = list((tmp_path / "runs").iterdir())
    out = tmp_path / "trained.mp4"
    assert render.main(["--run", str(run_dir), "--out", str(out), "--num-envs", "1",
                        "--width", "64", "--height", "48"]) == 0
    frames = iio.imread(out)
    assert frames.shape[0] == 100 and frames.std() > 0


def test_render_run_without_checkpoint_says_what_is_missing(tmp_path):
    with pytest.raises(FileNotFoundError, match="best.pt"):
        render.trained_policy(tmp_path)
