# CUDA MPS for the GPU scripts that run several training programs on one card, sourced by them:
#   source scripts/gpu/mps.sh; mps_start; ...; mps_stop
# mps_start starts the MPS control daemon (the programs started after it share the card's SMs at once); where there is
# none, or it does not start, the programs are time-sliced, and it says so. mps_stop ends the daemon.
mps_start() {
  if command -v nvidia-cuda-mps-control >/dev/null; then
    export CUDA_MPS_PIPE_DIRECTORY=/tmp/mps_pipe CUDA_MPS_LOG_DIRECTORY=/tmp/mps_log
    mkdir -p "$CUDA_MPS_PIPE_DIRECTORY" "$CUDA_MPS_LOG_DIRECTORY"
    nvidia-cuda-mps-control -d || echo "mps: the daemon did not start (time-sliced)"
  else
    echo "mps: nvidia-cuda-mps-control not found (time-sliced)"
  fi
}

mps_stop() {
  command -v nvidia-cuda-mps-control >/dev/null && echo quit | nvidia-cuda-mps-control
  unset CUDA_MPS_PIPE_DIRECTORY CUDA_MPS_LOG_DIRECTORY
}
