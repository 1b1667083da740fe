"""Where one MJX physics step of the push env spends its time, stage by stage:

    python -m mjx_push.tools.step_profile --batch 64 [--env.dynamics fast] [--repeats 20]

Each stage of ``mjx.step`` and each collision function jitted and vmapped alone over ``--batch`` envs mid-push,
and the whole step jitted as one. Uses MJX's internal modules: a profiling aid, not an API."""

from __future__ import annotations

import argparse
import time

import jax
import jax.numpy as jnp
import mujoco
from mujoco import mjx
from mujoco.mjx._src import collision_driver, constraint, forward, passive, sensor, smooth, solver

from mjx_push.tools.cli import add_env_options, env_config


def stages(m):
    """(name, Data -> Data) for each stage of ``mjx.step`` in order (implicitfast or Euler)."""
    integ = forward.implicit if m.opt.integrator == mjx.IntegratorType.IMPLICITFAST else forward.euler
    return [
        ("kinematics", lambda d: smooth.kinematics(m, d)),
        ("com_pos", lambda d: smooth.com_pos(m, d)),
        ("crb + factor_m", lambda d: smooth.factor_m(m, smooth.crb(m, d))),
        ("collision (all pairs)", lambda d: collision_driver.collision(m, d)),
        ("make_constraint", lambda d: constraint.make_constraint(m, d)),
        ("transmission + sensors", lambda d: sensor.sensor_pos(m, smooth.transmission(m, d))),
        ("com_vel + passive + rne", lambda d: smooth.rne(m, passive.passive(m, smooth.com_vel(m, d)))),
        ("actuation + acceleration", lambda d: forward.fwd_acceleration(m, forward.fwd_actuation(m, d))),
        ("constraint solve", lambda d: solver.solve(m, d)),
        ("integration", lambda d: integ(m, d)),
    ]


def collision_functions(m, d):
    """(name, Data -> arrays) for each collision function MJX runs on the model's contact groups."""
    out = []
    for key, contact in collision_driver._contact_groups(m, d).items():
        func = collision_driver._COLLISION_FUNC[key.types]
        types = "-".join(mujoco.mjtGeom(t).name.removeprefix("mjGEOM_").lower() for t in key.types)
        name = f"  collision {types} ({contact.geom.shape[0]} pair(s), condim {key.condim})"
        out.append((name, lambda d, f=func, k=key, g=contact.geom: f(m, d, k, g)))
    return out


def pushing_data(env, batch: int, key):
    """A batch of Data mid-push: the fingers driven onto the cube for 12 control steps."""
    state = jax.vmap(env.reset)(jax.random.split(key, batch))
    step = jax.jit(jax.vmap(env.step))
    for _ in range(12):
        ee, cube = state.obs["observation"][:, :3], state.obs["achieved_goal"]
        aim = cube + jnp.array([0.0, 0.0, -0.005]) - ee
        state = step(state, jnp.clip(aim / env.cfg.action_scale, -1.0, 1.0))
    return state.data


def time_fn(fn, data, repeats: int) -> float:
    """Best wall-clock of ``repeats`` calls, s (after one compile call)."""
    jax.block_until_ready(fn(data))
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(fn(data))
        best = min(best, time.perf_counter() - t)
    return best


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--batch", type=int, default=64, help="envs stepped together")
    p.add_argument("--repeats", type=int, default=20, help="timed calls per stage; the best is reported")
    add_env_options(p, ("dynamics", "timestep", "n_substeps", "solver_iterations", "ls_iterations"))
    args = p.parse_args(argv)
    from mjx_push.tasks.push import PushEnv

    env = PushEnv(env_config(args, task="push", backend="mjx"))
    m = mjx.put_model(env.mjx_model, impl="jax")
    data = pushing_data(env, args.batch, jax.random.PRNGKey(0))
    dev = jax.devices()[0]
    print(
        f"device: {dev.platform} {dev.device_kind}  jax {jax.__version__}  batch {args.batch}  "
        f"dynamics {env.dynamics.name}"
    )
    # each stage is timed on the data the stages before it produce, as in one mjx.step
    rows, d = [], data
    for name, fn in stages(m):
        f = jax.jit(jax.vmap(fn))
        rows.append((name, time_fn(f, d, args.repeats)))
        if name.startswith("collision"):
            for cname, cfn in collision_functions(m, jax.tree.map(lambda x: x[0], d)):
                rows.append((cname, time_fn(jax.jit(jax.vmap(cfn)), d, args.repeats)))
        d = f(d)
    whole = time_fn(jax.jit(jax.vmap(lambda d: mjx.step(m, d))), data, args.repeats)
    total = sum(t for n, t in rows if not n.startswith("  "))
    print()
    print("| stage | ms per physics step | share of the stages' sum |")
    print("| --- | --- | --- |")
    for name, t in rows:
        print(f"| {name} | {1e3 * t:.3f} | {100 * t / total:.0f} % |")
    print(f"| sum of the stages | {1e3 * total:.3f} | 100 % |")
    print(f"| mjx.step jitted whole | {1e3 * whole:.3f} | {100 * whole / total:.0f} % |")
    print(
        f"\n{env.n_substeps} physics steps per control step: {1e3 * whole * env.n_substeps:.1f} ms per control step "
        f"at batch {args.batch} ({args.batch / (whole * env.n_substeps):,.0f} control steps/s)"
    )


if __name__ == "__main__":
    main()
