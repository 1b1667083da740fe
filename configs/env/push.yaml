# @package env
# FrankaPush: push a 4 cm, 1 kg cube to a goal on the floor (the report's FrankaPushSparse-v0).
# Its settings, their defaults and units: mjx_push/config.py EnvConfig (`python train.py --cfg job`
# prints them), e.g. python train.py env.dynamics=fast env.n_substeps=8
task: push
