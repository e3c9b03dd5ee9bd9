"""``hepi train``: Hydra front end of the trainer.

    hepi train task=rigid-sliding model=hepi algo=trpl preset=cpu      # one run
    hepi train preset=cpu seed=3 num_envs=64 algo.cov_bound=0.0025     # any key
    hepi train -m preset=cpu seed=0,1,2                                # a sweep over seeds
    hepi train resume=runs/<run dir> [total_frames=...]                # continue a run exactly

Configs live in ``configs/`` at the repository root (config.yaml and the groups task/, model/,
algo/, preset/, preset_task/). Runs go to runs/<task>-<model>-<algo>-<seed>-<timestamp>/.
"""

from __future__ import annotations

import sys
from datetime import datetime
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

CONFIG_DIR = Path(__file__).resolve().parents[2] / "configs"
GROUPS = ("task", "model", "algo", "preset")
_STAMP = datetime.now().strftime("%Y%m%d-%H%M%S")


def _run_dir(resume, root, task, model, algo, seed) -> str:
    if resume not in (None, "None", "null", ""):
        return str(resume)
    return f"{root}/{task}-{model}-{algo}-{seed}-{_STAMP}"


if not OmegaConf.has_resolver("hepi_run_dir"):
    OmegaConf.register_new_resolver("hepi_run_dir", _run_dir)


def _resume_overrides(overrides: list[str]) -> dict:
    """The key=value overrides to apply to a resumed run's saved config."""
    keys = [o.split("=", 1)[0].lstrip("+~") for o in overrides]
    bad = [k for k in keys if k in GROUPS]
    if bad:
        raise ValueError(f"resume: cannot change {', '.join(bad)} of an existing run; "
                         f"override plain keys only (e.g. total_frames=...)")
    kept = [o.lstrip("+") for o, k in zip(overrides, keys, strict=True) if k != "resume"]
    return OmegaConf.to_container(OmegaConf.from_dotlist(kept))


def run(cfg: DictConfig, run_dir: str | Path, overrides: list[str], progress: bool = True) -> int:
    """Train (or resume) one run described by the composed ``cfg`` in ``run_dir``; exit code."""
    from hepi.rl.trainer import Trainer, TrainingDiverged

    try:
        if cfg.resume:
            last = Path(cfg.resume) / "last.pt"
            trainer = Trainer.from_checkpoint(last, run_dir=cfg.resume,
                                              overrides=_resume_overrides(overrides), progress=progress)
            print(f"resuming {cfg.resume} at iteration {trainer.iteration} ({trainer.frames} frames)")
        else:
            container = OmegaConf.to_container(cfg, resolve=True)
            trainer = Trainer(container, run_dir=run_dir, progress=progress)
        print(f"run directory: {trainer.run_dir}")
        scalars = trainer.train()
    except (ValueError, FileNotFoundError) as exc:
        print(f"hepi train: {exc}", file=sys.stderr)
        return 2
    except TrainingDiverged as exc:
        print(f"hepi train: stopped: {exc}; the last good checkpoint is kept in {run_dir}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        return 130
    summary = {k: v for k, v in scalars.items() if k.startswith("eval/") or k == "train/return_mean"}
    print("done:", ", ".join(f"{k}={v:.4g}" for k, v in summary.items()))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hepi train``; argv are Hydra arguments (overrides, -m, --help, ...)."""
    import hydra
    from hydra.core.hydra_config import HydraConfig

    codes: list[int] = []

    @hydra.main(config_path=str(CONFIG_DIR), config_name="config", version_base="1.3")
    def _task(cfg: DictConfig) -> None:
        hc = HydraConfig.get()
        codes.append(run(cfg, hc.runtime.output_dir, list(hc.overrides.task)))

    saved = sys.argv
    sys.argv = ["hepi train", *(sys.argv[1:] if argv is None else argv)]
    try:
        _task()
    finally:
        sys.argv = saved
    return max(codes, default=0)
