"""``hepi train``: Hydra front end of the trainer.

    hepi train task=rigid-sliding model=hepi algo=trpl preset=cpu      # one run
    hepi train preset=cpu seed=3 num_envs=64 algo.cov_bound=0.0025     # any key
    hepi train -m preset=cpu seed=0,1,2                                # a sweep over seeds
    hepi train resume=runs/<run dir> [total_frames=...]                # continue a run exactly
    hepi train resume=runs/<run dir> max_minutes=10                    # ... for at most 10 minutes
    hepi train -m experiment=main scale=cpu [hydra/launcher=joblib]     # a paper experiment (a sweep)

The configs (config.yaml and the groups task/, model/, algo/, preset/) are ``configs/`` at the
repository root, installed as ``hepi/_configs``. Runs go to runs/<task>-<model>-<algo>-<seed>-<timestamp>/,
with Hydra's files (.hydra/) and this command's log (train_cli.log: the config, the run
directory and the result).

A sweep job whose run directory already holds last.pt (an experiment's sweep directory is fixed)
resumes from it: re-running an interrupted sweep continues every run instead of restarting it,
within the run's own max_minutes (summed over its invocations, unlike ``resume=``).
Ctrl-C or SIGTERM saves last.pt and prints the resume command (exit code 130 / 143). The end of a
run says what stopped it, its best evaluation, where best.pt and last.pt are and what to run next.
A misspelt key, task or model is refused in one line naming the closest valid ones (hepi.rl.overrides);
``-m ... --cfg job`` prints the config of the sweep's first job.
Each job's exit code goes to <sweep dir>/jobs.jsonl with its invocation's id, so the command's exit
code covers jobs that ran in other processes (hydra/launcher=joblib, submitit_local, submitit_slurm)
and no job of another invocation on the same sweep directory (two terminals, one per seed).
"""

from __future__ import annotations

import importlib.util
import json
import logging
import os
import shlex
import shutil
import sys
import textwrap
import uuid
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from hepi.rl import config
from hepi.rl.files import from_cwd
from hepi.rl.overrides import bad_override, first_job

if TYPE_CHECKING:
    from hepi.rl.trainer import Trainer


def _config_dir() -> Path:
    """The installed package's configs (hepi/_configs), else the source tree's (configs/)."""
    packaged = Path(__file__).resolve().parents[1] / "_configs"
    return packaged if packaged.is_dir() else Path(__file__).resolve().parents[2] / "configs"


CONFIG_DIR = _config_dir()

config.register()  # the schema configs/config.yaml starts from
GROUPS = ("task", "model", "algo", "preset")  # the config groups a user picks; the others are internal
HYDRA_FILES = {".hydra", "train_cli.log"}  # what Hydra writes into a run directory before the run starts
# keys a resumed sweep job may take from the sweep's config rather than its saved one (how, not what)
RESUME_KEYS = config.keys_with_role("runtime")
# keys left out of an experiment's run directory names (Hydra's override_dirname): how, where, which sweep
UNNAMED_KEYS = RESUME_KEYS + config.keys_with_role("selector")
# hydra/launcher= choices -> the plugin module that provides them (None: Hydra's own)
LAUNCHERS = {"basic": None, "joblib": "hydra_plugins.hydra_joblib_launcher",
             "submitit_local": "hydra_plugins.hydra_submitit_launcher",
             "submitit_slurm": "hydra_plugins.hydra_submitit_launcher"}
JOBS_FILE = "jobs.jsonl"  # in a sweep directory: one line per job run, {"run_dir", "exit_code", "invocation"}
INVOCATION_ENV = "HEPI_SWEEP_INVOCATION"  # the id of one `hepi train -m`, in its jobs' environment
_STAMP = datetime.now().strftime("%Y%m%d-%H%M%S")
_log = logging.getLogger("hepi.train")
_log.addHandler(logging.NullHandler())  # no handler of Hydra's (a removed run dir): no second print

