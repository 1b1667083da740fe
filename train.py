"""``python train.py <args>`` is ``mjx-push train <args>`` (agents/train.py), for a checkout used uninstalled."""

if __name__ == "__main__":
    import sys

    from agents.__main__ import main

    sys.exit(main(["train", *sys.argv[1:]]))
