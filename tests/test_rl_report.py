"""``hepi report`` over synthetic run directories (config.yaml + log.jsonl as the trainer writes)."""

import json

import numpy as np
from omegaconf import OmegaConf
from scipy import stats

from hepi.eval import report
from hepi.rl.logger import Logger


def _fake_run(root, task, model, seed, finals):
    run = root / f"{task}-{model}-trpl-{seed}"
    run.mkdir()
    OmegaConf.save(OmegaConf.create({"task": {"id": task}, "model": {"name": model},
                                     "algo": {"name": "trpl"}, "seed": seed}), run / "config.yaml")
    log = Logger(run, tensorboard=False)
    for i, (ret, succ) in enumerate(finals):
        log.log(1000 * (i + 1), {"eval/return_mean": ret, "eval/success_rate": succ})
    log.close()
    return run


def test_report_tables_and_plots(tmp_path):
    rng = np.random.default_rng(0)
    runs, finals = [], {}
    for model in ("hepi", "transformer"):
        for seed in range(5):
            last = float(rng.normal(-2 if model == "hepi" else -4))
            finals.setdefault(model, []).append(last)
            runs.append(_fake_run(tmp_path, "rigid-sliding", model, seed, [(-7.0, 0.0), (last, 0.5)]))
    out = tmp_path / "report"
    assert report.main([*map(str, runs), "--out", str(out), "--reps", "300"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    est, low, high = summary["per_task"]["rigid-sliding|hepi|trpl"]["return"]
    assert est == np.float64(stats.trim_mean(finals["hepi"], 0.25)).item()
    assert low <= est <= high
    assert summary["overall"]["transformer|trpl"]["seeds_per_task"] == 5
    assert (out / "rigid-sliding-return.png").stat().st_size > 1000
    assert "| rigid-sliding | hepi | trpl | 5 |" in (out / "summary.md").read_text()


def test_report_without_evaluations(tmp_path, capsys):
    assert report.main([str(tmp_path), "--out", str(tmp_path / "r")]) == 2
    assert "no run with an evaluation" in capsys.readouterr().out
