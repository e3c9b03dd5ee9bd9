"""End-to-end trainer checks on a tiny rigid-sliding config (real MuJoCo task, real HEPi):
exact resume after an interruption, NaN handling, eval.json, CLI errors."""

import io
import json
import math
import os
import platform
import signal
import subprocess
import sys
import time

import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from hepi.eval import evaluate
from hepi.graph import stack_graphs
from hepi.rl import train_cli
from hepi.rl.episodes import Actor, run_episodes
from hepi.rl.logger import read_log
from hepi.rl.memory import keep_freed_memory
from hepi.rl.trainer import Trainer, TrainingDiverged

TINY = [
    "preset=cpu",
    "num_envs=3",
    "rollout_steps=100",
    "epochs=1",
    "minibatch_size=150",
    "model.options.ori_dim=4",
    "model.options.hidden=8",
    "critic.hidden=16",
    "eval.every=2",
    "eval.num_envs=2",
    "tensorboard=false",
    "total_frames=600",
]


def _cfg(*overrides):
    with initialize_config_dir(config_dir=str(train_cli.CONFIG_DIR), version_base="1.3"):
        cfg = compose("config", overrides=[*TINY, *overrides])
    cfg = OmegaConf.to_container(cfg, resolve=True)
    cfg.pop("hydra", None)
    return cfg


class _InterruptedTrainer(Trainer):
    """Ctrl-C in the middle of iteration 2, after its collection."""

    def update(self, batch):
        if self.iteration == 1:
            raise KeyboardInterrupt
        return super().update(batch)


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("full")
    trainer = Trainer(_cfg(), run_dir=run_dir, progress=False)
    trainer.train()
    return trainer, run_dir


def test_run_records_the_task_as_trained(full_run):
    """task.json: the resolved options (the code's defaults filled in) and the feature names."""
    full, run_dir = full_run
    record = json.loads((run_dir / "task.json").read_text())
    assert record["options"]["features"] == "paper" and record["options"]["yaw_rule"] == "along"
    assert record["options"]["shapes"] == list(full.task.options["shapes"])
    assert len(record["options"]["shapes"]) == 10
    assert record["act_vec"] == list(full.spec.act_vec) and "goal_heading" not in record["act_vec"]


def test_interrupted_and_resumed_run_matches_uninterrupted(full_run, tmp_path):
    full, full_dir = full_run
    run_dir = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        _InterruptedTrainer(_cfg(), run_dir=run_dir, progress=False).train()
    resumed = Trainer.from_checkpoint(run_dir / "last.pt", run_dir=run_dir, progress=False)
    assert resumed.iteration == 1 and resumed.frames == 300
    resumed.train()
    assert resumed.iteration == full.iteration == 2
    for a, b in zip(full.policy.state_dict().values(), resumed.policy.state_dict().values(), strict=True):
        assert torch.equal(a, b)
    for a, b in zip(full.critic.state_dict().values(), resumed.critic.state_dict().values(), strict=True):
        assert torch.equal(a, b)
    log_full, log_resumed = read_log(full_dir), read_log(run_dir)
    assert [r["frames"] for r in log_resumed] == [300, 600]
    for key in ("train/return_mean", "eval/return_mean", "loss/value_loss"):
        assert [r.get(key) for r in log_full] == [r.get(key) for r in log_resumed]
    # the run learned something: parameters moved from their initialization
    fresh = Trainer(_cfg(), progress=False)
    moved = [
        not torch.equal(a, b)
        for a, b in zip(fresh.policy.state_dict().values(), full.policy.state_dict().values(), strict=True)
    ]
    assert any(moved)