# train_cli.log only (the console shows the same lines as plain prints)
_JOB_LOGGING = {
    "version": 1,
    "formatters": {"simple": {"format": "[%(asctime)s][%(levelname)s] %(message)s"}},
    "handlers": {"file": {"class": "logging.FileHandler", "formatter": "simple",
                          "filename": "${hydra.runtime.output_dir}/${hydra.job.name}.log"}},
    "root": {"level": "INFO", "handlers": ["file"]},
    "disable_existing_loggers": False,
}


def compose_config(overrides: list[str]) -> dict[str, Any]:
    """``hepi train <overrides>``'s configuration as a plain dict (no run), for scripts and benchmarks."""
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    cfg = OmegaConf.to_container(cfg, resolve=True)
    cfg.pop("hydra", None)
    return cfg


def _resuming(resume) -> bool:
    """Whether ``resume`` (as Hydra's resolvers see it: a string or None) names a run."""
    return resume not in (None, "None", "null", "")


def _run_dir(resume, root, task, model, algo, seed) -> str:
    return str(resume) if _resuming(resume) else f"{root}/{task}-{model}-{algo}-{seed}-{_STAMP}"


def _hydra_subdir(resume) -> str:
    """Where Hydra records an invocation in its run directory: ``.hydra``, and for ``resume=`` its own
    ``.hydra/resume-<time>`` (the run's first record, how it was started, stays)."""
    return f".hydra/resume-{_STAMP}" if _resuming(resume) else ".hydra"


if not OmegaConf.has_resolver("hepi_run_dir"):
    OmegaConf.register_new_resolver("hepi_run_dir", _run_dir)
    OmegaConf.register_new_resolver("hepi_hydra_subdir", _hydra_subdir)
    OmegaConf.register_new_resolver("hepi_unnamed_keys", lambda: list(UNNAMED_KEYS))


def _help_template() -> str:
    """``hepi train --help``: the usage, the choices of the user-facing groups, the composed config."""
    choices = [textwrap.fill(", ".join(sorted(p.stem for p in (CONFIG_DIR / g).glob("*.yaml"))), 80,
                             initial_indent=f"  {g + '=':<9}", subsequent_indent=" " * 11,
                             break_on_hyphens=False) for g in GROUPS]
    return "\n".join([
        "usage: hepi train [-m] [key=value ...]   (Hydra overrides)", "",
        __doc__.split("\n\n")[1], "",
        "choices:", *choices, "",
        "experiments (each a sweep: hepi train -m experiment=NAME scale=SCALE; docs/EXPERIMENTS.md):",
        f"  experiment=  {', '.join(_choices('experiment'))}",
        f"  scale=       {', '.join(_choices('scale'))} (default cpu)",
        "  hydra/launcher=joblib | submitit_local | submitit_slurm   (parallel; pip install -e '.[cluster]')",
        "",
        "wall-clock budget and resume:",
        "  max_minutes=N    stop after N minutes of training + evaluation (null: no budget); the",
        "                   budget of this invocation: a resumed run gets all N minutes again (a",
        "                   sweep job's budget is its run's: re-running a sweep adds no time)",
        "  resume=RUN_DIR   continue RUN_DIR exactly; only plain keys can change (total_frames=...,",
        "                   max_minutes=...)", "",
        "keys (hepi/rl/config.py: types, defaults and bounds):", config.help_text(), "",
        "config, with the overrides given (override any key, e.g. seed=3 algo.cov_bound=0.0025):", "",
        "$CONFIG",
        "Hydra's own options: hepi train --hydra-help", "",
    ])


def _say(message: str, error: bool = False) -> None:
    """Print ``message`` (to stderr if ``error``) and write it to the run's train_cli.log."""
    print(message, file=sys.stderr if error else sys.stdout, flush=True)
    (_log.error if error else _log.info)(message)


