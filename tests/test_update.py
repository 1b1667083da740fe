"""The two update orders (agents.algos.update): the fused step equals the same maths written as three separate
gradient steps of the step's starting parameters (Brax's SAC order), and its row-masked critic layer
(networks.Dense's grad_rows) gives the weight gradients of its first rows and every row's input gradient."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest
from conftest import jit_quick
from test_agents import SPEC, make_batch, tiny_cfg

from agents.algos import common, ddpg, make_agent, sac, tqc
from agents.algos import update as upd
from agents.algos.networks import Dense, dense_rows

MODULES = {"ddpg": ddpg, "sac": sac, "tqc": tqc}


def test_row_masked_dense_learns_from_its_first_rows_and_passes_every_row_back():
    k = jax.random.split(jax.random.PRNGKey(0), 4)
    x = jax.random.normal(k[0], (2, 6, 5))  # (a leading axis, rows, features)
    kernel, bias = jax.random.normal(k[1], (5, 3)), jax.random.normal(k[2], (3,))
    w = jax.random.normal(k[3], (2, 6, 3))  # a weight per output: the loss is linear in the layer's output

    def plain(x, kernel, bias):
        return jnp.sum(w * (x @ kernel + bias))

    def masked(x, kernel, bias):
        return jnp.sum(w * dense_rows(x, kernel, bias, 4))

    gx, gk, gb = jax.grad(masked, argnums=(0, 1, 2))(x, kernel, bias)
    px = jax.grad(plain)(x, kernel, bias)
    rk, rb = jax.grad(lambda k_, b_: jnp.sum(w[:, :4] * (x[:, :4] @ k_ + b_)), argnums=(0, 1))(kernel, bias)
    np.testing.assert_allclose(gx, px, rtol=1e-5, atol=1e-6)  # every row's input gradient
    np.testing.assert_allclose(gk, rk, rtol=1e-5, atol=1e-6)  # the weights' of rows 0..3 only
    np.testing.assert_allclose(gb, rb, rtol=1e-5, atol=1e-6)
    assert not np.allclose(gk, jax.grad(plain, argnums=1)(x, kernel, bias), atol=1e-3)
    # the layer holds nn.Dense's parameters: the same names, shapes and initial values
    import flax.linen as nn

    ours = Dense(3).init(jax.random.PRNGKey(1), x)
    theirs = nn.Dense(3).init(jax.random.PRNGKey(1), x)
    assert jax.tree.structure(ours) == jax.tree.structure(theirs)
    assert all(np.array_equal(a, b) for a, b in zip(jax.tree.leaves(ours), jax.tree.leaves(theirs)))


def _three_steps(alg, state, batch, key, cfg):
    """Brax's order written plainly: the critic, actor and alpha steps, each its own value_and_grad, all of the
    step's starting parameters (the actor against the critic before this step's update)."""
    target_key, actor_key = jax.random.split(key)
    actor, critic = alg.networks(cfg, state.spec)
    stats, obs, next_obs = common.preprocess(state, batch, cfg)
    alpha = jnp.exp(state.log_alpha) if alg.entropy else None
    next_action, next_log_prob = alg.next_action(state, actor, next_obs, target_key)
    next_out = critic.apply(state.target_critic_params, next_obs, next_action)
    target = alg.target(state, next_out, next_log_prob, batch.reward, batch.discount)
    c_loss, c_grads = jax.value_and_grad(
        lambda p: alg.critic_loss(alg.critic_values(critic.apply(p, obs, batch.action)), target)
    )(state.critic_params)

    def a_loss_fn(p):
        action, log_prob = alg.pi_action(actor, p, obs, actor_key)
        return alg.pi_loss(critic.apply(state.critic_params, obs, action), log_prob, alpha), log_prob

    (a_loss, log_prob), a_grads = jax.value_and_grad(a_loss_fn, has_aux=True)(state.actor_params)
    critic_p, critic_o = common.apply_gradients(state.critic_params, state.critic_opt_state, c_grads)
    actor_p, actor_o = common.apply_gradients(state.actor_params, state.actor_opt_state, a_grads)
    al = upd.alpha_step(alg, state, log_prob, cfg, None)
    metrics = dict(
        critic_loss=c_loss,
        actor_loss=a_loss,
        q_mean=jnp.mean(alg.critic_values(critic.apply(state.critic_params, obs, batch.action))),
        target_mean=jnp.mean(target),
        critic_grad_norm=optax.tree.norm(c_grads),
        actor_grad_norm=optax.tree.norm(a_grads),
    )
    return upd.finish(alg, state, cfg, stats, (critic_p, critic_o), (actor_p, actor_o), al, metrics, alpha, log_prob)


@pytest.mark.parametrize("algo", ["ddpg", "sac", "tqc"])
def test_fused_update_is_the_three_steps_of_the_starting_parameters(algo):
    cfg = tiny_cfg(algo, update="fused")
    alg = MODULES[algo].algorithm(cfg)
    agent = make_agent(cfg)
    state = jit_quick(lambda k: agent.init(k, SPEC))(jax.random.PRNGKey(0))
    key = jax.random.PRNGKey(3)
    for i in range(3):  # a few steps, so the critic has moved away from its initial values
        batch = make_batch(i)
        fused, mf = jit_quick(agent.update)(state, batch, key)
        ref, mr = jit_quick(lambda s, b, k: _three_steps(alg, s, b, k, cfg))(state, batch, key)
        for name in ("actor_params", "critic_params", "target_critic_params", "log_alpha", "normalizer"):
            for a, b in zip(jax.tree.leaves(getattr(fused, name)), jax.tree.leaves(getattr(ref, name))):
                np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=2e-5, atol=2e-6, err_msg=name)
        for k in mf:
            np.testing.assert_allclose(mf[k], mr[k], rtol=2e-5, atol=2e-6, err_msg=k)
        state, key = fused, jax.random.fold_in(key, i)
    # and it is not the sequential order: the actor there learns against the critic this step updated
    seq = make_agent(dataclasses.replace(cfg, update="sequential"))
    s_seq, m_seq = jit_quick(seq.update)(state, make_batch(9), key)
    s_fus, m_fus = jit_quick(agent.update)(state, make_batch(9), key)
    for a, b in zip(jax.tree.leaves(s_seq.critic_params), jax.tree.leaves(s_fus.critic_params)):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)  # the same critic step ...
    np.testing.assert_allclose(m_seq["critic_loss"], m_fus["critic_loss"], rtol=1e-5)
    assert abs(float(m_seq["actor_loss"]) - float(m_fus["actor_loss"])) > 1e-4  # ... against another critic
