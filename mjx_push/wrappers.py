"""Batching: vmap a single-instance env over ``num_envs`` slots, with auto-reset."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from mjx_push.types import EnvState


def select_slots(mask, a, b):
    """Select per slot: mask (N,) broadcast over each leaf's trailing dims."""
    return jax.tree.map(lambda x, y: jnp.where(mask.reshape(mask.shape + (1,) * (x.ndim - 1)), x, y), a, b)


class VecEnv:
    """``num_envs`` copies of ``env`` stepped together. ``step`` resets each slot whose episode ended from the
    slot's own key (no two restart at the same cube and goal); ``info["final_obs"]`` is the observation the
    step reached, and reward, terminated, truncated and is_success describe the step taken."""

    def __init__(self, env, num_envs: int):
        if not (isinstance(num_envs, int) and num_envs >= 1):
            raise ValueError(f"num_envs={num_envs!r} is not allowed; it must be an integer >= 1")
        self.env = env
        self.num_envs = num_envs
        self.observation_size = env.observation_size
        self.goal_size = env.goal_size
        self.action_size = env.action_size
        self.episode_length = env.episode_length
        self.cfg = getattr(env, "cfg", None)  # the env config, where the env has one

    def reset(self, key: jax.Array) -> EnvState:
        state = jax.vmap(self.env.reset)(jax.random.split(key, self.num_envs))
        return state.replace(info={**state.info, "final_obs": state.obs})

    def step(self, state: EnvState, action: jax.Array, riders=None, merge: bool = True):
        """The slots after ``action`` (N, A). ``riders``: (states (M, ...), actions (M, A)) of other episodes of the
        single env, stepped with the slots and returned as they come out of ``env.step``, not reset: then ``(slots,
        riders' next states)``. ``merge``: in one batch of N + M envs (one physics call, where the engine costs
        about the same for more envs); else in a vmap of their own, which leaves the slots' arithmetic as it is
        without riders (XLA's CPU code can round differently for another batch size)."""
        self._check(action)
        if riders is None:
            return self._reset_finished(jax.vmap(self.env.step)(_raw(state), action))
        r_state, r_action = riders
        if not merge:
            return self._reset_finished(jax.vmap(self.env.step)(_raw(state), action)), jax.vmap(self.env.step)(
                r_state, r_action
            )
        both = jax.tree.map(lambda a, b: jnp.concatenate([a, b]), _raw(state), r_state)
        out = jax.vmap(self.env.step)(both, jnp.concatenate([action, r_action]))
        n = self.num_envs
        return self._reset_finished(jax.tree.map(lambda x: x[:n], out)), jax.tree.map(lambda x: x[n:], out)

    def _check(self, action: jax.Array) -> None:
        if action.shape != (self.num_envs, self.action_size):
            raise ValueError(
                f"action has shape {action.shape}; expected (num_envs, action_size) = "
                f"({self.num_envs}, {self.action_size})"
            )

    def _reset_finished(self, stepped: EnvState) -> EnvState:
        done = stepped.terminated | stepped.truncated
        keys = jax.vmap(jax.random.split)(stepped.key)  # (N, 2, ...)
        fresh = jax.vmap(self.env.reset)(keys[:, 1])
        fresh = fresh.replace(
            reward=stepped.reward,
            terminated=stepped.terminated,
            truncated=stepped.truncated,
            info={**fresh.info, **{k: stepped.info[k] for k in ("is_success", "nonfinite")}},
            metrics=stepped.metrics,
        )
        stepped = stepped.replace(key=keys[:, 0])
        out = select_slots(done, fresh, stepped)
        return out.replace(info={**out.info, "final_obs": stepped.obs})


def _raw(state: EnvState) -> EnvState:
    """A slot state as the single env made it (without the wrapper's ``final_obs``)."""
    return state.replace(info={k: v for k, v in state.info.items() if k != "final_obs"})
