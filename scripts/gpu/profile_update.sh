#!/usr/bin/env bash
# Reproduces docs/BENCHMARKS.md "Update-step profile (GPU)": python3 -m agents benchmark update (mjx-push benchmark update) for the
# replay row search as a device loop vs unrolled (the default), train.update_unroll 1/4/16, 5 and 20
# vmapped seeds, TQC and DDPG, and XLA command buffers that include WHILE/CONDITIONAL.
# A table on stdout and $OUT/profile.jsonl.
set -u
export PYTHONUNBUFFERED=1
OUT=${OUT:-/tmp/out}; mkdir -p $OUT; J=$OUT/profile.jsonl
P="python3 -m agents benchmark update --steps 512 --json $J"
echo "== before: replay row search as a device loop (jnp.searchsorted method=scan)"
timeout 60 $P --algos sac --seeds 5 --unroll 1 --trace --search-method scan --label before
echo "== now: unrolled row search"
timeout 120 $P --algos sac --seeds 5 --unroll 1 4 16 --trace
timeout 90 $P --algos sac --seeds 20 --unroll 1 4 --label seeds
timeout 90 $P --algos tqc ddpg --seeds 5 --unroll 4 --label algos
echo "== command buffers incl. WHILE, CONDITIONAL"
XLA_FLAGS=--xla_gpu_enable_command_buffer=FUSION,CUBLAS,CUBLASLT,CUSTOM_CALL,CUDNN,CONDITIONAL,WHILE \
  timeout 90 $P --algos sac --seeds 5 --unroll 1 4 --trace --label cb_while
true
