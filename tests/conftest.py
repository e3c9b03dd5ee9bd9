"""Shared test fixtures."""

import pytest
import torch


@pytest.fixture(scope="module")
def one_thread():
    """Small graphs: one intra-op thread is faster, and immune to a busy second core."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture
def tiny_train_config():
    """A Trainer config of two short iterations on rigid-sliding (4 envs, a small HEPi); overrides
    as keyword arguments (``tiny_train_config(device="cuda")``)."""
    def make(**overrides):
        return {"task": {"id": "rigid-sliding"}, "num_envs": 4, "rollout_steps": 100, "epochs": 1,
                "minibatch_size": 200, "total_frames": 800, "threads": 1, "tensorboard": False,
                "model": {"name": "hepi", "options": {"ori_dim": 4, "hidden": 8}}, "critic": {"hidden": 16},
                "eval": {"every": 2, "num_envs": 2}, **overrides}
    return make
