"""The envs in other libraries' APIs: Gymnasium (``gym_env``, ids in ``registration``), Stable-Baselines3
(``sb3``) and Brax (``brax_env``); docs/INTEROP.md."""
