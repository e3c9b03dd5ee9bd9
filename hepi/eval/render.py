"""Offscreen MuJoCo rendering of task rollouts to MP4 (``hepi render``).

    hepi render --task rigid-sliding --policy scripted [--out sliding.mp4] [--num-envs 4]
                [--seed 0] [--episodes 1] [--frames-dir DIR]
    hepi render --run runs/<run dir> [--checkpoint best|last] [--out rollout.mp4]   # a trained policy

Without ``--out`` the video goes to ``videos/<task>-<policy>.mp4`` (ignored by git), or for
``--run`` into the run directory (``render-<checkpoint>.mp4``).

The first few envs of the batch are drawn side by side (a 2 x 2 grid for four); the target
pose is the translucent green ghost of the object. A green border marks an env while the task's
success test holds (``--plain``: none). :func:`render_rollout` takes any
``policy(obs) -> action`` (e.g. a trained policy's mean) and returns the frames.
"""

from __future__ import annotations

import argparse
import difflib
import os
import platform
import sys
from collections.abc import Callable
from pathlib import Path

if platform.system() == "Linux":
    os.environ.setdefault("MUJOCO_GL", "egl")  # headless; macOS / Windows keep MuJoCo's default

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

import hepi  # noqa: E402
from hepi.eval.evaluate import open_run  # noqa: E402
from hepi.rl.checkpoint import CHECKPOINTS  # noqa: E402
from hepi.rl.progress import step_bar  # noqa: E402

# default camera per task dimension (a task may set RENDER_CAMERA):
# (distance m, elevation deg, azimuth deg, lookat)
CAMERAS = {2: (2.8, -75.0, 90.0, (0.0, 0.0, 0.0)), 3: (3.0, -30.0, 135.0, (0.0, 0.0, 0.3))}
POLICIES = ("random", "scripted")
FORMATS = (".mp4", ".gif")  # what --out can be
SUCCESS_RGB = (0, 200, 0)  # the border of an env whose success test holds
VIDEOS = Path("videos")  # --task's default folder (the repository's .gitignore lists /videos/)
TIMING = ("rendering costs about 0.15 s per env step and env drawn on a 2-core CPU (rope-closing, "
          "200 steps, 4 envs: about 2 min; --num-envs 1: about 30 s); a bar shows the steps left")


def _use_egl() -> None:
    """MuJoCo picks its GL backend when it is first imported; if that happened before MUJOCO_GL
    was set to egl (e.g. `import mujoco` before `import hepi`), switch the renderer to EGL."""
    from mujoco.rendering.classic import gl_context

    if os.environ.get("MUJOCO_GL") == "egl":
        from mujoco.egl import GLContext

        gl_context.GLContext = GLContext


def _camera(task) -> mujoco.MjvCamera:
    cam = mujoco.MjvCamera()
    cam.distance, cam.elevation, cam.azimuth, lookat = getattr(task, "RENDER_CAMERA", CAMERAS[task.spec.dim])
    cam.lookat[:] = lookat
    return cam


