"""GPU kernel statistics of one call, from a jax.profiler trace (for the benchmarks; not a test)."""

from __future__ import annotations

import collections
import glob
import os
import tempfile
import time

import jax


def kernel_stats(trace_dir: str, wall_s: float, top: int = 8):
    """Kernel count, kernel time and busy fraction on the first GPU from a trace; None without GPU kernels."""
    from jax.profiler import ProfileData

    files = glob.glob(os.path.join(trace_dir, "**", "*.xplane.pb"), recursive=True)
    if not files:
        return None
    pd = ProfileData.from_file(files[0])
    events = []
    for plane in pd.planes:
        if not plane.name.startswith("/device:GPU:0"):
            continue
        for line in plane.lines:
            if line.name.startswith("Stream"):
                events += [(e.name, e.start_ns, e.duration_ns) for e in line.events]
    if not events:
        return None
    events.sort(key=lambda e: e[1])
    busy, end = 0.0, -1.0
    for _, s, d in events:  # union of the kernel intervals
        e = s + d
        if e > end:
            busy += e - max(s, end)
            end = e
    by_name, count = collections.Counter(), collections.Counter()
    for n, _, d in events:
        by_name[n] += d
        count[n] += 1
    return {
        "kernels": len(events),
        "kernel_s": sum(e[2] for e in events) * 1e-9,
        "busy_s": busy * 1e-9,
        "busy_fraction": busy * 1e-9 / wall_s,
        "top": [(n[:80], round(t * 1e-6, 3)) for n, t in by_name.most_common(top)],
        "top_counts": [count[n] for n, _ in by_name.most_common(top)],
    }


def traced(f, *args, top: int = 8):
    """Runs ``f(*args)`` once under the profiler: (its output, kernel_stats or None, the trace dir)."""
    d = tempfile.mkdtemp(prefix="mjx_push_trace_")
    with jax.profiler.trace(d):
        t = time.perf_counter()
        out = f(*args)
        jax.block_until_ready(out)
        wall = time.perf_counter() - t
    return out, kernel_stats(d, wall, top), d
