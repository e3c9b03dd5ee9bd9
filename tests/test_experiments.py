"""The paper's experiments (configs/experiment/, configs/scale/): every experiment composes at every
scale, job by job (Hydra compose, no run); one-line errors for bad input; a smoke sweep of 2 models
x 2 seeds through joblib and submitit_local, with `hepi report` over it; a killed sweep resumes."""

import inspect
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import OmegaConf

from hepi.eval import experiment, report
from hepi.nn.factory import POLICIES
from hepi.rl import train_cli
from hepi.rl.losses import make_objective
from hepi.tasks.registry import task_class

EXPERIMENTS = train_cli._choices("experiment")
STUDIES = sorted(OmegaConf.load(train_cli.CONFIG_DIR / "experiment" / "ablations.yaml").experiment.studies)
SCALES = ("smoke", "cpu", "paper")
CASES = [pytest.param(e, [], s, id=f"{e}-{s}") for e in EXPERIMENTS if e != "ablations" for s in SCALES]
CASES += [pytest.param("ablations", [f"ablation={a}"], s, id=f"ablations-{a}-{s}")
          for a in STUDIES for s in SCALES]


def _jobs(params: dict) -> list[list[str]]:
    """Overrides of the jobs that cover a sweep: every task x model (their presets differ), and each
    value of every other swept key with the first of the rest (the first seed: seeds compose alike)."""
    overrides = OverridesParser.create().parse_overrides([f"{k}={v}" for k, v in params.items()])
    (batch,) = BasicSweeper.split_arguments(overrides, None)  # every job, as Hydra expands the sweep
    keys = [o.split("=", 1)[0] for o in batch[0]]

    def varies_only(job: list[str], allowed: set[str]) -> bool:
        return all(o == f or k in allowed for k, o, f in zip(keys, job, batch[0], strict=True))

    others = [k for k in keys if k not in ("task", "model", "seed")]
    return [job for job in batch
            if varies_only(job, {"task", "model"}) or any(varies_only(job, {k}) for k in others)]


def _model_options(name: str) -> set[str]:
    module, cls = POLICIES[name][0].split(":")
    return set(inspect.signature(getattr(__import__(module, fromlist=[cls]), cls).__init__).parameters)


def test_the_experiments_and_scales_are_the_papers():
    assert EXPERIMENTS == ["ablations", "algo", "generalization", "main", "robustness"]
    assert train_cli._choices("scale") == ["cpu", "paper", "smoke"]
    assert STUDIES == ["attention", "cloth_spaces", "knn_k", "mp_steps", "ori_dim", "vn_k", "vn_k_rope"]


@pytest.mark.parametrize("name, extra, scale", CASES)
def test_every_experiment_composes_at_every_scale(name, extra, scale):
    with initialize_config_dir(config_dir=str(train_cli.CONFIG_DIR), version_base="1.3"):
        base = [f"experiment={name}", f"scale={scale}", *extra]
        sweep = compose("config", overrides=base, return_hydra_config=True)
        assert sweep.hydra.runtime.choices.preset == ("paper" if scale == "paper" else "cpu")
        study = f"-{extra[0].split('=')[1]}" if extra else ""
        assert sweep.hydra.sweep.dir == f"runs/{name}{study}-{scale}"  # fixed: a re-run resumes
        jobs = _jobs(OmegaConf.to_container(sweep.hydra.sweeper.params, resolve=True))
        assert jobs
        for job in jobs:
            cfg = OmegaConf.to_container(compose("config", overrides=[*base, *job]), resolve=True)
            assert cfg["scale"] == scale and cfg["experiment"]["name"] == name
            if scale == "smoke":
                assert (cfg["num_envs"], cfg["total_frames"], cfg["model"]["options"]["hidden"]) == (2, 1, 8)
            assert set(cfg["model"]["options"]) <= _model_options(cfg["model"]["name"]), job
            cls = task_class(cfg["task"]["id"])
            trained = cls.resolve_options(**cfg["task"]["options"])
            assert cfg["rollout_steps"] % cls.HORIZON == 0
            assert cfg["minibatch_size"] <= cfg["num_envs"] * cfg["rollout_steps"]
            make_objective(dict(cfg["algo"]))
            for key in cfg["experiment"]["cell"]:
                assert OmegaConf.select(OmegaConf.create(cfg), key) is not None, (job, key)
            for options, _ in experiment.expand(cfg["experiment"]["evals"], cls.NAME, trained):
                cls.resolve_options(**{**cfg["task"]["options"], **options})


