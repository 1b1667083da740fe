"""Agents: losses against hand-worked numbers, normalizer, keys, jit/vmap, a tiny learning check."""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import jit_quick

from agents.algos import Spec, Transition, common, ddpg, make_agent, normalizer, sac, tqc
from agents.algos.common import target_entropy
from agents.algos.networks import sample_tanh_gaussian, tanh_gaussian_log_prob
from agents.config import AgentConfig

ALGOS = ("ddpg", "sac", "tqc")
SPEC = Spec(obs_size=6, action_size=2)
B = 32


def tiny_cfg(algo: str, **kw) -> AgentConfig:
    base = dict(algo=algo, hidden_sizes=(8, 8), n_quantiles=5, top_quantiles_to_drop=1, gamma=0.5)
    base.update(kw)
    return AgentConfig(**base)


def make_batch(seed: int = 0, discount=None) -> Transition:
    k = jax.random.split(jax.random.key(seed), 5)
    obs = 3.0 + 2.0 * jax.random.normal(k[0], (B, SPEC.obs_size))
    return Transition(
        obs=obs,
        action=jax.random.uniform(k[1], (B, SPEC.action_size), minval=-1.0, maxval=1.0),
        reward=-jnp.asarray(jax.random.bernoulli(k[2], 0.7, (B,)), jnp.float32),
        next_obs=obs + 0.1 * jax.random.normal(k[3], (B, SPEC.obs_size)),
        discount=(
            jnp.asarray(jax.random.bernoulli(k[4], 0.5, (B,)), jnp.float32)
            if discount is None
            else jnp.full((B,), discount, jnp.float32)
        ),
    )


class Compiled:
    """One agent with a jitted update whose traces are counted."""

    def __init__(self, algo):
        self.cfg = tiny_cfg(algo)
        self.agent = make_agent(self.cfg)
        self.traces = 0

        def counted_update(state, batch, key):
            self.traces += 1
            return self.agent.update(state, batch, key)

        self.update = jit_quick(counted_update)
        self.act = jit_quick(self.agent.act)
        self.init = jit_quick(lambda k: self.agent.init(k, SPEC))
        self.state0 = self.init(jax.random.key(0))


@pytest.fixture(scope="module", params=ALGOS)
def compiled(request):
    return Compiled(request.param)


# ----------------------------------------------------------------------------- losses by hand


def test_ddpg_losses_hand_worked():
    y = ddpg.critic_target(jnp.array([-1.0, 0.0]), jnp.array([1.0, 0.0]), jnp.array([-2.0, 5.0]), 0.9)
    np.testing.assert_allclose(y, [-2.8, 0.0], rtol=1e-6)  # -1 + 0.9 * -2;  0 + 0 (terminal)
    np.testing.assert_allclose(ddpg.critic_loss(jnp.array([-3.0, 1.0]), y), (0.2**2 + 1.0) / 2, rtol=1e-6)
    np.testing.assert_allclose(ddpg.actor_loss(jnp.array([1.0, 3.0])), -2.0)


def test_sac_losses_hand_worked():
    next_q = jnp.array([[-2.0, 1.0], [-3.0, 2.0]])  # (N=2, B=2): min = [-3, 1]
    logp, r = jnp.array([0.5, -1.0]), jnp.array([-1.0, 0.0])
    y = sac.critic_target(r, jnp.array([1.0, 1.0]), next_q, logp, 0.2, 0.9)
    np.testing.assert_allclose(y, [-1 + 0.9 * (-3 - 0.1), 0.9 * (1 + 0.2)], rtol=1e-6)  # [-3.79, 1.08]
    y0 = sac.critic_target(r, jnp.array([0.0, 1.0]), next_q, logp, 0.2, 0.9)
    np.testing.assert_allclose(y0, [-1.0, 1.08], rtol=1e-6)
    # critic 1 errors (-1, 0) -> 0.5; critic 2 errors (0, 0) -> 0; summed over critics
    q = jnp.array([[0.0, 1.0], [1.0, 1.0]])
    np.testing.assert_allclose(sac.critic_loss(q, jnp.array([1.0, 1.0])), 0.5)
    # min Q = [1, 3]; 0.5*1 - 1 = -0.5; 0.5*-1 - 3 = -3.5; mean -2
    np.testing.assert_allclose(sac.actor_loss(jnp.array([[1.0, 4.0], [2.0, 3.0]]), jnp.array([1.0, -1.0]), 0.5), -2.0)
    # -0.3 * mean([-1, -3] + -2) = -0.3 * -4 = 1.2; d/dlog_alpha = 4
    logp2 = jnp.array([-1.0, -3.0])
    loss, grad = jax.value_and_grad(common.alpha_loss)(jnp.float32(0.3), logp2, -2.0)
    np.testing.assert_allclose([loss, grad], [1.2, 4.0], rtol=1e-6)
    # the log-prob gets no gradient from the alpha loss
    np.testing.assert_allclose(jax.grad(common.alpha_loss, argnums=1)(jnp.float32(0.3), logp2, -2.0), 0.0)


