"""Train DDPG / SAC / TQC with in-graph HER from a checkout: ``python train.py <args>`` is
``mjx-push train <args>`` (agents/train.py), for a working tree used without installing it.

    python train.py algo=sac
    python train.py algo=tqc preset=cpu_smoke
    python train.py -m algo=ddpg,sac,tqc seed=0,1,2
    python train.py resume=runs/<run dir>      # continue from its last checkpoint
"""

if __name__ == "__main__":
    import sys

    from agents.__main__ import main

    sys.exit(main(["train", *sys.argv[1:]]))