def _resume_overrides(overrides: list[str]) -> dict:
    """The key=value overrides to apply to a resumed run's saved config."""
    keys = [o.split("=", 1)[0].lstrip("+~") for o in overrides]
    bad = [k for k in keys if k in GROUPS]
    if bad:
        raise ValueError(f"resume: cannot change {', '.join(bad)} of an existing run; "
                         f"override plain keys only (e.g. total_frames=...)")
    resolved = [k for k in keys if k.split(".")[0] == "trust_region"]
    if resolved:  # configs/algo/trpl.yaml copied them into algo.* when the run was composed
        raise ValueError(f"resume: {', '.join(resolved)} was resolved into algo.* when the run started; "
                         "override algo.mean_bound, algo.cov_bound or algo.trust_region_coef instead")
    kept = [o.lstrip("+") for o, k in zip(overrides, keys, strict=True) if k != "resume"]
    return OmegaConf.to_container(OmegaConf.from_dotlist(kept))


def _budget(trainer: Trainer) -> str:
    """The line that tells a resumed run's budget: max_minutes counts this invocation only, or for a
    sweep job (``budget_spent_s`` set) the whole run."""
    budget = trainer.cfg.get("max_minutes")
    if not budget:
        return f"budget: none (max_minutes=null): training to total_frames={trainer.cfg['total_frames']}"
    if trainer.budget_spent_s:
        left = budget - trainer.budget_spent_s / 60
        return (f"budget: max_minutes={budget:g} for the whole run (a sweep job's): "
                f"{trainer.budget_spent_s / 60:.1f} min spent, {max(left, 0):.1f} left")
    return (f"budget: max_minutes={budget:g} from now (each invocation has its own; the "
            f"{trainer.wall / 60:.1f} min of earlier ones do not count)")


def _resume(cfg: DictConfig, overrides: list[str], progress: bool) -> Trainer:
    """The trainer of the run ``cfg.resume`` with ``overrides`` (plain keys) applied to its config;
    its max_minutes (the saved one, or the override) is a fresh budget for this invocation."""
    from hepi.rl.trainer import Trainer

    extra = _resume_overrides(overrides)
    trainer = Trainer.from_checkpoint(Path(cfg.resume) / "last.pt", run_dir=cfg.resume, overrides=extra,
                                      progress=progress)
    _say(f"resuming {cfg.resume} at iteration {trainer.iteration} ({trainer.frames} frames, "
         f"{trainer.wall / 60:.1f} min of wall-clock so far)")
    _say(_budget(trainer))
    return trainer


def _flat(tree: Any, prefix: str = "") -> dict[str, Any]:
    """{"a.b": leaf} of a nested dict (an empty dict is a leaf)."""
    if isinstance(tree, dict) and tree:
        return {k: v for key, value in tree.items() for k, v in _flat(value, f"{prefix}{key}.").items()}
    return {prefix.rstrip("."): tree}


def _resume_job(cfg: DictConfig, run_dir: Path, progress: bool) -> Trainer:
    """The trainer of a sweep job that ran before in ``run_dir`` (its last.pt), with the config it had."""
    from hepi.rl.trainer import Trainer

    saved = OmegaConf.to_container(OmegaConf.load(run_dir / "config.yaml"))
    now = OmegaConf.to_container(cfg, resolve=True)
    old, new = _flat(saved), _flat(now)
    changed = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
    fixed = [k for k in changed if k.split(".")[0] not in RESUME_KEYS]
    if fixed:
        raise ValueError(f"{run_dir} holds a run of another config ({', '.join(fixed[:4])} differ); re-run "
                         f"the sweep as it was, or move that run directory away to start it anew")
    overrides = {k: now[k] for k in {c.split(".")[0] for c in changed}}
    trainer = Trainer.from_checkpoint(run_dir / "last.pt", run_dir=run_dir, overrides=overrides,
                                      progress=progress)
    trainer.budget_spent_s = trainer.wall  # a sweep's budget is the run's: a re-run does not add time
    _say(f"resuming {run_dir} at iteration {trainer.iteration} ({trainer.frames} frames, "
         f"{trainer.wall / 60:.1f} min of wall-clock so far)")
    _say(_budget(trainer))
    return trainer