def test_tqc_truncation_sorts_pools_and_drops_top_per_critic():
    q = jnp.array([[[3.0, 1.0, 2.0], [6.0, 4.0, 5.0]], [[0.0, 10.0, 5.0], [7.0, -1.0, 2.0]]])  # (B=2, N=2, M=3)
    atoms = tqc.truncated_target_atoms(q, 1)  # drop 1 per critic -> 2 atoms of 6
    np.testing.assert_array_equal(atoms, [[1, 2, 3, 4], [-1, 0, 2, 5]])
    np.testing.assert_array_equal(tqc.truncated_target_atoms(q, 0), [[1, 2, 3, 4, 5, 6], [-1, 0, 2, 5, 7, 10]])
    y = tqc.critic_target(jnp.array([-1.0, 0.0]), jnp.array([1.0, 0.0]), atoms, jnp.array([0.5, 3.0]), 0.2, 0.9)
    np.testing.assert_allclose(y[0], -1 + 0.9 * (np.array([1, 2, 3, 4]) - 0.1), rtol=1e-6)
    np.testing.assert_array_equal(y[1], [0.0, 0.0, 0.0, 0.0])  # terminal: y = r


def _np_quantile_huber(pred, target, kappa):
    bsz, n, m = pred.shape
    total = 0.0
    for b in range(bsz):
        for i in range(n):
            for j in range(m):
                tau = (2 * j + 1) / (2 * m)
                for y in target[b]:
                    u = y - pred[b, i, j]
                    h = 0.5 * u * u if abs(u) <= kappa else kappa * (abs(u) - 0.5 * kappa)
                    total += abs(tau - (1.0 if u < 0 else 0.0)) * h / kappa
    return total / (bsz * n * m * target.shape[1])


def test_quantile_huber_loss_hand_worked_and_numpy_reference():
    # M=2, tau=(0.25, 0.75); pred (0, 1), one target 0.5: each term 0.25 * 0.125, mean 0.03125
    pred = jnp.array([[[0.0, 1.0]]])
    np.testing.assert_allclose(tqc.quantile_huber_loss(pred, jnp.array([[0.5]]), 1.0), 0.03125, rtol=1e-6)
    # linear region: u = +-3, tau = 0.5: 0.5 * (3 - 0.5) = 1.25; kappa 2: 0.5 * 2 * (3 - 1) / 2 = 1.0
    p1 = jnp.zeros((1, 1, 1))
    np.testing.assert_allclose(tqc.quantile_huber_loss(p1, jnp.array([[3.0]]), 1.0), 1.25, rtol=1e-6)
    np.testing.assert_allclose(tqc.quantile_huber_loss(p1, jnp.array([[-3.0]]), 1.0), 1.25, rtol=1e-6)
    np.testing.assert_allclose(tqc.quantile_huber_loss(p1, jnp.array([[3.0]]), 2.0), 1.0, rtol=1e-6)
    rng = np.random.default_rng(0)
    p, t = rng.normal(size=(3, 2, 4)) * 2, rng.normal(size=(3, 6)) * 2
    for kappa in (1.0, 0.7):
        np.testing.assert_allclose(
            tqc.quantile_huber_loss(jnp.asarray(p, jnp.float32), jnp.asarray(t, jnp.float32), kappa),
            _np_quantile_huber(p, t, kappa),
            rtol=1e-5,
        )
    # all |u| > kappa: d loss / d pred = -(1/K) sum_i |tau - 1{u_i < 0}| sign(u_i) = -(0.5 * (-1 + 1 + 1)) / 3
    g = jax.grad(lambda x: tqc.quantile_huber_loss(x, jnp.array([[-5.0, 5.0, 6.0]]), 1.0))(p1)
    np.testing.assert_allclose(g, [[[-(0.5 * 2 - 0.5 * 1) / 3]]], rtol=1e-6)


def test_tqc_actor_loss_uses_all_quantiles():
    quantiles = jnp.array([[[1.0, 2.0], [3.0, 6.0]]])  # mean over N*M = 3
    np.testing.assert_allclose(tqc.actor_loss(quantiles, jnp.array([1.0]), 0.5), 0.5 - 3.0)


