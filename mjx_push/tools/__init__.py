"""The env's tools: fidelity (the report env's recorded transitions replayed), benchmark and step_profile (speed),
scripted (the pusher), gpu_trace (a traced call's GPU kernels)."""
