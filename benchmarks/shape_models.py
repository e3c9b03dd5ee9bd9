"""Two ways to give the envs of one Batch different shapes, timed on the same physics.

(a) what the tasks do: one MjModel per shape with padded geom slots, ``Batch.set_models``;
(b) the alternative: one model whose object (and hole plate) holds the pieces of every shape,
    each env colliding only with its own shape's through per-sim ``geom_contype`` /
    ``geom_conaffinity`` (``Batch.expand``).
Both replay the controls of one env episode of random actions from the same start state.

    python benchmarks/shape_models.py [--task rigid-insertion] [--sizes 256 1024] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time

import mujoco
import mujoco.batch
import numpy as np
import torch

import hepi
from hepi.tasks.mjcf import pad_polygon, prism_faces


def union_model(task) -> tuple[mujoco.MjModel, list[np.ndarray]]:
    """The task's model of shape 0 plus every other shape's pieces (and plate pieces) as extra
    geoms; returns the model and, per shape, the ids of the colliding geoms it owns."""
    k, t = task.mesh_vertices(), task.thickness
    spec = mujoco.MjSpec.from_string(task.template(task.shape_objs[0], task.geom_slots(), k))
    base = task.model  # env 0 runs shape 0
    owned = [[g for g in range(base.ngeom) if base.geom_contype[g] == 1]]
    hole_fn = getattr(task, "hole_pieces", None)
    names = []
    for si, shape in enumerate(task.shape_objs[1:], start=1):
        groups = [("object", shape.pieces)] + ([("plate", hole_fn(shape))] if hole_fn else [])
        for body, pieces in groups:
            for pi, poly in enumerate(pieces):
                name = f"u{si}_{body}_{pi}"
                p = pad_polygon(poly, k)
                verts = np.concatenate([np.c_[p, np.full(k, -t / 2)], np.c_[p, np.full(k, t / 2)]])
                mesh = spec.add_mesh()
                mesh.name, mesh.uservert = name, verts.ravel().tolist()
                mesh.userface = prism_faces(k).ravel().tolist()
                geom = spec.body(body).add_geom()
                geom.name, geom.type, geom.meshname = name, mujoco.mjtGeom.mjGEOM_MESH, name
                geom.contype, geom.conaffinity, geom.mass = 1, 1, 0.0
                names.append((si, name))
    model = spec.compile()
    for si in range(1, len(task.shape_objs)):
        owned.append([model.geom(n).id for s, n in names if s == si])
    return model, [np.array(o) for o in owned]


def replay(batch, state, ctrls, decimation: int) -> float:
    qpos, qvel, ctrl = batch.bind("qpos"), batch.bind("qvel"), batch.bind("ctrl")
    mpos, mquat = batch.bind("mocap_pos"), batch.bind("mocap_quat")
    batch.reset()
    qpos[:], qvel[:], mpos[:], mquat[:] = state
    t0 = time.perf_counter()
    for c in ctrls:
        ctrl[:] = c
        batch.step(nstep=decimation)
    return time.perf_counter() - t0


def measure(task_id: str, num_envs: int, repeats: int) -> dict:
    task = hepi.make(task_id, num_envs, seed=0)
    task.reset()
    state = (task.qpos.copy(), task.qvel.copy(), task.mocap_pos.copy(), task.mocap_quat.copy())
    g = torch.Generator().manual_seed(0)
    ctrls = []
    for _ in range(task.HORIZON - 1):
        task.step(torch.rand(num_envs, *task.action_shape, generator=g) * 2 - 1)
        ctrls.append(task.ctrl.copy())

    per_shape = mujoco.batch.Batch(task.model, num_envs, nthread=task.batch.nthread)
    per_shape.set_models(task.models)
    model, owned = union_model(task)
    union = mujoco.batch.Batch(model, num_envs, nthread=task.batch.nthread)
    contype, conaff = union.expand("geom_contype"), union.expand("geom_conaffinity")
    colliding = np.concatenate(owned)
    contype[:, colliding] = 0
    conaff[:, colliding] = 0
    for si, ids in enumerate(owned):
        envs = np.flatnonzero(task.env_shape == si)
        contype[np.ix_(envs, ids)] = 1
        conaff[np.ix_(envs, ids)] = 1
    t_a = t_b = 0.0
    for _ in range(repeats):  # alternate, the machine is shared
        t_a += replay(per_shape, state, ctrls, task.DECIMATION)
        t_b += replay(union, state, ctrls, task.DECIMATION)
    steps = len(ctrls) * task.DECIMATION * num_envs * repeats
    return {"task": task_id, "num_envs": num_envs, "set_models_steps_per_s": steps / t_a,
            "union_expand_steps_per_s": steps / t_b, "set_models_speedup": t_b / t_a,
            "union_ngeom": model.ngeom, "per_shape_ngeom": task.model.ngeom}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="rigid-insertion")
    parser.add_argument("--sizes", nargs="+", type=int, default=[256, 1024])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    for n in args.sizes:
        r = measure(args.task, n, args.repeats)
        print(f"{r['task']} B={n}: set_models {r['set_models_steps_per_s']:.0f} physics steps/s "
              f"({r['per_shape_ngeom']} geoms), union + expand {r['union_expand_steps_per_s']:.0f} "
              f"({r['union_ngeom']} geoms); set_models x{r['set_models_speedup']:.2f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
