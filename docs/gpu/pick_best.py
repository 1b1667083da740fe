"""Print the fastest SAC 5-seed variant of agents.profile_update's JSON lines: 'UNROLL XLA_FLAGS'."""
import json
import sys

rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
rows = [r for r in rows if r["algo"] == "sac" and r["num_seeds"] == 5 and r.get("search_method") == "scan_unrolled"]
best = max(rows, key=lambda r: r["grad_steps_per_s"])
print(best["unroll"], best["xla_flags"] if "command_buffer" in best["xla_flags"] else "")