@pytest.mark.parametrize("argv, says", [
    (["-m", "experiment=nope"], "unknown experiment 'nope'; choose one of: ablations, algo"),
    (["experiment=main"], "is a sweep; run it with -m"),
    (["-m", "experiment=main", "scale=huge"], "unknown scale 'huge'; choose one of: cpu, paper, smoke"),
    (["scale=cpu"], "scale= belongs to an experiment"),
    (["-m", "experiment=ablations", "ablation=nope"], "unknown ablation 'nope'; choose one of: attention"),
    (["-m", "experiment=main", "ablation=knn_k"], "ablation= belongs to experiment=ablations"),
    (["-m", "experiment=main", "hydra/launcher=ray"], "unknown launcher 'ray'; choose one of: basic, joblib"),
])
def test_bad_experiment_input_is_one_line(argv, says, capsys):
    assert train_cli.main(argv) == 2
    err = capsys.readouterr().err
    assert says in err and err.count("\n") == 1


def test_slurm_without_sbatch_and_a_missing_plugin_are_one_line(monkeypatch, capsys):
    monkeypatch.setattr(train_cli.shutil, "which", lambda name: None)
    assert train_cli.main(["-m", "experiment=main", "hydra/launcher=submitit_slurm"]) == 2
    err = capsys.readouterr().err
    assert "needs Slurm's sbatch, which is not on PATH" in err and err.count("\n") == 1
    monkeypatch.setattr(train_cli.importlib.util, "find_spec", lambda name: None)
    assert train_cli.main(["-m", "experiment=main", "hydra/launcher=joblib"]) == 2
    assert "pip install -e '.[cluster]'" in capsys.readouterr().err


def _sweep(tmp_path, launcher: str) -> Path:
    pytest.importorskip("hydra_plugins.hydra_joblib_launcher" if launcher == "joblib"
                        else "hydra_plugins.hydra_submitit_launcher")
    extra = ["hydra.launcher.n_jobs=2"] if launcher == "joblib" else []
    argv = ["-m", "experiment=main", "scale=smoke", f"runs_root={tmp_path}", f"hydra/launcher={launcher}",
            *extra]
    assert train_cli.main(argv) == 0
    sweep = tmp_path / "main-smoke"
    jobs = [json.loads(line) for line in (sweep / "jobs.jsonl").read_text().splitlines()]
    assert len(jobs) == 4 and {j["exit_code"] for j in jobs} == {0}
    assert len({j["invocation"] for j in jobs}) == 1 and jobs[0]["invocation"]  # set in each job's process
    return sweep


def test_a_sweep_exit_code_is_its_own_jobs_not_a_concurrent_invocations(tmp_path, monkeypatch):
    # two `hepi train -m` on one sweep directory at once: each counts only the jobs it launched
    jobs = tmp_path / "jobs.jsonl"
    jobs.write_text(json.dumps({"run_dir": "old", "exit_code": 1, "invocation": "earlier"}) + "\n"
                    + json.dumps({"run_dir": "older", "exit_code": 2}) + "\n")  # before invocation ids
    monkeypatch.setattr(train_cli.SweepJobs, "sweep", {"dir": tmp_path, "invocation": "mine"})
    for invocation, code in (("mine", 0), ("other", 143), ("mine", 130), ("other", 1)):
        monkeypatch.setenv(train_cli.INVOCATION_ENV, invocation)
        train_cli._record_job(tmp_path, f"run-{code}", code)
    assert train_cli._sweep_codes() == [0, 130]


@pytest.mark.parametrize("launcher", ["joblib", "submitit_local"])
def test_a_smoke_sweep_through_a_parallel_launcher_and_its_report(launcher, tmp_path, capsys):
    sweep = _sweep(tmp_path, launcher)
    runs = sorted(p.name for p in sweep.iterdir() if (p / "last.pt").is_file())
    assert runs == [f"model={m},seed={s},task=rigid-sliding" for m in ("hepi", "transformer") for s in (0, 1)]
    out = tmp_path / "report"
    assert report.main([str(sweep), "--out", str(out), "--reps", "200"]) == 0
    names = {p.name for p in out.iterdir()}
    for stem in ("final", "overall"):
        assert {f"{stem}.md", f"{stem}.csv"} <= names
    for fig in ("final-return", "final-success", "curves-rigid-sliding-return",
                "curves-rigid-sliding-success"):
        assert {f"{fig}.png", f"{fig}.pdf"} <= names and (out / f"{fig}.png").stat().st_size > 5000
    index = (out / "index.md").read_text()
    linked = [name for name in names if name.endswith((".png", ".md")) and name != "index.md"]
    assert all(f"({name})" in index for name in linked)
    assert "| rigid-sliding | hepi + trpl | 2 |" in (out / "final.md").read_text()


