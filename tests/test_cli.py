"""The `hepi` command: dispatch, help, version, clear errors for unknown commands, benchmarks,
missing run directories and corrupt checkpoints, and what a new user sees of `hepi train` (help,
budget on resume, log, progress bar, Ctrl-C) and `hepi render`; the packaging of the configs."""

import random
import re
import shlex
import shutil
import subprocess
import tomllib
from importlib.metadata import version
from pathlib import Path

import pytest
import setuptools
import torch

from hepi import bench, cli
from hepi.eval import evaluate, render, report
from hepi.rl import checkpoint, train_cli
from hepi.rl.logger import read_log
from hepi.rl.progress import TrainingProgress
from hepi.rl.trainer import Trainer

ROOT = Path(__file__).resolve().parents[1]
TINY = ["preset=cpu", "num_envs=2", "rollout_steps=100", "epochs=1", "minibatch_size=100", "model=gnn",
        "model.options.hidden=8", "critic.hidden=8", "eval.every=0", "eval.num_envs=2", "tensorboard=false",
        "total_frames=200", "max_minutes=0.001"]


def test_help_lists_every_command(capsys):
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    for name in cli.COMMANDS:
        assert name in out


def test_unknown_command_names_the_choices(capsys):
    assert cli.main(["trian"]) == 2
    err = capsys.readouterr().err
    assert "unknown command 'trian'" in err and "train" in err


def test_bench_lists_and_rejects(capsys):
    assert cli.main(["bench", "--help"]) == 0
    assert "networks" in capsys.readouterr().out
    assert cli.main(["bench", "nope"]) == 2
    assert "unknown benchmark 'nope'" in capsys.readouterr().err


@pytest.mark.parametrize("module", [evaluate, report, render], ids=["eval", "report", "render"])
def test_every_option_of_a_command_says_what_it_does(module):
    parser = module._parser()
    silent = [a.dest for a in parser._actions if not a.help]
    assert not silent, f"{parser.prog}: options without help: {silent}"
    assert parser.description and "``" not in parser.description  # a sentence, not a docstring's markup
    parser.format_help()  # every help string formats (a bare % would raise here)


def test_every_benchmark_script_exists_and_takes_out_where_listed():
    for script, _, takes_out in bench.BENCHMARKS.values():
        source = (bench.BENCHMARKS_DIR / script).read_text()
        assert ('"--out"' in source) == takes_out, script


def test_bench_writes_to_the_current_directory_not_the_committed_results(tmp_path, monkeypatch, capsys):
    committed = bench.BENCHMARKS_DIR / "results" / "env_throughput.json"
    before = committed.read_bytes()
    monkeypatch.chdir(tmp_path)
    assert cli.main(["bench", "env", "--tasks", "rigid-sliding", "--sizes", "2", "--repeats", "1"]) == 0
    assert committed.read_bytes() == before
    assert (tmp_path / "bench" / "env.json").is_file()
    assert capsys.readouterr().out.splitlines()[-1] == "hepi bench: results in bench/env.json"
    assert bench.script_args("env", ["--out", "mine.json"]) == (["--out", "mine.json"], None)


def test_what_the_commands_write_by_default_is_ignored_by_git():
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    paths = ["bench/env.json", "videos/rope-closing-scripted.mp4", "runs/x/render-best.mp4",
             "report/index.md"]
    ignored = subprocess.run(["git", "-C", str(ROOT), "check-ignore", *paths], capture_output=True, text=True)
    assert ignored.stdout.split() == paths


def test_version_comes_from_the_package_metadata(capsys):
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out == f"hepi {version('hepi')}\n"


@pytest.mark.parametrize("command", [["eval", "{missing}"],
                                     ["render", "--run", "{missing}", "--out", "x.mp4"]])