def _nothing_to_train(trainer: Trainer) -> str | None:
    """Why a resumed run has nothing left to train, with what to pass; None if it has."""
    cfg = trainer.cfg
    if trainer.frames >= cfg["total_frames"]:
        return (f"nothing to train: {trainer.run_dir} has reached total_frames={cfg['total_frames']}; "
                f"pass a larger total_frames=... to train longer")
    budget = cfg.get("max_minutes")
    if budget and trainer.budget_spent_s / 60 >= budget:
        return (f"nothing to train: {trainer.run_dir} has spent its max_minutes={budget:g} "
                f"({trainer.budget_spent_s / 60:.1f} min); pass a larger max_minutes=... to train longer")
    return None


def _discard(run_dir: Path, hydra_files: set[str] = HYDRA_FILES) -> None:
    """Remove ``run_dir`` if it holds only what Hydra wrote before the run (a config error)."""
    run_dir = run_dir.resolve()
    if not run_dir.is_dir() or not {p.name for p in run_dir.iterdir()} <= hydra_files:
        return
    root = logging.getLogger()
    for handler in list(root.handlers):  # Hydra's log file of this run
        if isinstance(handler, logging.FileHandler) and Path(handler.baseFilename).parent == run_dir:
            handler.close()
            root.removeHandler(handler)
    shutil.rmtree(run_dir)


def run(cfg: DictConfig, run_dir: str | Path, overrides: list[str], progress: bool = True,
        sweep_job: bool = False) -> int:
    """Train (or resume) one run described by the composed ``cfg`` in ``run_dir``; exit code.
    A ``sweep_job`` whose ``run_dir`` holds last.pt resumes from it."""
    from hepi.rl.trainer import Trainer

    run_dir = Path(run_dir)
    _log.info("hepi train %s", " ".join(shlex.quote(o) for o in overrides))
    resuming = _resuming(cfg.resume)
    try:
        if resuming:
            trainer = _resume(cfg, overrides, progress)
        elif sweep_job and (run_dir / "last.pt").is_file():
            trainer = _resume_job(cfg, run_dir, progress)
        else:
            trainer = Trainer(OmegaConf.to_container(cfg, resolve=True), run_dir=run_dir, progress=progress)
    except (ValueError, FileNotFoundError) as exc:
        if not resuming:
            _discard(run_dir)
        _say(f"hepi train: {exc}", error=True)
        return 2
    c = trainer.cfg
    _log.info("task=%s model=%s algo=%s seed=%s num_envs=%s total_frames=%s max_minutes=%s "
              "(the full config: %s)", c["task"]["id"], c["model"]["name"], c["algo"]["name"], c["seed"],
              c["num_envs"], c["total_frames"], c["max_minutes"], trainer.run_dir / "config.yaml")
    try:
        return _train(trainer)
    finally:
        trainer.close()


def _train(trainer) -> int:
    """Train a built trainer (unless it has nothing left to do); the exit code of ``run``."""
    from hepi.rl.trainer import TrainingDiverged, how_stopped

    idle = _nothing_to_train(trainer)
    if idle:
        _say(idle)
        return 0
    _say(f"run directory: {trainer.run_dir}")
    try:
        trainer.train()
    except (ValueError, FileNotFoundError) as exc:
        _say(f"hepi train: {exc}", error=True)
        return 2
    except TrainingDiverged as exc:
        _say(f"hepi train: stopped: {exc}; the last good checkpoint is kept in {trainer.run_dir}", error=True)
        return 3
    except KeyboardInterrupt as stop:
        how, code = how_stopped(stop)
        _log.info("%s; continue with: hepi train resume=%s", how, shlex.quote(str(trainer.run_dir)))
        _say("\n".join(run_summary(trainer.run_dir, how)))
        return code
    _say("\n".join(run_summary(trainer.run_dir)))
    return 0


