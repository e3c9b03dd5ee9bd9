"""A tiny real training run, then its policy loaded from a checkpoint alone, `hepi render --run` and
`hepi eval` with evaluation-only task options (generalization) and input noise (robustness), each
evaluation in its own eval-<what differs>.json; an experiment's evaluations after training."""

import json
import shutil

import imageio.v3 as iio
import pytest
import torch

import hepi
from hepi.eval import evaluate, experiment, render
from hepi.rl import train_cli
from hepi.rl.checkpoint import load_policy
from hepi.rl.trainer import Trainer
from hepi.tasks.base import BatchedTask
from hepi.tasks.shapes import SHAPES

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


def test_load_policy_builds_no_env_and_acts_as_the_trainer(run_dir, monkeypatch):
    def no_env(*args, **kwargs):
        raise AssertionError("load_policy built an env or a trainer")

    monkeypatch.setattr(BatchedTask, "__init__", no_env)
    monkeypatch.setattr(Trainer, "__init__", no_env)
    run = load_policy(run_dir)
    monkeypatch.undo()
    assert not run.policy.training and run.path == run_dir / "best.pt"
    assert (run.task_id, run.task_options) == ("rigid-sliding", {"shapes": ["plus"]})
    assert (run.frames, run.iteration) == (200, 1) and run.config["model"]["name"] == "gnn"
    obs = hepi.make(run.task_id, 3, seed=5, **run.task_options).reset()
    trainer = Trainer.from_checkpoint(run.path, progress=False)
    with torch.no_grad():
        expected, _ = trainer.policy.eval().mean_std(trainer.normalizer(obs))
    assert torch.equal(run.act(obs), expected)


def test_load_policy_falls_back_to_last_and_names_what_is_missing(run_dir, tmp_path):
    copy = shutil.copytree(run_dir, tmp_path / "run")
    (copy / "best.pt").unlink()
    assert load_policy(copy).path == copy / "last.pt"
    assert load_policy(run_dir, "last").path == run_dir / "last.pt"
    (copy / "last.pt").unlink()
    with pytest.raises(FileNotFoundError, match="holds no best.pt or last.pt"):
        load_policy(copy)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_policy(tmp_path / "nope", "last")
    with pytest.raises(ValueError, match="'best', 'last'"):
        load_policy(run_dir, "first")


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


def test_each_evaluation_has_its_own_file(run_dir, tmp_path):
    copy = shutil.copytree(run_dir, tmp_path / "run")
    runs = [[], ["--option", "shapes=[star,heart]"], ["--noise", "pos=0.01"],
            ["--option", "shapes=[plus]"],  # the trained shapes: the run's own evaluation
            ["--checkpoint", "last", "--num-envs", "3", "--noise", "pos=0.01", "vel=0.05"]]
    for extra in runs:
        assert evaluate.main([str(copy), *extra]) == 0
    files = sorted(p.name for p in copy.glob("eval*.json"))
    assert files == ["eval-noise-pos=0.01-noise-vel=0.05-checkpoint=last-num_envs=3.json",
                     "eval-noise-pos=0.01.json", "eval-shapes=star,heart.json", "eval.json"]
    star = json.loads((copy / "eval-shapes=star,heart.json").read_text())
    assert star["changes"] == {"shapes": ["star", "heart"]} and star["name"] == "eval-shapes=star,heart.json"
    own = json.loads((copy / "eval.json").read_text())
    assert own["changes"] == {}
    assert own["checkpoint"] == "run/best.pt"  # outside the working directory: no absolute path
    assert evaluate.eval_name({"noise-pos": 0.01}) == "eval-noise-pos=0.01.json"
    assert evaluate.eval_name({"shapes": ["a-shape"], "x": "a/b c"}) == "eval-shapes=a-shape-x=a_b_c.json"


def test_experiment_evaluations_expand_and_skip_what_is_written(run_dir, tmp_path):
    copy = shutil.copytree(run_dir, tmp_path / "run")
    evals = [{"shapes": ["unseen"]},
             {"resolution": ["low", "high"], "noise_pos": [0.0, 0.02], "noise_vel": [0.0]}]
    expanded = experiment.expand(evals, "rigid-sliding", {"shapes": ("plus",)})
    assert expanded[0] == ({"shapes": [s for s in SHAPES if s != "plus"]}, {})
    assert expanded[1:] == [({"resolution": r}, {"pos": p, "vel": 0.0}) for r in ("low", "high")
                            for p in (0.0, 0.02)]
    small = [{"resolution": ["low", "high"], "noise_pos": [0.0, 0.02]}]
    written = experiment.run_evals(copy, small)
    assert sorted(p.name for p in written) == ["eval-noise-pos=0.02.json",
                                               "eval-resolution=high-noise-pos=0.02.json",
                                               "eval-resolution=high.json", "eval.json"]
    assert experiment.run_evals(copy, small) == []  # a re-run evaluates nothing twice
