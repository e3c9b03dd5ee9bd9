"""The final selection of best.pt (hepi.rl.selection): the k best evaluations' checkpoints kept on
disk, rescored with the final policy on other scenes, the best of them as best.pt - checked against
``hepi eval`` of best.pt on the same scenes, a second path to the same number."""

import json

import torch

from hepi.eval.evaluate import evaluate
from hepi.rl import checkpoint
from hepi.rl.checkpoint import load_policy
from hepi.rl.selection import Finalists, score
from hepi.rl.trainer import Trainer


def _state(iteration: int) -> dict:
    """A stand-in with the checkpoint's keys (its loader checks them), told apart by ``policy``."""
    return {**dict.fromkeys(checkpoint.KEYS, {}), "policy": {"w": torch.ones(1) * iteration},
            "counters": {"iteration": iteration, "frames": 100 * iteration}}


def test_finalists_keep_the_k_best_evaluations_on_disk(tmp_path):
    finalists = Finalists(2)
    for iteration, success, ret in [(1, 0.2, -5.0), (2, 0.5, -4.0), (3, 0.5, -3.0), (4, 0.1, -1.0)]:
        finalists.offer(tmp_path, {"success_rate": success, "return_mean": ret}, _state(iteration))
    assert [r["iteration"] for r in finalists.records] == [3, 2]  # success first, then return
    assert sorted(p.name for p in tmp_path.iterdir()) == ["iteration-2.pt", "iteration-3.pt"]
    # a resumed run evaluates iteration 3 again: its record is replaced, not doubled
    finalists.offer(tmp_path, {"success_rate": 0.0, "return_mean": -9.0}, _state(3))
    assert [(r["iteration"], r["success_rate"]) for r in finalists.records] == [(2, 0.5), (3, 0.0)]
    (record, state), *_ = finalists.states(tmp_path)
    assert record["iteration"] == 2 and state["policy"]["w"].item() == 2


def test_score_orders_success_before_return():
    def ev(success, ret):
        return score({"success_rate": success, "return_mean": ret})
    assert ev(0.6, -3.0) > ev(0.5, -0.1) and ev(0.5, -0.9) > ev(0.5, -1.0)


def test_a_run_selects_best_pt_on_the_final_scenes(tiny_train_config, tmp_path):
    cfg = tiny_train_config(total_frames=1600, eval={"every": 1, "num_envs": 2, "finalists": 2,
                                                     "final_num_envs": 3, "final_seed": 77})
    trainer = Trainer(cfg, run_dir=tmp_path, progress=False)
    trainer.train()
    selection = json.loads((tmp_path / "selection.json").read_text())
    rows = selection["candidates"]
    assert 2 <= len(rows) <= 3 and selection["num_envs"] == 3 and selection["seed"] == 77
    assert any(r["iteration"] == 4 for r in rows)  # the final policy is a candidate
    best = rows[selection["chosen"]]
    assert all((best["final_success_rate"], best["final_return_mean"])
               >= (r["final_success_rate"], r["final_return_mean"]) for r in rows)
    assert len(list((tmp_path / "finalists").iterdir())) == len(trainer.finalists.records) == 2
    # best.pt is the chosen checkpoint, and hepi eval on the selection's scenes gives its score
    run = load_policy(tmp_path, "best")
    assert run.iteration == best["iteration"]
    again = evaluate(run, num_envs=3, seed=77)
    assert again["success_rate"] == best["final_success_rate"]
    assert again["return_mean"] == best["final_return_mean"]
    # the records travel with last.pt, so a resumed run keeps its finalists
    assert checkpoint.load(tmp_path / "last.pt")["counters"]["finalists"] == trainer.finalists.records
    resumed = Trainer.from_checkpoint(tmp_path / "last.pt", run_dir=tmp_path, progress=False)
    assert resumed.finalists.records == trainer.finalists.records