def _log(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "log.jsonl").read_text().splitlines()]


def test_a_killed_sweep_resumes_from_each_runs_last_checkpoint(tmp_path, capsys):
    argv = ["-m", "experiment=main", "scale=smoke", f"runs_root={tmp_path}", "model=hepi", "seed=0",
            "total_frames=2000"]  # one job of 10 iterations
    run_dir = tmp_path / "main-smoke" / "model=hepi,seed=0,task=rigid-sliding"
    proc = subprocess.Popen([sys.executable, "-m", "hepi.cli", "train", *argv], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while not (run_dir / "last.pt").is_file() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = _log(run_dir)
    assert before and before[-1]["frames"] < 2000  # killed mid-run
    assert train_cli.main(argv) == 0
    after = _log(run_dir)
    assert [r["frames"] for r in after] == list(range(200, 2001, 200))
    assert after[0] == before[0]  # the first iteration was kept, not trained again
    assert "resuming" in (run_dir / "train_cli.log").read_text()
    # a run directory of another config is not resumed into
    saved = OmegaConf.load(run_dir / "config.yaml")
    saved.gamma = 0.5
    OmegaConf.save(saved, run_dir / "config.yaml")
    assert train_cli.main(argv) == 2
    assert "holds a run of another config (gamma differ)" in capsys.readouterr().err


def test_a_sweep_jobs_budget_is_its_runs_so_a_rerun_adds_no_time(tmp_path, capsys):
    """max_minutes of a sweep job counts every invocation of its run (``resume=`` counts one)."""
    argv = ["-m", "experiment=main", "scale=smoke", f"runs_root={tmp_path}", "model=hepi", "seed=0",
            "total_frames=2000", "max_minutes=0.001"]  # out of time after its first iteration
    run_dir = tmp_path / "main-smoke" / "model=hepi,seed=0,task=rigid-sliding"
    assert train_cli.main(argv) == 0
    assert [r["frames"] for r in _log(run_dir)] == [200]
    capsys.readouterr()
    assert train_cli.main(argv) == 0  # the same sweep again: its budget is spent
    assert "has spent its max_minutes=0.001" in capsys.readouterr().out
    assert [r["frames"] for r in _log(run_dir)] == [200]
    assert train_cli.main([*argv[:-1], "max_minutes=10"]) == 0  # a larger budget trains on
    assert "budget: max_minutes=10 for the whole run (a sweep job's)" in capsys.readouterr().out
    assert [r["frames"] for r in _log(run_dir)] == list(range(200, 2001, 200))


def test_the_cpu_scale_gives_every_model_of_a_task_one_frame_budget():
    """scale=cpu: total_frames per task, the same for every model, a whole number of iterations."""
    frames = OmegaConf.load(train_cli.CONFIG_DIR / "scale" / "cpu.yaml").experiment.frames
    assert sorted(frames) == sorted(train_cli._choices("task"))
    with initialize_config_dir(config_dir=str(train_cli.CONFIG_DIR), version_base="1.3"):
        for task in frames:
            for model in ("hepi", "empn", "transformer"):
                cfg = compose("config", overrides=["experiment=main", "scale=cpu", f"task={task}",
                                                   f"model={model}"])
                assert cfg.total_frames == frames[task] > 0
                assert cfg.total_frames % (cfg.num_envs * cfg.rollout_steps) == 0, (task, model)
                assert cfg.max_minutes  # the preset's wall-clock cap stays
                assert cfg.processes == 1  # jobs may run side by side: one process each


def test_run_names_leave_out_the_schemas_runtime_and_selector_keys():
    assert set(train_cli.RESUME_KEYS) == {"device", "threads", "shards", "processes", "keep_freed_memory",
                                          "total_frames", "max_minutes", "tensorboard"}
    assert set(train_cli.UNNAMED_KEYS) - set(train_cli.RESUME_KEYS) == {"runs_root", "experiment", "scale",
                                                                        "ablation"}
    how = ["processes=2", "threads=1", "shards=1", "max_minutes=5", "total_frames=1000", "tensorboard=false",
           "runs_root=elsewhere"]
    with initialize_config_dir(config_dir=str(train_cli.CONFIG_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["experiment=main", "scale=smoke", "model=hepi", "seed=0",
                                           "task=rigid-sliding", *how], return_hydra_config=True)
    assert cfg.hydra.job.override_dirname == "model=hepi,seed=0,task=rigid-sliding"
