"""scripts/learning_summary.py over a run directory as the trainer and Hydra write it."""

import importlib.util
import json
import sys
from pathlib import Path

from omegaconf import OmegaConf

from hepi.rl.logger import Logger

SCRIPT = Path(__file__).parents[1] / "scripts" / "learning_summary.py"


def _script():
    spec = importlib.util.spec_from_file_location("learning_summary", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _run(root: Path) -> Path:
    run = root / "rigid-sliding-hepi-trpl-0-20261218-100000"
    (run / ".hydra").mkdir(parents=True)
    OmegaConf.save(OmegaConf.create({"task": {"id": "rigid-sliding", "options": {"shapes": ["plus"]}},
                                     "model": {"name": "hepi"}, "algo": {"name": "trpl"}, "seed": 0,
                                     "max_minutes": 60}), run / "config.yaml")
    (run / "task.json").write_text(json.dumps({"options": {"features": "paper", "shapes": ["plus"]}}))
    (run / ".hydra" / "overrides.yaml").write_text(
        "- preset=cpu\n- task=rigid-sliding\n- seed=0\n- runs_root=/somewhere/runs\n")
    (run / ".hydra" / "resume-20261218-110000").mkdir()  # a later hepi train resume=RUN max_minutes=30
    (run / ".hydra" / "resume-20261218-110000" / "overrides.yaml").write_text(
        f"- resume={run}/\n- max_minutes=30\n")
    log = Logger(run, tensorboard=False)
    for i, succ in enumerate((0.1, 0.5, 0.9, 0.7)):  # reaches 0.8 at the third evaluation
        log.log(1000 * (i + 1), {"eval/success_rate": succ, "time/wall_s": 60.0 * (i + 1),
                                 "time/train_s": 50.0 * (i + 1)})
    log.close()
    final = {"success_rate": 0.95, "return_mean": -0.7, "return_std": 0.1, "num_episodes": 200,
             "frames": 3000, "checkpoint": str(run / "best.pt")}  # hepi eval's: the path given
    (run / "eval-200.json").write_text(json.dumps(final))
    return run


def test_a_run_is_summarized_with_its_command_and_the_table_prints_every_row(tmp_path, monkeypatch, capsys):
    ls = _script()
    row = ls.summarize(_run(tmp_path), "eval-200.json", 0.8)
    assert row["command"] == "hepi train preset=cpu task=rigid-sliding seed=0"  # no machine's runs_root
    assert row["resumes"] == ["hepi train resume=RUN max_minutes=30"]
    assert row["first_at_target"] == {"frames": 3000, "minutes": 3.0}
    assert (row["eval_best_success"], row["eval_last_success"], row["fps"]) == (0.9, 0.7, 4000 / 200)
    assert row["final_eval"]["success_rate"] == 0.95
    assert row["final_eval"]["checkpoint"] == "rigid-sliding-hepi-trpl-0-20261218-100000/best.pt"
    out = tmp_path / "learning.json"
    out.write_text(json.dumps([row]))
    monkeypatch.setattr(sys, "argv", ["learning_summary.py", "--table", "--out", str(out)])
    ls.main()
    table = capsys.readouterr().out.splitlines()
    assert len(table) == 3 and table[2].startswith("| rigid-sliding | hepi + trpl seed 0 | ")
    assert "| 1 | 60 | 4,000 | 20 | 0.8: 3,000, 3.0 | 0.950 / -0.700 (200 scenes) |" in table[2]
    assert table[2].endswith("seed=0`, then `hepi train resume=RUN max_minutes=30` |")


def test_the_readme_results_table_is_generated_from_learning_json():
    module = _script()
    rows = json.loads(module.DEFAULT_OUT.read_text())
    table = module.readme_table(rows)
    assert table in (SCRIPT.parents[1] / "README.md").read_text(), \
        "README's results table is stale: paste `python scripts/learning_summary.py --readme`"
    cells = module.latest_preset_runs(rows)
    assert all(len({r["seed"] for r in rs}) == len(rs) for rs in cells.values())  # one row per seed
    assert not any("task.options." in r["command"] for rs in cells.values() for r in rs)