def test_tanh_gaussian_log_prob_matches_numpy_and_is_stable():
    rng = np.random.default_rng(1)
    u, mean = rng.normal(size=(5, 3)) * 2, rng.normal(size=(5, 3))
    log_std = rng.uniform(-1.5, 0.5, size=(5, 3))
    std = np.exp(log_std)
    ref = np.sum(
        -0.5 * ((u - mean) / std) ** 2 - np.log(std) - 0.5 * np.log(2 * np.pi) - np.log(1 - np.tanh(u) ** 2), axis=-1
    )
    got = tanh_gaussian_log_prob(*(jnp.asarray(a, jnp.float32) for a in (u, mean, log_std)))
    np.testing.assert_allclose(got, ref, rtol=1e-5, atol=1e-5)
    # |u| = 30: 1 - tanh^2 underflows in float32; the stable form gives log 4 - 2|u|
    big = tanh_gaussian_log_prob(jnp.array([[30.0], [-30.0]]), jnp.zeros((2, 1)), jnp.zeros((2, 1)))
    np.testing.assert_allclose(big, -0.5 * 900 - 0.5 * np.log(2 * np.pi) - (np.log(4) - 60), rtol=1e-6)
    # sampling returns tanh(u) and the log-prob of that u
    a, logp = sample_tanh_gaussian(jax.random.key(0), jnp.asarray(mean, jnp.float32), jnp.asarray(log_std, jnp.float32))
    assert a.shape == (5, 3) and logp.shape == (5,) and bool(jnp.all(jnp.abs(a) <= 1))
    eps = jax.random.normal(jax.random.key(0), (5, 3))
    np.testing.assert_allclose(logp, tanh_gaussian_log_prob(mean + std * eps, mean, log_std), rtol=1e-5, atol=1e-5)


def test_polyak():
    target = {"a": jnp.array([1.0, 2.0]), "b": jnp.array([[0.0]])}
    online = {"a": jnp.array([3.0, 4.0]), "b": jnp.array([[10.0]])}
    out = common.polyak(target, online, 0.25)
    np.testing.assert_allclose(out["a"], [1.5, 2.5])
    np.testing.assert_allclose(out["b"], [[2.5]])


# ----------------------------------------------------------------------------- normalizer


def test_normalizer_matches_numpy_over_merged_batches():
    rng = np.random.default_rng(2)
    batches = [rng.normal(loc=5.0, scale=3.0, size=(n, 4)) for n in (7, 64, 1, 33)]
    batches[2][:] = 100.0  # an outlier batch of one
    st = normalizer.init(4)
    for x in batches:
        st = normalizer.update(st, jnp.asarray(x, jnp.float32))
    allx = np.concatenate(batches)
    np.testing.assert_allclose(st.mean, allx.mean(0), rtol=1e-5)
    np.testing.assert_allclose(st.var, allx.var(0), rtol=1e-4)
    assert float(st.count) == allx.shape[0]
    # leading axes are all samples
    st2 = normalizer.update(normalizer.init(4), jnp.asarray(allx[:64].reshape(8, 8, 4), jnp.float32))
    np.testing.assert_allclose(st2.mean, allx[:64].mean(0), rtol=1e-5)


def test_normalize_clips_and_floors_std():
    st = normalizer.update(normalizer.init(2), jnp.array([[1.0, 2.0], [1.0, 4.0]]))  # dim 0 constant
    out = normalizer.normalize(st, jnp.array([[1.02, 4.0], [1e4, 3.0]]), 5.0, eps=0.01, obs_clip=200.0)
    np.testing.assert_allclose(out, [[2.0, 1.0], [5.0, 0.0]], rtol=1e-4)  # 0.02/0.01; clipped to 5
    raw = normalizer.normalize(st, jnp.array([[1e4, 3.0]]), 1e9, eps=0.01, obs_clip=200.0)
    np.testing.assert_allclose(raw[0, 0], (200.0 - 1.0) / 0.01, rtol=1e-5)  # obs_clip before


def test_normalizer_count_cap_turns_into_fixed_weight():
    st = normalizer.init(1)
    for _ in range(3):
        st = normalizer.update(st, jnp.zeros((4, 1)), count_cap=10.0)
    assert float(st.count) == 10.0
    st = normalizer.update(st, jnp.full((4, 1), 14.0), count_cap=10.0)
    assert float(st.count) == 10.0
    np.testing.assert_allclose(st.mean, [4.0 / 14.0 * 14.0], rtol=1e-6)  # weight b / (cap + b)