def test_missing_run_dir_is_one_line_naming_it(command, tmp_path, capsys):
    missing = tmp_path / "nope"
    assert cli.main([a.format(missing=missing) for a in command]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1
    assert str(missing) in captured.err and "best.pt" in captured.err


def test_train_help_lists_the_choices_not_internal_groups(capsys):
    with pytest.raises(SystemExit) as exit_:
        train_cli.main(["--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    assert "preset_task" not in out and "preset_model" not in out
    for choice in ("task=", "rigid-sliding", "model=", "hepi-attention", "algo=", "trpl", "preset=", "cpu"):
        assert choice in out
    assert "a resumed run gets all N minutes again" in out and "total_frames: " in out


@pytest.mark.parametrize("flags, bad", [([], ["num_envs=0"]), ([], ["task.id=nope"]),
                                        (["-m"], ["seed=0,1", "num_envs=0"])])
def test_config_error_leaves_no_run_dir(flags, bad, tmp_path, capsys):
    assert train_cli.main([*flags, *TINY, *bad, f"runs_root={tmp_path}"]) == 2
    assert list(tmp_path.iterdir()) == []  # no run dir, nor a sweep dir of failed runs only
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 + len(flags) and all(ln.startswith("hepi train: ") for ln in lines)


@pytest.mark.parametrize("bad, message", [
    (["num_env=16"], "unknown key 'num_env'; did you mean num_envs or eval.num_envs? (every key: hepi train"),
    (["eval.num_env=3"], "unknown key 'eval.num_env'; did you mean eval.num_envs"),
    (["task=rigid-slidng"], "unknown task 'rigid-slidng'; did you mean rigid-sliding"),
    (["model=hepii"], "unknown model 'hepii'; did you mean hepi? choose one of: empn, "),
    (["-m", "model=hepi,empnn"], "unknown model 'empnn'; did you mean empn?"),
    (["model.options.hiden=3"], "not set by this config; did you mean model.options.hidden"),
    (["model.options.hiden=3"], "(a new option: +model.options.hiden=3; the options: hepi train --cfg job)"),
])
def test_a_misspelt_key_or_choice_is_one_line_with_the_closest_names(bad, message, tmp_path, capsys):
    assert train_cli.main([*TINY, *bad, f"runs_root={tmp_path}"]) == 2
    assert list(tmp_path.iterdir()) == []
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1, captured.err
    assert captured.err.startswith("hepi train: ") and message in captured.err, captured.err
    assert "+num_env" not in captured.err


@pytest.mark.parametrize("sweep, job", [
    (["seed=0,1"], "seed=0"),
    (["experiment=main", "scale=smoke"], "experiment=main scale=smoke task=rigid-sliding model=hepi seed=0"),
])
def test_cfg_job_of_a_sweep_prints_its_first_jobs_config(sweep, job, tmp_path, capsys):
    assert train_cli.main(["-m", "preset=cpu", f"runs_root={tmp_path}", *sweep, "--cfg", "job"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == f"# the first job of the sweep: hepi train preset=cpu runs_root={tmp_path} {job}"
    assert "seed: 0" in lines and "  id: rigid-sliding" in lines
    assert list(tmp_path.iterdir()) == []


def test_resume_of_a_missing_run_creates_nothing(tmp_path, capsys):
    assert train_cli.main([f"resume={tmp_path / 'nope'}"]) == 2
    assert not (tmp_path / "nope").exists()
    assert "no run there" in capsys.readouterr().err


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    """A one-iteration run of `hepi train` (200 frames, a budget of 0.001 min)."""
    root = tmp_path_factory.mktemp("runs")
    assert train_cli.main([*TINY, f"runs_root={root}"]) == 0
    (run_dir,) = root.iterdir()
    return run_dir


def test_train_log_records_config_run_dir_and_result(trained):
    log = (trained / "train_cli.log").read_text()
    assert "task=rigid-sliding model=gnn algo=trpl seed=0" in log
    assert f"run directory: {trained}" in log
    assert "done: total_frames=200 reached (iteration 1, " in log and "best evaluation: success " in log
    assert f"checkpoints: {trained / 'best.pt'} (the best evaluation's), {trained / 'last.pt'}" in log
    assert f"next: hepi train resume={trained} total_frames=400 " in log


def test_the_end_of_a_run_says_what_stopped_it_and_what_to_run_next(trained, tmp_path, monkeypatch):
    run_dir = shutil.copytree(trained, tmp_path / "run")
    config = run_dir / "config.yaml"
    config.write_text(config.read_text().replace("total_frames: 200", "total_frames: 2000000"))
    monkeypatch.chdir(tmp_path)
    budget, best, saved, *commands = train_cli.run_summary(run_dir)
    assert budget.startswith("stopped by the budget max_minutes=0.001 at 200 of 2.00M frames (iteration 1, ")
    assert best.startswith("best evaluation: success 0%, return ") and best.endswith(
        " at 200 frames (iteration 1); 2 scenes")
    assert saved == "checkpoints: run/best.pt (the best evaluation's), run/last.pt (to resume from)"
    assert [c.split("#")[0].strip() for c in commands] == [
        "next: hepi train resume=run", "hepi eval run", "hepi render --run run"]
    assert train_cli.run_summary(run_dir, "interrupted")[0].startswith("interrupted at 200 of 2.00M frames")


def test_eval_prints_the_file_it_wrote(trained, tmp_path, capsys):
    run_dir = shutil.copytree(trained, tmp_path / "run")
    assert cli.main(["eval", str(run_dir)]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == f"wrote {run_dir / 'eval.json'}"
    assert (run_dir / "eval.json").is_file()


def test_resume_gets_a_fresh_budget_of_max_minutes(trained, tmp_path, capsys):
    """max_minutes is the budget of one invocation: a resume with the same max_minutes trains again."""
    run_dir = shutil.copytree(trained, tmp_path / "run")
    spent = checkpoint.load(run_dir / "last.pt")["counters"]["wall"] / 60
    assert spent > 0.001  # the first invocation spent its whole budget (and more: one iteration)
    assert train_cli.main([f"resume={run_dir}", "total_frames=1000"]) == 0  # the saved max_minutes=0.001
    out = capsys.readouterr().out
    budget = [line for line in out.splitlines() if line.startswith("budget: ")]
    assert budget == [f"budget: max_minutes=0.001 from now (each invocation has its own; the {spent:.1f} "
                      f"min of earlier ones do not count)"]
    assert [r["frames"] for r in read_log(run_dir)] == [200, 400]  # one more iteration, then out of time
    state = checkpoint.load(run_dir / "last.pt")["counters"]
    assert state["frames"] == 400 and state["wall"] > checkpoint.load(trained / "last.pt")["counters"]["wall"]
    assert read_log(run_dir)[-1]["time/wall_s"] == pytest.approx(state["wall"])  # summed over invocations
    assert train_cli.main([f"resume={run_dir}", "total_frames=1000", "max_minutes=0.002"]) == 0
    assert "budget: max_minutes=0.002 from now" in capsys.readouterr().out
    assert [r["frames"] for r in read_log(run_dir)] == [200, 400, 600]
    # Hydra's record of how the run was started stays; each resume has its own beside it
    first = (run_dir / ".hydra" / "overrides.yaml").read_text()
    assert "model=gnn" in first and "resume=" not in first
    (resumed,) = (run_dir / ".hydra").glob("resume-*/overrides.yaml")
    assert f"resume={run_dir}" in resumed.read_text() and "max_minutes=0.002" in resumed.read_text()


def test_resume_rejects_a_bad_max_minutes_in_one_line(trained, tmp_path, capsys):
    run_dir = shutil.copytree(trained, tmp_path / "run")
    assert train_cli.main([f"resume={run_dir}", "total_frames=1000", "max_minutes=-1"]) == 2
    assert capsys.readouterr().err == "hepi train: max_minutes must be > 0 (or null); got -1.0\n"


def test_resume_names_the_keys_to_override_for_the_trust_region(trained, tmp_path, capsys):
    """trust_region.* was copied into algo.* when the run was composed: changing it on resume would
    do nothing, so it is refused with the keys that do change the projection."""
    run_dir = shutil.copytree(trained, tmp_path / "run")
    assert train_cli.main([f"resume={run_dir}", "trust_region.cov_bound=0.01"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "trust_region.cov_bound was resolved into algo.*" in err
    assert "algo.cov_bound" in err


def test_resume_none_starts_a_new_run(tmp_path, capsys):
    """resume=None (as Hydra spells null on the command line) is not a run directory."""
    assert train_cli.main([*TINY, "resume=None", f"hydra.run.dir={tmp_path / 'new'}"]) == 0
    assert (tmp_path / "new" / "last.pt").is_file() and "resuming" not in capsys.readouterr().out


def _corrupt(path: Path, how: str) -> None:
    """Spoil a checkpoint: cut to half its bytes, overwrite with random bytes, or save a bare tensor."""
    data = path.read_bytes()
    if how == "half":
        path.write_bytes(data[: len(data) // 2])
    elif how == "random":
        path.write_bytes(random.Random(0).randbytes(len(data)))
    else:
        torch.save(torch.zeros(3), path)


@pytest.mark.parametrize("how", ["half", "random", "not-a-run"])
@pytest.mark.parametrize("command", [["train", "resume={run}"], ["eval", "{run}"],
                                     ["render", "--run", "{run}", "--out", "{run}/x.mp4"]])
def test_a_corrupt_checkpoint_is_one_line_naming_the_file(trained, tmp_path, capsys, how, command):
    run_dir = shutil.copytree(trained, tmp_path / "run")
    for name in ("best.pt", "last.pt"):
        _corrupt(run_dir / name, how)
    assert cli.main([a.format(run=run_dir) for a in command]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert f"{run_dir}/{'last' if command[0] == 'train' else 'best'}.pt: " in err
    assert "expected a checkpoint written by hepi train" in err
    assert ("truncated or corrupt" in err) == (how != "not-a-run")


def test_ctrl_c_prints_the_resume_command_on_its_own_line(trained, tmp_path, monkeypatch, capsys):
    class Interrupted(Trainer):
        def _iteration(self):
            raise KeyboardInterrupt

    monkeypatch.setenv("COLUMNS", "40")  # a narrow terminal that rich would wrap the command in
    monkeypatch.setenv("FORCE_COLOR", "1")
    run_dir = tmp_path / ("a-long-run-directory-name-" * 3)
    trainer = Interrupted.from_checkpoint(trained / "last.pt", run_dir=run_dir,
                                          overrides={"total_frames": 1000, "max_minutes": None})
    with pytest.raises(KeyboardInterrupt):
        trainer.train()
    assert f"hepi train resume={shlex.quote(str(run_dir))}" in capsys.readouterr().out.splitlines()
    assert (run_dir / "last.pt").is_file()


def test_progress_bar_shows_eval_success_at_80_columns(monkeypatch, capsys):
    monkeypatch.setenv("COLUMNS", "80")
    monkeypatch.setenv("FORCE_COLOR", "1")
    bar = TrainingProgress(True, total=2_000_000, done=0)
    bar.update(1_203_200, {"train/return_mean": -12.34, "train/success_rate": 0.5,
                           "eval/return_mean": -10.56, "eval/success_rate": 0.8})
    bar.update(1_206_400, {"train/return_mean": -12.01})  # no evaluation this iteration: still shown
    bar.close()
    last = capsys.readouterr().out.split("\r")[-1]
    assert "eval succ 80%" in last and "1.21M/2.00M" in last


def test_progress_bar_keeps_its_columns_when_the_step_text_is_long(monkeypatch, capsys):
    monkeypatch.setenv("COLUMNS", "80")
    monkeypatch.setenv("FORCE_COLOR", "1")
    bar = TrainingProgress(True, total=100_000, done=0)
    bar.update(12_800, {"train/return_mean": -123.4, "eval/return_mean": -110.6, "eval/success_rate": 0.8})
    bar.step("collect", 39, 100)
    bar.close()
    last = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", capsys.readouterr().out.split("\r")[-1]).rstrip("\n")
    assert last.startswith("train ") and "12.8k/100.0k" in last and re.search(r"\d:\d\d:\d\d", last)
    assert "collect 39/100 | eval succ 80%" in last and last.rstrip().endswith("\u2026")
    assert max(len(line) for line in last.splitlines()) <= 80


def test_render_shows_progress(tmp_path, capsys):
    from hepi.eval import render

    out = tmp_path / "x.mp4"
    assert render.main(["--task", "rigid-sliding", "--policy", "random", "--num-envs", "1", "--width", "32",
                        "--height", "24", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "render" in printed and "100/100" in printed and out.is_file()


@pytest.mark.parametrize("args, message", [
    (["--task", "rigid-slidng"], "unknown task 'rigid-slidng'; did you mean rigid-sliding"),
    (["--task", "rigid-sliding", "--num-envs", "0"], "--num-envs must be >= 1; got 0"),
    (["--task", "rigid-sliding", "--out", "x.avi"], "unknown video format '.avi'; use .mp4 or .gif"),
])
def test_render_refuses_bad_arguments_in_one_line_before_rendering(args, message, tmp_path, monkeypatch,
                                                                   capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["render", *args]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1 and message in captured.err, captured.err
    assert list(tmp_path.iterdir()) == []


def test_render_without_out_writes_into_videos(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["render", "--task", "rigid-sliding", "--policy", "random", "--num-envs", "1",
                     "--width", "32", "--height", "24"]) == 0
    assert (tmp_path / "videos" / "rigid-sliding-random.mp4").is_file()
    assert "wrote videos/rigid-sliding-random.mp4" in capsys.readouterr().out


def test_configs_ship_with_the_package():
    """pyproject lists every subpackage of hepi and maps configs/ to the package data hepi/_configs."""
    tool = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]
    listed = set(tool["setuptools"]["packages"])
    assert listed == {*setuptools.find_packages(str(ROOT), include=["hepi*"]), "hepi._configs"}
    assert (ROOT / tool["setuptools"]["package-dir"]["hepi._configs"] / "config.yaml").is_file()
    assert train_cli.CONFIG_DIR.is_dir() and (train_cli.CONFIG_DIR / "config.yaml").is_file()


def test_pytest_addopts_do_not_double_quiet():
    ini = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]
    assert "-q" not in ini.get("addopts", "").split()