def _best_evaluation(log: list[dict]) -> dict | None:
    """The log record of the best evaluation (success rate, then return), None without one."""
    evals = [r for r in log if r.get("eval/success_rate") is not None]

    def score(r: dict) -> tuple[float, float]:
        ret = r.get("eval/return_mean")
        return r["eval/success_rate"], float("-inf") if ret is None else ret

    return max(evals, key=score, default=None)


def _evaluation_text(r: dict) -> str:
    from hepi.rl.progress import count

    ret = r.get("eval/return_mean")
    return (f"success {r['eval/success_rate']:.0%}, return {'nan' if ret is None else f'{ret:.4g}'} at "
            f"{count(r['frames'])} frames (iteration {int(r['iteration'])})")


def _as_typed(path: Path) -> str:
    """``path`` as a user types it: relative to the current directory when under it, shell-quoted."""
    return shlex.quote(str(from_cwd(path)))


def _why_stopped(cfg: DictConfig, last: dict, stopped: str | None) -> str:
    """What ended a run whose last log record is ``last`` (``stopped``: an interruption's words)."""
    from hepi.rl.progress import count

    at = f"at {count(last['frames'])} of {count(cfg.total_frames)} frames"
    if stopped:
        why = f"{stopped} {at}"
    elif last["frames"] >= cfg.total_frames:
        why = f"done: total_frames={count(cfg.total_frames)} reached"
    else:
        why = f"stopped by the budget max_minutes={cfg.max_minutes:g} {at}"
    minutes = (last.get("time/wall_s") or 0) / 60
    return f"{why} (iteration {int(last['iteration'])}, {minutes:.1f} min in all)"


def _next_commands(run: str, cfg: DictConfig, finished: bool) -> list[str]:
    """The commands to run after a run: resume (with more frames if it ``finished``), eval, render."""
    more = f" total_frames={2 * cfg.total_frames}" if finished else ""
    commands = {f"hepi train resume={run}{more}": "continue (a fresh max_minutes)",
                f"hepi eval {run}": f"best.pt on {cfg.eval.num_envs} fixed scenes -> eval.json in the run",
                f"hepi render --run {run}": "a video -> render-best.mp4 in the run"}
    pad = max(map(len, commands))
    return [f"{'' if i else 'next:':<6}{command:<{pad}}  # {what}"
            for i, (command, what) in enumerate(commands.items())]


def run_summary(run_dir: str | Path, stopped: str | None = None) -> list[str]:
    """The end of a run in a few lines, read from its directory (config.yaml, log.jsonl, checkpoints):
    what stopped it (``stopped``: an interruption's words; else total_frames or max_minutes), its best
    and final evaluations, where best.pt and last.pt are, and the commands to run next."""
    from hepi.rl.logger import read_log

    run_dir = Path(run_dir)
    cfg = OmegaConf.load(run_dir / "config.yaml")
    log = read_log(run_dir) if (run_dir / "log.jsonl").is_file() else []  # Ctrl-C before one iteration
    last = log[-1] if log else {"frames": 0, "iteration": 0}
    lines = [_why_stopped(cfg, last, stopped)]
    best = _best_evaluation(log)
    if best is not None:
        lines.append(f"best evaluation: {_evaluation_text(best)}; {cfg.eval.num_envs} scenes")
        if last.get("eval/success_rate") is not None and last is not best:
            lines.append(f"final evaluation: {_evaluation_text(last)}")
    selected = (run_dir / "selection.json").is_file()
    kept = {"best.pt": "the final selection's pick" if selected else "the best evaluation's",
            "last.pt": "to resume from"}
    saved = [f"{_as_typed(run_dir / name)} ({what})" for name, what in kept.items()
             if (run_dir / name).is_file()]
    lines.append(f"checkpoints: {', '.join(saved) or 'none'}")
    finished = not stopped and last["frames"] >= cfg.total_frames
    return lines + _next_commands(_as_typed(run_dir), cfg, finished)