# ----------------------------------------------------------------------------- agents


def test_act_shapes_bounds_and_keys(compiled):
    state, act = compiled.state0, compiled.act
    obs = make_batch().obs.reshape(4, 8, SPEC.obs_size)
    a1 = act(state, obs, jax.random.key(1), False)
    a2 = act(state, obs, jax.random.key(2), False)
    assert a1.shape == (4, 8, SPEC.action_size)
    assert bool(jnp.all(jnp.abs(a1) <= 1.0))
    assert not np.allclose(a1, a2)  # exploration depends on the key
    d1 = act(state, obs, jax.random.key(1), True)
    d2 = act(state, obs, jax.random.key(2), True)
    np.testing.assert_array_equal(d1, d2)  # deterministic ignores the key
    assert not np.allclose(a1, d1)


def test_update_compiles_once_and_key_matters(compiled):
    batch = make_batch()
    s1, m1 = compiled.update(compiled.state0, batch, jax.random.key(1))
    s1b, _ = compiled.update(compiled.state0, batch, jax.random.key(2))
    s2, m2 = compiled.update(s1, make_batch(1), jax.random.key(3))
    s3, _ = compiled.update(s2, batch, jax.random.key(4))
    assert compiled.traces == 1
    assert int(s3.step) == 3 and s3.step.dtype == jnp.int32
    assert set(m1) == set(common.METRIC_KEYS)
    assert all(v.shape == () and v.dtype == jnp.float32 and bool(jnp.isfinite(v)) for v in m2.values())
    same = jax.tree.all(jax.tree.map(lambda a, b: bool(jnp.array_equal(a, b)), s1.critic_params, s1b.critic_params))
    if compiled.cfg.algo == "ddpg":
        assert same  # DDPG's update draws no randomness
    else:
        assert not same  # the sampled next action / actor action depend on the key
    # the normalizer merged the batch obs first
    np.testing.assert_allclose(s1.normalizer.mean, batch.obs.mean(0), rtol=1e-5)
    assert float(s3.normalizer.count) == 3 * B


def test_discount_zero_and_one_targets(compiled):
    cfg, state = compiled.cfg, compiled.state0
    batch = make_batch()
    key = jax.random.key(5)
    nxt = common.normalize_input(normalizer.update(state.normalizer, batch.obs), batch.next_obs, cfg)
    zeros, ones = jnp.zeros(B), jnp.ones(B)
    alg = {"ddpg": ddpg, "sac": sac, "tqc": tqc}[cfg.algo].algorithm(cfg)
    actor, critic = alg.networks(cfg, SPEC)
    next_action, next_log_prob = alg.next_action(state, actor, nxt, key)  # the TD target's a'
    next_out = critic.apply(state.target_critic_params, nxt, next_action)
    y0 = alg.target(state, next_out, next_log_prob, batch.reward, zeros)
    y1 = alg.target(state, next_out, next_log_prob, batch.reward, ones)
    if cfg.algo == "ddpg":
        boot = critic.apply(state.target_critic_params, nxt, actor.apply(state.target_actor_params, nxt))[0]
    else:
        a, logp = sample_tanh_gaussian(key, *actor.apply(state.actor_params, nxt))
        q = critic.apply(state.target_critic_params, nxt, a)
        alpha = math.exp(float(state.log_alpha))
        if cfg.algo == "sac":
            boot = q.min(0) - alpha * logp  # eq. (10)
        else:  # eq. (13): the sorted pooled atoms minus the top drop*N
            pooled = np.sort(np.asarray(jnp.moveaxis(q, 0, 1)).reshape(B, -1), axis=-1)
            keep = pooled.shape[1] - cfg.top_quantiles_to_drop * cfg.n_critics
            boot = pooled[:, :keep] - alpha * np.asarray(logp)[:, None]
    r = batch.reward if y0.ndim == 1 else batch.reward[:, None] * np.ones_like(y0)
    np.testing.assert_array_equal(y0, r)  # terminal: y = r exactly
    np.testing.assert_allclose(y1, r + cfg.gamma * np.asarray(boot), rtol=1e-5, atol=1e-5)
    # and the update uses the same target: with discount 0 its target mean is the reward mean
    _, m = compiled.update(state, make_batch(discount=0.0), key)
    np.testing.assert_allclose(m["target_mean"], make_batch().reward.mean(), rtol=1e-6)


