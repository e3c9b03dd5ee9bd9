"""Offscreen rendering of rollouts (hepi/eval/render.py)."""

import numpy as np

import hepi
from hepi.eval.render import SUCCESS_RGB, main, make_policy, render_rollout


def test_render_rollout_frames_show_object_and_ghost():
    task = hepi.make("rigid-sliding", 2, seed=0, shapes=("plus",))
    frames = render_rollout(task, make_policy(task, "scripted"), num_render=2, width=96, height=64)
    assert len(frames) == task.HORIZON and frames[0].shape == (64, 192, 3) and frames[0].dtype == np.uint8
    first, last = frames[0].astype(int), frames[-1].astype(int)
    orange = (first[..., 0] > 150) & (first[..., 1] < 150) & (first[..., 2] < 100)
    green = (first[..., 1] > first[..., 0] + 40) & (first[..., 1] > first[..., 2] + 40)
    assert orange.sum() > 10 and green.sum() > 10  # object and target ghost are drawn
    assert np.abs(first - last).mean() > 0.5  # and the object moved


def test_render_cli_writes_mp4(tmp_path):
    out = tmp_path / "r.mp4"
    assert main(["--task", "rigid-pushing", "--policy", "random", "--out", str(out), "--num-envs", "1",
                 "--width", "64", "--height", "48"]) == 0
    assert out.stat().st_size > 1000


def test_scripted_policy_covers_deformable_tasks():
    task = hepi.make("rope-closing", 2, seed=0)
    obs = task.reset()
    action = make_policy(task, "scripted")(obs)
    assert action.shape == (2, *task.action_shape) and action.abs().sum() > 0
    assert task.RENDER_CAMERA is not None  # the rope needs a wider camera than the 2D default


def test_render_without_a_scripted_controller_says_which_tasks_have_one(tmp_path, capsys):
    out = tmp_path / "r.mp4"
    assert main(["--task", "rope-shaping", "--policy", "scripted", "--out", str(out), "--num-envs", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no scripted controller for rope-shaping" in err
    assert "cloth-hanging" in err and "rigid-sliding" in err and "--policy random" in err
    assert not out.exists()


def test_a_green_border_marks_an_env_exactly_while_its_success_test_holds():
    def rollout(**kwargs):
        task = hepi.make("rigid-sliding", 2, seed=0, shapes=("plus",))
        return render_rollout(task, make_policy(task, "scripted"), num_render=2, width=96, height=64,
                              **kwargs)

    frames = rollout()
    replay = hepi.make("rigid-sliding", 2, seed=0, shapes=("plus",))  # the same scenes and controller
    policy, obs = make_policy(replay, "scripted"), replay.reset()
    success = [replay.success()]
    for _ in range(replay.HORIZON - 1):
        obs, *_ = replay.step(policy(obs))
        success.append(replay.success())
    success = np.array(success)  # [frames, envs]: the state each frame shows
    assert not success[0].any() and success[-1].any()  # the scripted controller gets there
    corners = np.array([[f[0, 96 * i] for i in range(2)] for f in frames])  # each tile's top-left pixel
    bordered = (corners == SUCCESS_RGB).all(axis=-1)
    np.testing.assert_array_equal(bordered, success)
    plain = rollout(success_border=False)
    assert not any((f[0, 0] == SUCCESS_RGB).all() or (f[0, 96] == SUCCESS_RGB).all() for f in plain)
