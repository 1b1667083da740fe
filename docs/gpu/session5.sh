#!/usr/bin/env bash
# GPU work planned for session 5 (2026-12-14), one part per 10-minute device call. Start each call
# with the wheel install of docs/BENCHMARKS.md (carry .whl) and DEADLINE=$(( $(date +%s) + 585 )).
#   bash docs/gpu/session5.sh perf   # issue 7: update profile (flat optimizer; 5 and 64 seeds), then
#                                    # docs/gpu/table2_mps.sh plain + mps in the time left
#   bash docs/gpu/session3.sh tasks  # issue 9: SAC gpu_fast on slide and pick_and_place
set -u
export PYTHONUNBUFFERED=1
OUT=${OUT:-/tmp/out}; mkdir -p $OUT
end=${DEADLINE:-$(( $(date +%s) + 560 ))}
case "${1:-}" in
  perf)
    P="python3 -m agents.profile_update --steps 512 --json $OUT/profile.jsonl --algos sac --unroll 4"
    timeout 70 $P --seeds 5 --label adam_per_array
    timeout 70 $P --seeds 5 --label adam_flat agent.flat_optimizer=true
    timeout 70 $P --seeds 64 --label adam_per_array_64
    timeout 70 $P --seeds 64 --label adam_flat_64 agent.flat_optimizer=true
    secs=$(( (end - $(date +%s) - 20) / 2 ))
    if [ $secs -gt 120 ]; then bash docs/gpu/table2_mps.sh $secs plain mps; else echo "mps: ${secs}s per mode is too little, skipped"; fi ;;
  *) echo "usage: $0 perf"; exit 2 ;;
esac
