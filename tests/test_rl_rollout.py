"""GAE, rollout storage and the isotropic vector normalizer against direct computations."""

import math

import numpy as np
import pytest
import torch

from hepi.graph import Graph, NodeSet
from hepi.rl.normalize import VecNormalizer
from hepi.rl.rollout import Rollout, gae


def _gae_direct(r, v, d, last, gamma, lam):
    """A_t = sum_l (gamma lam)^l delta_{t+l}, stopped at the end of the episode."""
    T, B = r.shape
    vals = np.concatenate([v, last[None]], 0)
    adv = np.zeros((T, B))
    for b in range(B):
        for t in range(T):
            total, coef = 0.0, 1.0
            for k in range(t, T):
                nxt = 0.0 if d[k, b] else vals[k + 1, b]
                total += coef * (r[k, b] + gamma * nxt - v[k, b])
                if d[k, b]:
                    break
                coef *= gamma * lam
            adv[t, b] = total
    return adv


def test_gae_matches_direct_sum():
    g = torch.Generator().manual_seed(0)
    T, B = 12, 5
    r = torch.randn(T, B, generator=g, dtype=torch.float64)
    v = torch.randn(T, B, generator=g, dtype=torch.float64)
    d = torch.rand(T, B, generator=g) < 0.2
    last = torch.randn(B, generator=g, dtype=torch.float64)
    adv, ret = gae(r, v, d, last, 0.99, 0.95)
    expected = _gae_direct(r.numpy(), v.numpy(), d.numpy(), last.numpy(), 0.99, 0.95)
    np.testing.assert_allclose(adv.numpy(), expected, rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(ret, adv + v)


def test_gae_lambda_one_is_discounted_return():
    T = 7
    r = torch.arange(1.0, T + 1, dtype=torch.float64)[:, None]
    v = torch.zeros(T, 1, dtype=torch.float64)
    d = torch.zeros(T, 1, dtype=torch.bool)
    d[-1] = True
    _, ret = gae(r, v, d, torch.tensor([100.0], dtype=torch.float64), 0.9, 1.0)
    expected = [sum(0.9 ** (k - t) * (k + 1) for k in range(t, T)) for t in range(T)]
    np.testing.assert_allclose(ret[:, 0].numpy(), expected, rtol=1e-12)


def _graph(B, N, V, seed, scale=1.0):
    g = torch.Generator().manual_seed(seed)

    def nodes():
        mask = torch.rand(B, N, generator=g) < 0.7
        mask[:, 0] = True
        vec = scale * torch.randn(B, N, V, 3, generator=g)
        vec[..., 2] = 0.0
        return NodeSet(torch.randn(B, N, 3, generator=g), vec, torch.ones(B, N, 1), mask)

    return Graph(nodes(), nodes(), nodes(), {"obj->obj": None})


def test_rollout_flattens_time_major_and_minibatches_cover_once():
    roll = Rollout()
    T, B = 4, 3
    for t in range(T):
        obs = _graph(B, 5, 2, seed=t)
        f = torch.full((B,), float(t))
        roll.add(obs, torch.zeros(B, 1, 2, 2), f, torch.zeros(B, 1, 2, 2), torch.ones(B, 1, 2, 2),
                 f, torch.ones(B), torch.zeros(B, dtype=torch.bool))
    batch = roll.finish(torch.zeros(B), 0.99, 0.95)
    assert batch.size == T * B and batch.obs.batch_size == T * B
    assert torch.equal(batch.values, torch.arange(T).repeat_interleave(B).float())
    indices = batch.minibatch_indices(4, torch.Generator().manual_seed(0))
    seen = torch.cat([batch.index(i).values for i in indices])
    assert torch.equal(seen.sort().values, batch.values.sort().values)
    with pytest.raises(ValueError, match="minibatch_size"):
        next(batch.minibatch_indices(100, torch.Generator()))


def test_normalizer_is_the_rms_over_real_nodes_of_all_batches():
    norm = VecNormalizer({"obj": 2, "act": 2, "critic": 2}, floor=1e-3)
    graphs = [_graph(4, 6, 2, seed=s, scale=3.0) for s in range(3)]
    for g in graphs:
        norm.update(g)
    for name in ("obj", "act", "critic"):
        vecs = torch.cat([getattr(g, name).vec[getattr(g, name).mask] for g in graphs])  # [n, V, 3]
        rms = vecs.double().pow(2).sum(-1).mean(0).sqrt()
        torch.testing.assert_close(norm.scales(name), (1 / rms).float())
    out = norm(graphs[0])
    assert torch.equal(out.obj.pos, graphs[0].obj.pos)  # geometry untouched


def test_normalizer_floor_and_rotation_equivariance():
    norm = VecNormalizer({"obj": 2, "act": 2, "critic": 2}, floor=0.5)
    g = _graph(3, 5, 2, seed=1, scale=0.01)
    norm.update(g)
    assert torch.allclose(norm.scales("obj"), torch.full((2,), 2.0))
    norm = VecNormalizer({"obj": 2, "act": 2, "critic": 2}, floor=1e-3)
    norm.update(g)
    a = 0.7
    R = torch.tensor([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1.0]])
    rot = g.replace(obj=NodeSet(g.obj.pos, g.obj.vec @ R.T, g.obj.scalar, g.obj.mask))
    norm_rot = VecNormalizer({"obj": 2, "act": 2, "critic": 2}, floor=1e-3)
    norm_rot.update(rot)
    torch.testing.assert_close(norm_rot.scales("obj"), norm.scales("obj"))
    torch.testing.assert_close(norm_rot(rot).obj.vec, norm(g).obj.vec @ R.T)


def test_normalizer_noise_only_on_real_nodes_and_state_dict_roundtrip():
    norm = VecNormalizer({"obj": 2, "act": 2, "critic": 2})
    g = _graph(3, 5, 2, seed=2)
    norm.update(g)
    noisy = norm(g, noise_std=0.01, generator=torch.Generator().manual_seed(0))
    diff = noisy.obj.vec - norm(g).obj.vec
    assert diff[~g.obj.mask].abs().max() == 0 and 0.005 < diff[g.obj.mask].std() < 0.02
    other = VecNormalizer({"obj": 2, "act": 2, "critic": 2})
    other.load_state_dict(norm.state_dict())
    torch.testing.assert_close(other(g).act.vec, norm(g).act.vec)