def _tile(images: list[np.ndarray]) -> np.ndarray:
    """Frames [H, W, 3] -> one grid image (2 columns when there are 4 or more)."""
    cols = 2 if len(images) >= 4 else len(images)
    rows = -(-len(images) // cols)
    blank = np.zeros_like(images[0])
    grid = [np.concatenate([images[r * cols + c] if r * cols + c < len(images) else blank
                            for c in range(cols)], axis=1) for r in range(rows)]
    return np.concatenate(grid, axis=0)


def mark_success(image: np.ndarray, width: int) -> None:
    """Paint a ``width``-pixel border of SUCCESS_RGB around ``image`` [H, W, 3] (in place)."""
    image[:width], image[-width:], image[:, :width], image[:, -width:] = (SUCCESS_RGB,) * 4


def render_rollout(
    task,
    policy: Callable[[object], torch.Tensor],
    episodes: int = 1,
    num_render: int = 4,
    width: int = 320,
    height: int = 240,
    progress: bool = False,
    success_border: bool = True,
) -> list[np.ndarray]:
    """Roll ``policy`` out for ``episodes`` episodes and render the first ``num_render`` envs
    (with a progress bar over the env steps if ``progress``; a green border on an env while
    ``task.success()`` holds if ``success_border``).

    Returns one uint8 frame [rows * height, cols * width, 3] per state: the first obs and the
    state after every env step but an episode's last (whose state the auto-reset replaces).
    """
    _use_egl()
    num_render = min(num_render, task.num_envs)
    models = [task.batch.get_model(i) for i in range(num_render)]
    renderers = [mujoco.Renderer(m, height=height, width=width) for m in models]
    data = [mujoco.MjData(m) for m in models]
    cam = _camera(task)

    border = max(2, min(width, height) // 40)

    def snapshot() -> np.ndarray:
        images = []
        success = task.success() if success_border else np.zeros(task.num_envs, bool)
        for i, (m, d, r) in enumerate(zip(models, data, renderers, strict=True)):
            task.batch.get_data(i, d)
            mujoco.mj_forward(m, d)
            r.update_scene(d, camera=cam)
            images.append(r.render().copy())
            if success[i]:
                mark_success(images[-1], border)
        return _tile(images)

    obs = task.reset()
    frames = [snapshot()]
    total = episodes * task.HORIZON
    try:
        with step_bar("render", progress) as tick:
            for episode in range(episodes):
                for step in range(task.HORIZON):
                    obs, *_ = task.step(policy(obs))
                    if step < task.HORIZON - 1:  # the last step's obs is already the next episode's
                        frames.append(snapshot())
                    tick("", episode * task.HORIZON + step + 1, total)
    finally:
        for r in renderers:
            r.close()
    return frames


def make_policy(task, name: str, seed: int = 0) -> Callable[[object], torch.Tensor]:
    """A "random" (uniform in [-1, 1]) or "scripted" (true-state controller) policy."""
    if name == "scripted":
        from hepi.tasks.scripted import POLICIES as RIGID
        from hepi.tasks.scripted_deformable import CONTROLLERS

        if task.NAME in CONTROLLERS:  # deformable controllers read the task's state directly
            return lambda obs: CONTROLLERS[task.NAME](task)
        if task.NAME not in RIGID:
            raise ValueError(f"no scripted controller for {task.NAME}; tasks with one: "
                             f"{', '.join(sorted({*RIGID, *CONTROLLERS}))} (or --policy random)")
        return RIGID[task.NAME](task)
    if name == "random":
        g = torch.Generator().manual_seed(seed)
        return lambda obs: torch.rand(task.num_envs, *task.action_shape, generator=g) * 2 - 1
    raise ValueError(f"unknown policy {name!r}; choose from {list(POLICIES)}")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hepi render", description="render task rollouts to MP4",
                                     epilog=TIMING)
    parser.add_argument("--task", help=f"one of {', '.join(hepi.list_tasks())} (not with --run)")
    parser.add_argument("--policy", default="scripted", choices=POLICIES,
                        help="scripted: the task's scripted controller (the default); random: uniform "
                             "actions in [-1, 1] (not with --run)")
    parser.add_argument("--run", type=Path, default=None, help="render this training run's policy")
    parser.add_argument("--checkpoint", default="best", choices=CHECKPOINTS,
                        help="best falls back to last when the run has no best.pt")
    parser.add_argument("--out", type=Path, default=None,
                        help=f"output .mp4 or .gif (default: {VIDEOS}/<task>-<policy>.mp4, or "
                             "<run>/render-<checkpoint>.mp4 with --run)")
    parser.add_argument("--num-envs", type=int, default=4,
                        help="envs drawn side by side (the time grows with it)")
    parser.add_argument("--seed", type=int, default=0, help="scene seed (default: 0)")
    parser.add_argument("--episodes", type=int, default=1, help="episodes one after another (default: 1)")
    parser.add_argument("--width", type=int, default=320, help="each env's view, pixels wide (default: 320)")
    parser.add_argument("--height", type=int, default=240, help="each env's view, pixels high (default: 240)")
    parser.add_argument("--frames-dir", type=Path, default=None, help="also write every 10th frame as PNG")
    parser.add_argument("--plain", action="store_true",
                        help="no green border on an env while its success test holds")
    return parser


def _bad_args(args: argparse.Namespace) -> str | None:
    """One line saying what is wrong with the arguments (checked before anything is rendered)."""
    for key in ("num_envs", "episodes", "width", "height"):
        if getattr(args, key) < 1:
            return f"--{key.replace('_', '-')} must be >= 1; got {getattr(args, key)}"
    if args.out is not None and args.out.suffix.lower() not in FORMATS:
        suffix = args.out.suffix or "(none)"
        return f"--out {args.out}: unknown video format {suffix!r}; use {' or '.join(FORMATS)}"
    if args.run is None and args.task is not None and args.task not in hepi.list_tasks():
        close = difflib.get_close_matches(args.task, hepi.list_tasks(), n=3)
        hint = f"did you mean {' or '.join(close)}? " if close else ""
        return f"unknown task {args.task!r}; {hint}tasks: {', '.join(hepi.list_tasks())}"
    return None


def _write_video(path: Path, frames: list[np.ndarray], dt: float) -> int:
    """Write ``frames`` (one per ``dt`` s) as MP4 or GIF; the frame rate."""
    import imageio.v2 as imageio

    path.parent.mkdir(parents=True, exist_ok=True)
    fps = round(1.0 / dt)
    if path.suffix.lower() == ".gif":
        imageio.mimsave(path, frames, duration=1000 * dt, loop=0)
    else:
        imageio.mimsave(path, frames, fps=fps, macro_block_size=8)
    return fps


def main(argv: list[str] | None = None) -> int:
    """``hepi render``: roll out a scripted, random or trained policy and write the video; exit code."""
    parser = _parser()
    args = parser.parse_args(argv)
    error = _bad_args(args)
    if error:
        print(f"hepi render: {error}", file=sys.stderr)
        return 2
    if args.run is not None:
        run = open_run("hepi render", args.run, args.checkpoint)
        if run is None:
            return 2
        task = hepi.make(run.task_id, num_envs=args.num_envs, seed=args.seed, **run.task_options)
        policy = run.act
        out = args.out or args.run / f"render-{args.checkpoint}.mp4"
    elif args.task is None:
        parser.error("give --task (with --policy random|scripted) or --run <run dir>")
    else:
        task = hepi.make(args.task, num_envs=args.num_envs, seed=args.seed)
        try:
            policy = make_policy(task, args.policy, args.seed)
        except ValueError as err:
            print(f"hepi render: {err}", file=sys.stderr)
            return 2
        out = args.out or VIDEOS / f"{args.task}-{args.policy}.mp4"
    frames = render_rollout(task, policy, args.episodes, args.num_envs, args.width, args.height,
                            progress=True, success_border=not args.plain)
    fps = _write_video(out, frames, task.dt)
    if args.frames_dir is not None:
        import imageio.v2 as imageio

        args.frames_dir.mkdir(parents=True, exist_ok=True)
        for k in range(0, len(frames), 10):
            imageio.imwrite(args.frames_dir / f"frame_{k:04d}.png", frames[k])
    print(f"wrote {out} ({len(frames)} frames, {fps} fps)")
    return 0
