"""Why MJX's per-env results depend on the batch (docs/ENV.md, "Batch size and float rounding").

    python scripts/cpu/batch_sensitivity.py

Steps copies of one FrankaPush state in batches of 1, 2, 4 and 8 with the same action. The copies
in one batch stay identical; batches of other sizes differ from the batch of one, because XLA
rounds float32 differently for other shapes. A batch of one whose first joint angle is moved by
1e-7 rad differs from it by as much. The difference is in the arm's joint angles only, the
self-motion of the 7-joint arm that the 6-DOF weld to the mocap target leaves free; the cube pose
and the policy's observation agree to float32 rounding.
"""

import jax
import jax.numpy as jnp
import numpy as np

import mjx_push

env = mjx_push.make_env(mjx_push.EnvConfig(task="push"))
state = jax.jit(env.reset)(jax.random.PRNGKey(0))
action = jnp.full((env.action_size,), 0.4)
step = jax.jit(jax.vmap(lambda s: env.step(s, action)))


def batch(s, n):
    return jax.tree.map(lambda x: jnp.stack([x] * n), s)


GROUPS = {"arm joints (rad)": slice(0, 7), "cube pose": slice(7, 14)}  # push qpos: 7 arm joints, cube free joint


def after(s, n_steps=5):
    """Per control step: qpos (batch, steps, nq) and the policy's observation (batch, steps, O)."""
    qs, obs = [], []
    for _ in range(n_steps):
        s = step(s)
        qs.append(np.asarray(s.data.qpos))
        obs.append(np.asarray(s.obs["observation"]))
    return np.stack(qs, 1), np.stack(obs, 1)


def row(name, q, o):
    d = {g: np.abs(q[0, :, sl] - ref_q[0, :, sl]).max(-1) for g, sl in GROUPS.items()}
    do = np.abs(o[0] - ref_o[0]).max(-1)
    cells = " | ".join(f"{d[g][0]:.1e} / {d[g][-1]:.1e}" for g in GROUPS)
    print(f"| {name} | {cells} | {do[0]:.1e} / {do[-1]:.1e} |")


ref_q, ref_o = after(batch(state, 1))
print("max abs difference from the batch of one, after 1 / 5 control steps")
print("| run | " + " | ".join(GROUPS) + " | observation |")
print("| --- |" + " --- |" * (len(GROUPS) + 1))
for n in (2, 4, 8):
    q, o = after(batch(state, n))
    assert np.array_equal(q, np.broadcast_to(q[:1], q.shape)), "copies in one batch differ"
    row(f"batch of {n} (its copies identical)", q, o)
for eps in (1e-7, 1e-6):
    moved = state.replace(data=state.data.replace(qpos=state.data.qpos.at[0].add(eps)))
    row(f"batch of one, qpos[0] + {eps:.0e} rad", *after(batch(moved, 1)))