def test_collect_does_not_bootstrap_the_time_limit():
    """GAE treats the horizon's truncation as terminal, as when docs/RESULTS.md was measured: with
    every value 10, an episode's last step returns its reward alone, the step before bootstraps."""
    trainer = Trainer(_cfg(), progress=False)
    with torch.no_grad():
        trainer.critic.outer[-1].weight.zero_()
        trainer.critic.outer[-1].bias.fill_(10.0)
    steps, step = [], trainer.task.step

    def spy(action):
        steps.append(step(action))
        return steps[-1]

    trainer.task.step = spy
    batch, _ = trainer.collect()
    T, B, H = trainer.cfg["rollout_steps"], trainer.task.num_envs, trainer.task.HORIZON
    rewards = torch.stack([s[1] for s in steps]).double()
    terminated, truncated = torch.stack([s[2] for s in steps]), torch.stack([s[3] for s in steps])
    assert not terminated.any() and truncated.sum() == B * (T // H) and truncated[-1].all()
    returns = batch.returns.view(T, B).double()
    torch.testing.assert_close(returns[truncated], rewards[truncated], atol=1e-5, rtol=0)
    gamma, lam = trainer.cfg["gamma"], trainer.cfg["lam"]
    before = rewards[H - 2] + gamma * 10 + gamma * lam * (rewards[H - 1] - 10)
    torch.testing.assert_close(returns[H - 2], before, atol=1e-4, rtol=0)


def test_eval_writes_json_with_fixed_scenes(full_run):
    _, run_dir = full_run
    assert evaluate.main([str(run_dir), "--num-envs", "2"]) == 0
    first = json.loads((run_dir / "eval.json").read_text())
    assert {"return_mean", "return_std", "success_rate", "num_episodes"} <= set(first)
    assert first["num_episodes"] == 2
    evaluate.main([str(run_dir), "--num-envs", "2"])
    assert json.loads((run_dir / "eval.json").read_text())["return_mean"] == first["return_mean"]


def test_nan_loss_stops_and_keeps_last_good_checkpoint(tmp_path):
    trainer = Trainer(_cfg(), run_dir=tmp_path, progress=False)

    good = trainer.learner.losses.objective

    def nan_after_first(mean, var, *args):
        loss, stats = good(mean, var, *args)
        return (loss * float("nan") if trainer.iteration >= 1 else loss), stats

    trainer.learner.losses.objective = nan_after_first
    with pytest.raises(TrainingDiverged, match="non-finite loss at iteration 2"):
        trainer.train()
    assert torch.load(tmp_path / "last.pt", weights_only=True)["counters"]["iteration"] == 1


def test_cli_errors_list_the_choices(capsys, tmp_path):
    assert train_cli.main(["model=nope", f"runs_root={tmp_path}"]) == 2
    assert "unknown model 'nope'; choose one of: empn, " in capsys.readouterr().err
    code = train_cli.main([*TINY, "algo.kind=kld", f"runs_root={tmp_path}"])
    assert code == 2 and "kl, w2, frobenius" in capsys.readouterr().err
    code = train_cli.main([*TINY, "rollout_steps=50", f"runs_root={tmp_path}"])
    assert code == 2 and "multiple of the task's horizon" in capsys.readouterr().err


def test_cli_train_then_resume(tmp_path):
    args = [*TINY, "total_frames=300", "eval.every=0", f"runs_root={tmp_path}"]
    assert train_cli.main(args) == 0
    (run_dir,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    assert (run_dir / "last.pt").is_file() and (run_dir / "best.pt").is_file()
    assert train_cli.main([f"resume={run_dir}", "total_frames=600"]) == 0
    assert [r["frames"] for r in read_log(run_dir)] == [300, 600]
    assert train_cli.main([f"resume={run_dir}", "algo=sgd"]) == 2  # a bad group value on a resume


def test_sharded_updates_match_unsharded_ones(full_run, tmp_path):
    """shards=2 (two worker threads) trains the same network as shards=1, to float32 round-off."""
    full, _ = full_run
    sharded = Trainer(_cfg("shards=2"), run_dir=tmp_path, progress=False)
    sharded.train()
    _assert_same_networks(sharded, full)


def _assert_same_networks(got: Trainer, expected: Trainer) -> None:
    """The same iteration count, policy and critic weights to float32 round-off."""
    assert got.iteration == expected.iteration
    for module in ("policy", "critic"):
        want, have = getattr(expected, module).state_dict(), getattr(got, module).state_dict()
        for a, b in zip(want.values(), have.values(), strict=True):
            torch.testing.assert_close(b, a, rtol=1e-4, atol=1e-5)


def test_updates_over_two_processes_match_one_process(full_run, tmp_path):
    """processes=2 (a worker process computing half of every minibatch on the shared parameters)
    trains the same networks as one process, to float32 round-off; the worker stops with close()."""
    full, _ = full_run
    split = Trainer(_cfg("processes=2"), run_dir=tmp_path, progress=False)
    worker = split.learner.executor.processes.workers[0]
    assert worker.is_alive()
    split.train()
    _assert_same_networks(split, full)
    split.close()
    assert not worker.is_alive()


def test_collection_forward_over_two_processes_matches_one_process():
    """The executor's forward with processes=2 (the worker computing the later shard of the envs: 2
    of 3) gives one process's mean, std and value; after a step of the shared parameters the worker's
    outputs follow it, and a batch of another size gets new shared buffers; evaluate() acts through it."""
    split = Trainer(_cfg("processes=2", "eval.num_envs=3"), run_dir=None, progress=False)
    try:
        obs = split.normalizer(split.learner.obs)
        for graph in (obs, stack_graphs([obs, obs]), obs):
            for p in split.policy.parameters():  # in place: the worker shares them
                p.data.add_(0.01 * torch.randn_like(p))
            want = split.learner.networks.outputs(graph)
            got = split.learner.executor.forward(graph)
            for a, b in zip(want, got, strict=True):
                assert b.shape == a.shape
                torch.testing.assert_close(b, a, rtol=1e-5, atol=1e-6)
        # the trainer's evaluation acts through the same split: one process's episodes
        got = split.evaluate()
        want = run_episodes(split._eval_task, Actor.of_policy(split.policy, split.normalizer))
        assert got.keys() == want.keys() and got["num_episodes"] == 3
        for k in want:
            assert got[k] == pytest.approx(want[k], rel=1e-4, abs=1e-5), k
    finally:
        split.close()


def test_an_update_process_ends_when_its_trainer_is_killed():
    """SIGKILL gives the worker no "stop": it notices its parent is gone and exits by itself."""
    code = (
        "import time\nfrom hepi.rl.train_cli import compose_config\nfrom hepi.rl.trainer import Trainer\n"
        f"t = Trainer(compose_config({[*TINY, 'processes=2']!r}), run_dir=None, progress=False)\n"
        "print(t.learner.executor.processes.workers[0].pid, flush=True)\ntime.sleep(120)\n"
    )
    trainer = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    worker = int(trainer.stdout.readline())
    os.kill(trainer.pid, signal.SIGKILL)
    trainer.wait()
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        try:
            os.kill(worker, 0)
        except ProcessLookupError:
            return
        time.sleep(0.2)
    raise AssertionError(f"update process {worker} still runs 30 s after its trainer was killed")


def test_update_processes_name_what_they_cannot_serve(tiny_train_config):
    with pytest.raises(ValueError, match="choose one way to split"):
        Trainer(tiny_train_config(processes=2, shards=2), progress=False)
    with pytest.raises(ValueError, match="minibatch_size must be >= 3 .* got 2"):  # a shard would be empty
        Trainer(tiny_train_config(processes=3, minibatch_size=2), progress=False)
    with pytest.raises(ValueError, match="minibatch_size must be >= 2 .* got 1"):  # no advantage std
        Trainer(tiny_train_config(minibatch_size=1), progress=False)


def test_keep_freed_memory_reports_whether_glibc_took_the_settings():
    assert keep_freed_memory() is (platform.libc_ver()[0] == "glibc")


def test_a_missing_cuda_device_is_named(tiny_train_config):
    if torch.cuda.is_available():
        pytest.skip("this machine has a CUDA GPU")
    with pytest.raises(ValueError, match="sees no CUDA GPU here; use device=cpu"):
        Trainer(tiny_train_config(device="cuda"), progress=False)
    with pytest.raises(ValueError, match="not a torch device"):
        Trainer(tiny_train_config(device="gpu0"), progress=False)


def test_a_gpu_trained_policy_loads_on_a_machine_without_one(full_run, tmp_path):
    from hepi.rl import checkpoint

    _, run_dir = full_run
    state = checkpoint.load(run_dir / "best.pt")
    state["config"]["device"] = "cuda:0"
    checkpoint.save(tmp_path / "best.pt", state)
    run = checkpoint.load_policy(tmp_path)
    expected = "cuda" if torch.cuda.is_available() else "cpu"
    assert run.device.type == expected and next(run.policy.parameters()).device.type == expected


def test_autocast_trains_in_mixed_precision(tiny_train_config, tmp_path):
    """autocast=true: the networks' forward passes in bfloat16, the losses finite, the run complete."""
    trainer = Trainer(tiny_train_config(autocast=True, total_frames=400), run_dir=tmp_path, progress=False)
    batch, _ = trainer.collect()
    assert batch.means.dtype == torch.float32 and torch.isfinite(batch.means).all()
    with torch.autocast("cpu", dtype=torch.bfloat16):
        assert trainer.policy.mean_std(batch.obs.index(slice(0, 4)))[0].dtype == torch.bfloat16
    stats = trainer.update(batch)
    assert all(math.isfinite(v) for v in stats.values())


def test_reward_scale_scales_what_the_learner_sees_not_what_is_logged():
    """With the critic's values zeroed, GAE returns are linear in the rewards: reward_scale s gives
    s times the returns of the unscaled run; the logged training return stays the task's."""
    batches = []
    for scale in (1.0, 0.001):
        trainer = Trainer(_cfg(f"reward_scale={scale}"), progress=False)
        with torch.no_grad():
            trainer.critic.outer[-1].weight.zero_()
            trainer.critic.outer[-1].bias.zero_()
        batches.append(trainer.collect())
    (plain, plain_stats), (scaled, scaled_stats) = batches
    torch.testing.assert_close(scaled.returns, 0.001 * plain.returns, rtol=1e-4, atol=1e-9)
    assert scaled_stats["train/return_mean"] == pytest.approx(plain_stats["train/return_mean"], rel=1e-6)


class _LrRecordingTrainer(Trainer):
    """Records the learning rates each update stepped with."""

    def update(self, batch):
        stats = super().update(batch)
        self.lrs = [
            *getattr(self, "lrs", []),
            self.learner.opt_actor.param_groups[0]["lr"],
            self.learner.opt_critic.param_groups[0]["lr"],
        ]
        return stats


@pytest.mark.parametrize("anneal", [True, False])
def test_lr_anneal_decays_both_learning_rates_linearly_over_total_frames(anneal, tmp_path):
    """Three iterations of 300 frames in total_frames=900: the updates step with 1, 2/3 and 1/3 of
    each learning rate (the frames done before the update over total_frames), or with it unchanged."""
    cfg = _cfg(
        f"lr_anneal={str(anneal).lower()}",
        "lr_actor=1e-3",
        "lr_critic=2e-3",
        "total_frames=900",
        "eval.every=0",
    )
    trainer = _LrRecordingTrainer(cfg, run_dir=tmp_path, progress=False)
    trainer.train()
    fractions = [1.0, 2.0 / 3.0, 1.0 / 3.0] if anneal else [1.0, 1.0, 1.0]
    assert trainer.lrs == pytest.approx([lr * f for f in fractions for lr in (1e-3, 2e-3)])


def test_progress_reports_every_step_and_the_frames_a_run_stops_at(tmp_path, capsys):
    """Collection ticks per env step, the update per minibatch, evaluation per env step; without a
    terminal one line per iteration, over total_frames rounded up to whole iterations."""
    trainer = Trainer(_cfg("total_frames=1", "eval.every=1"), run_dir=tmp_path, progress=True)
    ticks = []
    trainer.learner.tick = lambda *a: ticks.append(a)
    samples, _ = trainer.collect()
    trainer.update(samples)
    assert [t for t in ticks if t[0] == "collect"] == [("collect", i, 100) for i in range(1, 101)]
    assert [t for t in ticks if t[0] == "update"] == [("update", 1, 2), ("update", 2, 2)]  # 300 / 150
    trainer = Trainer(_cfg("total_frames=1", "eval.every=1"), run_dir=tmp_path / "run", progress=True)
    trainer.train()
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "train 0/300"  # one iteration of 3 envs x 100 steps, not "0/1"
    assert lines[1].startswith("train 300/300 iteration 1 ") and "eval succ" in lines[1]
    assert trainer.learner.tick is None  # the bar is gone with the run


def test_progress_without_a_terminal_reports_a_long_step(monkeypatch):
    from hepi.rl import progress

    out = io.StringIO()
    bar = progress.TrainingProgress(True, total=6400, done=0, stream=out)
    monkeypatch.setattr(progress, "QUIET_S", 0.0)
    bar.step("update", 3, 80)
    bar.update(3200, {"iteration": 1, "time/fps": 123.4, "eval/success_rate": 0.5, "eval/return_mean": -2.0})
    bar.close()
    bar.step("update", 4, 80)  # closed: silent
    assert out.getvalue().splitlines() == [
        "train 0/6.4k", "  ... update 3/80",
        "train 3.2k/6.4k iteration 1 123 frames/s | eval succ 50% ret -2"]


class _BudgetInSecondIteration(Trainer):
    """max_minutes runs out inside the second iteration (a clock-free stand-in for a real budget)."""

    def _finished(self, running_s: float = 0.0) -> bool:
        return self.iteration >= 1 and running_s > 0


def test_a_budget_spent_inside_an_iteration_drops_it(tmp_path, capsys):
    trainer = _BudgetInSecondIteration(_cfg("eval.every=0"), run_dir=tmp_path, progress=False)
    trainer.train()
    assert "ran out in iteration 2: dropped; last.pt holds iteration 1" in capsys.readouterr().out
    assert [r["iteration"] for r in read_log(tmp_path)] == [1]
    saved = torch.load(tmp_path / "last.pt", weights_only=True)
    assert saved["counters"]["iteration"] == trainer.iteration == 1
    for name, value in trainer.policy.state_dict().items():  # memory is last.pt's, not the partial update's
        assert torch.equal(value, saved["policy"][name]), name
