"""Reliability: `hepi train` SIGKILLed at random moments (a fixed seed for the delays) and resumed each
time ends with the same policy, critic, optimizers, counters and log as an uninterrupted run, since
resume is exact across iterations; a log line torn by a kill is dropped on resume."""

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from hepi.rl import checkpoint, train_cli
from hepi.rl.logger import Logger, read_log

ITERATIONS = 16
TINY = ["preset=cpu", "num_envs=2", "rollout_steps=100", "epochs=1", "minibatch_size=100", "model=gnn",
        "model.options.hidden=8", "critic.hidden=8", "eval.every=2", "eval.num_envs=2", "tensorboard=false",
        f"total_frames={200 * ITERATIONS}", "max_minutes=null", "checkpoint_every=1",
        "+task.options.shapes=[plus]"]
KILLS = 3
TIMEOUT_S = 60


@pytest.fixture
def launch(tmp_path):
    """``launch(args)``: `hepi train args` in a subprocess (output appended to train.out); whatever
    is still running at the test's end is killed."""
    procs: list[subprocess.Popen] = []

    def start(args: list[str]) -> subprocess.Popen:
        procs.append(_launch(args, tmp_path / "train.out"))
        return procs[-1]

    yield start
    for proc in procs:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _launch(args: list[str], log: Path) -> subprocess.Popen:
    with log.open("a") as out:
        return subprocess.Popen([sys.executable, "-c", "import sys; from hepi.cli import main; "
                                 "sys.exit(main(sys.argv[1:]))", "train", *args],
                                stdout=out, stderr=subprocess.STDOUT)


def _mtime(path: Path) -> int | None:
    try:
        return path.stat().st_mtime_ns
    except FileNotFoundError:
        return None


def _kill_after_a_new_checkpoint(proc: subprocess.Popen, last: Path, delay_s: float) -> None:
    """Wait until ``proc`` writes ``last`` anew (at least one checkpoint of its own), then SIGKILL it
    ``delay_s`` later, at a moment anywhere in the following iteration."""
    before, start = _mtime(last), time.monotonic()
    while _mtime(last) == before:
        assert proc.poll() is None, f"hepi train exited with {proc.returncode} before its first checkpoint"
        assert time.monotonic() - start < TIMEOUT_S, "no checkpoint in time"
        time.sleep(0.02)
    time.sleep(delay_s)
    proc.send_signal(signal.SIGKILL)
    assert proc.wait(TIMEOUT_S) == -signal.SIGKILL, "the run finished before it was killed"


def _same(a, b) -> bool:
    """Equal nested checkpoint contents (tensors bit for bit)."""
    if isinstance(a, torch.Tensor):
        return isinstance(b, torch.Tensor) and a.dtype == b.dtype and torch.equal(a, b)
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def _untimed(records: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if not k.startswith("time/")} for r in records]


def test_sigkilled_and_resumed_runs_end_as_an_uninterrupted_run(tmp_path, launch):
    reference = tmp_path / "reference"
    assert train_cli.main([*TINY, f"hydra.run.dir={reference}"]) == 0
    run_dir, out = tmp_path / "killed", tmp_path / "train.out"
    rng = random.Random(0)
    args = [*TINY, f"hydra.run.dir={run_dir}"]
    for _ in range(KILLS):
        _kill_after_a_new_checkpoint(launch(args), run_dir / "last.pt", rng.uniform(0.0, 0.5))
        args = [f"resume={run_dir}"]
    killed_at = checkpoint.load(run_dir / "last.pt")["counters"]["iteration"]
    assert KILLS <= killed_at < ITERATIONS
    proc = launch(args)
    assert proc.wait(TIMEOUT_S) == 0, out.read_text()
    assert out.read_text().count("resuming ") == KILLS
    for name in ("last.pt", "best.pt"):
        a, b = checkpoint.load(reference / name), checkpoint.load(run_dir / name)
        assert a["counters"]["iteration"] == b["counters"]["iteration"]
        for key in ("policy", "critic", "normalizer", "opt_actor", "opt_critic", "task"):
            assert _same(a[key], b[key]), (name, key)
        # the RNGs training draws from (Python's and numpy's global ones are the test process's here)
        assert _same(a["rng"]["sampler"], b["rng"]["sampler"]), name
        assert _same(a["rng"]["global"]["torch"], b["rng"]["global"]["torch"]), name
        timeless = ("elapsed", "wall")
        assert _same({k: v for k, v in a["counters"].items() if k not in timeless},
                     {k: v for k, v in b["counters"].items() if k not in timeless}), name
    assert [r["frames"] for r in read_log(run_dir)] == [200 * (i + 1) for i in range(ITERATIONS)]
    assert _untimed(read_log(run_dir)) == _untimed(read_log(reference))


def test_a_torn_last_log_line_is_dropped_on_resume(tmp_path):
    logger = Logger(tmp_path, tensorboard=False)
    logger.log(200, {"a": 1.0})
    logger.log(400, {"a": 2.0})
    with (tmp_path / "log.jsonl").open("a") as f:
        f.write('{"frames": 600, "a"')  # a kill in the middle of a write
    complete = [{"frames": 200, "a": 1.0}, {"frames": 400, "a": 2.0}]
    assert read_log(tmp_path) == complete  # hepi report reads a killed run
    logger.truncate(400)
    assert read_log(tmp_path) == complete and (tmp_path / "log.jsonl").read_text().endswith("}\n")
    assert os.listdir(tmp_path) == ["log.jsonl"]
    lines = (tmp_path / "log.jsonl").read_text().splitlines()
    (tmp_path / "log.jsonl").write_text(f"{lines[0]}\nnot json\n{lines[1]}\n")
    with pytest.raises(ValueError, match=r"log\.jsonl:2: not a JSON record"):
        read_log(tmp_path)


def test_sigterm_saves_the_last_iteration_and_exits_143(tmp_path, launch):
    """SIGTERM (kill, a scheduler's stop) takes Ctrl-C's path: last.pt holds the last completed
    iteration (the log's last record), the resume command is printed, the run resumes to its end."""
    run_dir, out = tmp_path / "terminated", tmp_path / "train.out"
    proc = launch([*TINY, f"hydra.run.dir={run_dir}"])
    last, start = run_dir / "last.pt", time.monotonic()
    while _mtime(last) is None:
        assert proc.poll() is None, out.read_text()
        assert time.monotonic() - start < TIMEOUT_S, "no checkpoint in time"
        time.sleep(0.02)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(TIMEOUT_S) == 143, out.read_text()
    text = out.read_text()
    assert "terminated (SIGTERM): saved" in text and f"hepi train resume={run_dir}" in text, text
    iteration = checkpoint.load(last)["counters"]["iteration"]
    assert 1 <= iteration < ITERATIONS
    frames = [r["frames"] for r in read_log(run_dir)]  # a record past last.pt is rewritten on resume
    assert frames[:iteration] == [200 * (i + 1) for i in range(iteration)]
    assert launch([f"resume={run_dir}"]).wait(TIMEOUT_S) == 0, out.read_text()
    assert [r["frames"] for r in read_log(run_dir)] == [200 * (i + 1) for i in range(ITERATIONS)]
