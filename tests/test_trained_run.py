"""A tiny real training run, then `hepi render --run` and `hepi eval` with evaluation-only
task options (generalization) and input noise (robustness)."""

import json

import imageio.v3 as iio
import pytest

from hepi.eval import evaluate, render
from hepi.rl import train_cli

TINY = ["preset=cpu", "num_envs=2", "rollout_steps=100", "epochs=1", "minibatch_size=100",
        "model=gnn", "model.options.hidden=8", "critic.hidden=8", "eval.every=0", "eval.num_envs=2",
        "tensorboard=false", "total_frames=200", "+task.options.shapes=[plus]"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    assert train_cli.main([*TINY, f"runs_root={root}"]) == 0
    (path,) = list(root.iterdir())
    return path


def test_render_a_trained_run(run_dir, tmp_path):
    out = tmp_path / "trained.mp4"
    assert render.main(["--run", str(run_dir), "--out", str(out), "--num-envs", "1",
                        "--width", "64", "--height", "48"]) == 0
    frames = iio.imread(out)
    assert frames.shape[0] == 100 and frames.std() > 0


def test_render_run_without_checkpoint_says_what_is_missing(tmp_path):
    with pytest.raises(FileNotFoundError, match="best.pt"):
        render.trained_policy(tmp_path)


def _eval(run_dir, tmp_path, *extra):
    out = tmp_path / "eval.json"
    assert evaluate.main([str(run_dir), "--num-envs", "3", "--out", str(out), *extra]) == 0
    return json.loads(out.read_text())


def test_eval_on_unseen_shapes_and_with_noise(run_dir, tmp_path):
    base = _eval(run_dir, tmp_path)
    assert base["task_options"]["shapes"] == ["plus"] and base["num_episodes"] == 3
    assert base["task_options"]["features"] == "paper"  # every result says which features it used
    unseen = _eval(run_dir, tmp_path, "--option", "shapes=[star]")
    assert unseen["task_options"]["shapes"] == ["star"] and unseen["return_mean"] != base["return_mean"]
    noisy = _eval(run_dir, tmp_path, "--noise", "pos=0.05", "vel=0.1")
    assert noisy["noise"] == {"pos": 0.05, "vel": 0.1} and noisy["return_mean"] != base["return_mean"]
    assert _eval(run_dir, tmp_path)["return_mean"] == base["return_mean"]  # fixed scenes


def test_eval_rejects_bad_options(run_dir, capsys):
    with pytest.raises(SystemExit):
        evaluate.main([str(run_dir), "--option", "bogus=1"])
    assert "valid options" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        evaluate.main([str(run_dir), "--option", "shapes"])
    assert "KEY=VALUE" in capsys.readouterr().err