def _is_multirun(argv: list[str]) -> bool:
    return "-m" in argv or "--multirun" in argv


def _missing_resume(argv: list[str]) -> str | None:
    """The error of a resume=DIR that holds no last.pt (checked before Hydra creates anything)."""
    if _is_multirun(argv):
        return None
    for arg in argv:
        key, _, value = arg.partition("=")
        if key.lstrip("+~") == "resume" and value not in ("", "null", "None"):
            if not (Path(value) / "last.pt").is_file():
                return (f"hepi train: resume={value}: no run there (a run directory holds last.pt, "
                        f"written by hepi train)")
    return None


def _choices(group: str) -> list[str]:
    """The options of a config group: the names of its YAML files."""
    return sorted(p.stem for p in (CONFIG_DIR / group).glob("*.yaml"))


def _bad_sweep(argv: list[str]) -> str | None:
    """The error of an unknown experiment, scale, ablation or launcher, an experiment without -m, or
    a Slurm launcher without sbatch: one line naming what is valid or missing (None if fine)."""
    given = {}
    for arg in argv:
        key, sep, value = arg.partition("=")
        if sep:
            given[key.lstrip("+~")] = value
    multirun = _is_multirun(argv)
    experiment, experiments = given.get("experiment"), ", ".join(_choices("experiment"))
    if experiment is not None and experiment not in _choices("experiment"):
        return f"hepi train: unknown experiment {experiment!r}; choose one of: {experiments}"
    for key in ("scale", "ablation"):
        if key in given and experiment is None:
            return f"hepi train: {key}= belongs to an experiment; add experiment=NAME ({experiments})"
    if "scale" in given and given["scale"] not in _choices("scale"):
        return f"hepi train: unknown scale {given['scale']!r}; choose one of: {', '.join(_choices('scale'))}"
    if "ablation" in given:
        studies = sorted(OmegaConf.load(CONFIG_DIR / "experiment" / "ablations.yaml").experiment.studies)
        if experiment != "ablations":
            return f"hepi train: ablation= belongs to experiment=ablations, not experiment={experiment}"
        if given["ablation"] not in studies:
            return f"hepi train: unknown ablation {given['ablation']!r}; choose one of: {', '.join(studies)}"
    if experiment is not None and not multirun:
        return (f"hepi train: experiment={experiment} is a sweep; run it with -m "
                f"(hepi train -m experiment={experiment})")
    launcher = given.get("hydra/launcher")
    if launcher is not None:
        if launcher not in LAUNCHERS:
            return f"hepi train: unknown launcher {launcher!r}; choose one of: {', '.join(LAUNCHERS)}"
        plugin = LAUNCHERS[launcher]
        if plugin and importlib.util.find_spec(plugin) is None:
            return (f"hepi train: hydra/launcher={launcher} needs its Hydra plugin: "
                    f"pip install -e '.[cluster]' -c constraints.txt")
        if launcher == "submitit_slurm" and shutil.which("sbatch") is None:
            return ("hepi train: hydra/launcher=submitit_slurm needs Slurm's sbatch, which is not on PATH "
                    "here; test the path with hydra/launcher=submitit_local")
    return None


class SweepJobs(Callback):
    """Hydra callback of ``hepi train``: remembers, in the process that runs the sweep, where its
    jobs write their exit codes (the sweep directory's jobs.jsonl), whichever process runs them."""

    sweep: dict[str, Any] = {}

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        SweepJobs.sweep.update(dir=Path(config.hydra.sweep.dir),
                               invocation=config.hydra.job.env_set.get(INVOCATION_ENV))