def test_vmap_over_seeds(compiled):
    if compiled.cfg.algo == "sac":
        pytest.skip("SAC shares the update skeleton with TQC (agents.algos.common); vmap compiles are slow on CPU")
    agent = compiled.agent
    keys = jax.random.split(jax.random.key(7), 3)
    states = jit_quick(jax.vmap(lambda k: agent.init(k, SPEC)))(keys)
    assert states.step.shape == (3,)
    leaf = max(jax.tree.leaves(states.actor_params), key=lambda x: x.ndim)  # a kernel
    assert leaf.shape[0] == 3 and not np.allclose(leaf[0], leaf[1])
    batch = make_batch()
    upd_keys = jax.random.split(jax.random.key(8), 3)
    new, metrics = jit_quick(jax.vmap(agent.update, in_axes=(0, None, 0)))(states, batch, upd_keys)
    assert metrics["critic_loss"].shape == (3,)
    single, m0 = compiled.update(jax.tree.map(lambda x: x[0], states), batch, upd_keys[0])
    np.testing.assert_allclose(metrics["critic_loss"][0], m0["critic_loss"], rtol=1e-4, atol=1e-6)
    for a, b in zip(jax.tree.leaves(new.critic_params), jax.tree.leaves(single.critic_params)):
        np.testing.assert_allclose(a[0], b, rtol=1e-4, atol=1e-6)


def test_critic_loss_decreases_on_fixed_batch(compiled):
    state, batch = compiled.state0, make_batch(3)
    losses = []
    for i in range(300):
        state, m = compiled.update(state, batch, jax.random.key(100 + i))
        losses.append(m["critic_loss"])
    losses = np.asarray(losses)
    assert np.all(np.isfinite(losses))
    assert losses[-20:].mean() < 0.5 * losses[:20].mean(), (losses[:5], losses[-5:])


def test_policy_delay_and_no_normalization():
    cfg = tiny_cfg("sac", policy_delay=2, normalize_obs=False)
    agent = make_agent(cfg)
    update = jit_quick(agent.update)
    s0 = jit_quick(lambda k: agent.init(k, SPEC))(jax.random.key(0))
    s1, _ = update(s0, make_batch(), jax.random.key(1))  # step 0: actor and alpha move
    s2, _ = update(s1, make_batch(), jax.random.key(2))  # step 1: only the critic moves
    changed = lambda a, b: not jax.tree.all(jax.tree.map(lambda x, y: bool(jnp.array_equal(x, y)), a, b))
    assert changed(s0.actor_params, s1.actor_params) and changed(s0.log_alpha, s1.log_alpha)
    assert not changed(s1.actor_params, s2.actor_params) and not changed(s1.log_alpha, s2.log_alpha)
    assert changed(s1.critic_params, s2.critic_params)
    assert float(s2.normalizer.count) == 0.0  # normalize_obs=False skips the statistics


# ----------------------------------------------------------------------------- config


@pytest.mark.parametrize(
    "field,value",
    [
        ("algo", "ppo"),
        ("hidden_sizes", ()),
        ("hidden_sizes", (8, 0)),
        ("gamma", 1.5),
        ("tau", 0.0),
        ("actor_lr", -1e-3),
        ("alpha_lr", 0.0),
        ("n_critics", 0),
        ("top_quantiles_to_drop", 25),
        ("policy_delay", 0),
        ("log_std_max", -30.0),
        ("max_grad_norm", 0.0),
        ("normalize_obs", "yes"),
        ("target_entropy", float("nan")),
        ("exploration_noise", -0.1),
        ("norm_eps", 0.0),
    ],
)
def test_bad_config_raises_naming_field(field, value):
    with pytest.raises(ValueError, match=f"agent.{field}="):
        AgentConfig(**{field: value})


def test_make_agent_unknown_algo_and_derived_values():
    cfg = AgentConfig()
    object.__setattr__(cfg, "algo", "ppo")  # bypass validation to reach make_agent's own check
    with pytest.raises(ValueError, match="agent.algo="):
        make_agent(cfg)
    assert AgentConfig(hidden_sizes=[4, 4]).hidden_sizes == (4, 4)
    with pytest.raises(ValueError, match=r"agent\.hidden_sizes=\[4, 0\] is not allowed"):  # as the user wrote it
        AgentConfig(hidden_sizes=[4, 0])
    cfg = AgentConfig(algo="sac")
    assert target_entropy(cfg, 3) == -3.0 and cfg.target_entropy is None
    assert target_entropy(dataclasses.replace(cfg, target_entropy=1.5), 3) == 1.5
