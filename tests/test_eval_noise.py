"""The paper's observation noise: positions and velocities, before normalization and kNN."""

import pytest
import torch

import hepi
from hepi.eval.noise import add_observation_noise, parse_noise
from hepi.graph import knn


def test_parse_noise_reads_both_keys_and_names_what_is_valid():
    assert parse_noise(["pos=0.01", "vel=0.05"]) == {"pos": 0.01, "vel": 0.05}
    assert parse_noise(["vel=0.2"]) == {"pos": 0.0, "vel": 0.2}
    with pytest.raises(ValueError, match=r"KEY one of \['pos', 'vel'\]"):
        parse_noise(["rot=0.1"])
    with pytest.raises(ValueError, match=">= 0"):
        parse_noise(["pos=-0.1"])
    with pytest.raises(ValueError, match="must be a number"):
        parse_noise(["pos=abc"])


def test_position_noise_moves_every_position_feature_alike_and_rebuilds_knn():
    task = hepi.make("rigid-pushing", 8, seed=0, shapes=("star", "triangle"))
    obs = task.reset()
    spec = task.spec
    noisy = add_observation_noise(obs, spec, 0.02, 0.0, torch.Generator().manual_seed(1))
    names = spec.obj_vec
    d = noisy.obj.pos - obs.obj.pos  # [B, N, 3]
    real = obs.obj.mask
    assert torch.all(d[~real] == 0) and torch.all(d[..., 2] == 0)  # padding untouched, 2D task: no z
    def shift(name):
        i = names.index(name)
        return noisy.obj.vec[:, :, i] - obs.obj.vec[:, :, i]

    torch.testing.assert_close(shift("pos"), d)
    torch.testing.assert_close(shift("d_target"), -d)
    assert torch.all(shift("obj_vel") == 0)
    assert abs(d[real][:, :2].std().item() - 0.02) < 0.004
    assert torch.equal(noisy.edges["obj->obj"], knn(noisy.obj.pos, real, spec.knn_k))
    assert not torch.equal(noisy.edges["obj->obj"], obs.edges["obj->obj"])
    a = noisy.act.pos - obs.act.pos
    torch.testing.assert_close(noisy.act.vec[:, :, 0] - obs.act.vec[:, :, 0], a)  # the rod's pos


def test_velocity_noise_touches_velocities_only():
    task = hepi.make("rope-closing", 4, seed=0)
    obs = task.reset()
    noisy = add_observation_noise(obs, task.spec, 0.0, 0.1, torch.Generator().manual_seed(2))
    names = task.spec.obj_vec
    for i, name in enumerate(names):
        changed = not torch.equal(noisy.obj.vec[:, :, i], obs.obj.vec[:, :, i])
        assert changed == (name == "vel"), name
    assert torch.equal(noisy.obj.pos, obs.obj.pos)
    assert torch.equal(noisy.edges["obj->obj"], obs.edges["obj->obj"])  # the rope's fixed chain edges


def test_zero_noise_is_the_identity():
    obs = hepi.make("cloth-hanging", 2, seed=0).reset()
    assert add_observation_noise(obs, hepi.make("cloth-hanging", 1).spec, 0.0, 0.0, torch.Generator()) is obs