def _record_job(sweep_dir: Path, run_dir: str, code: int) -> None:
    """Append a job's exit code to its sweep's jobs.jsonl (one short line: atomic with O_APPEND),
    with the id of the invocation that launched it."""
    sweep_dir.mkdir(parents=True, exist_ok=True)
    line = {"run_dir": str(run_dir), "exit_code": code, "invocation": os.environ.get(INVOCATION_ENV)}
    with (sweep_dir / JOBS_FILE).open("a") as f:
        f.write(json.dumps(line) + "\n")


def _sweep_codes() -> list[int]:
    """The exit codes this invocation's jobs recorded (not those of an earlier invocation, nor of
    another one sweeping into the same directory at the same time)."""
    path = SweepJobs.sweep["dir"] / JOBS_FILE
    if not path.is_file():
        return []
    jobs = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return [j["exit_code"] for j in jobs if j.get("invocation") == SweepJobs.sweep["invocation"]]


def _first_job_argv(argv: list[str], overrides: list[str]) -> list[str]:
    """``-m <sweep> --cfg job`` as ``--cfg job`` of the sweep's first job (Hydra takes no --cfg
    with -m), with a YAML comment naming the job."""
    first = first_job(CONFIG_DIR, overrides)
    print(f"# the first job of the sweep: hepi train {' '.join(shlex.quote(o) for o in first)}", flush=True)
    flags = [a for a in argv if a not in overrides and a not in ("-m", "--multirun")]
    return [*flags, *first]


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hepi train``; argv are Hydra arguments (overrides, -m, --help, ...)."""
    import hydra
    from hydra.core.config_store import ConfigStore
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    argv = list(sys.argv[1:] if argv is None else argv)
    overrides = [a for a in argv if "=" in a and not a.startswith("-")]
    error = _missing_resume(argv) or _bad_sweep(argv)
    bad = None if error else bad_override(CONFIG_DIR, overrides)
    if error or bad:
        print(error or f"hepi train: {bad}", file=sys.stderr)
        return 2
    if _is_multirun(argv) and ({"--cfg", "-c"} & set(argv)):
        argv = _first_job_argv(argv, overrides)
    if _is_multirun(argv):  # the id each job records with its exit code (Hydra sets it in the job)
        argv = [*argv, f"++hydra.job.env_set.{INVOCATION_ENV}={uuid.uuid4().hex}"]
    store = ConfigStore.instance()
    store.store(group="hydra/help", name="hepi", node={"app_name": "hepi train", "header": "", "footer": "",
                                                       "template": _help_template()})
    store.store(group="hydra/job_logging", name="hepi", node=_JOB_LOGGING)
    # the primary config: configs/config.yaml with this help and log (command-line overrides win)
    callbacks = {"hepi_sweep_jobs": {"_target_": f"{__name__}.SweepJobs"}}
    store.store(name="hepi_train", node={"defaults": ["config", {"override hydra/help": "hepi"},
                                                      {"override hydra/job_logging": "hepi"}, "_self_"],
                                         "hydra": {"callbacks": callbacks}})
    codes: list[int] = []
    SweepJobs.sweep.clear()

    @hydra.main(config_path=str(CONFIG_DIR), config_name="hepi_train", version_base="1.3")
    def _task(cfg: DictConfig) -> int:
        hc = HydraConfig.get()
        sweep_job = hc.mode == RunMode.MULTIRUN
        code = run(cfg, hc.runtime.output_dir, list(hc.overrides.task), sweep_job=sweep_job)
        if sweep_job:
            _record_job(Path(hc.sweep.dir), hc.runtime.output_dir, code)
        codes.append(code)
        return code

    saved = sys.argv
    sys.argv = ["hepi train", *argv]
    try:
        _task()
    finally:
        sys.argv = saved
    if SweepJobs.sweep:  # the jobs may have run in other processes
        codes = _sweep_codes()
        _discard(SweepJobs.sweep["dir"], {"multirun.yaml", JOBS_FILE})  # every run had a config error
    return max(codes, default=0)
