"""The shipped policies (policies/<name>/): each model card's MuJoCo C evaluation reproduces within
3 points with `mjx-push evaluate`'s code (same episodes, same seed)."""

import glob
import json
import os

import pytest
from conftest import ROOT

CARDS = sorted(glob.glob(os.path.join(ROOT, "policies", "*", "card.json")))


def test_every_shipped_policy_has_a_card_and_its_files():
    assert CARDS, "no policies/<name>/card.json"
    for card_path in CARDS:
        card = json.load(open(card_path))
        for key in ("task", "dynamics", "algorithm", "trained_by", "commit", "env_steps", "evaluations"):
            assert key in card, (card_path, key)
        for e in card["evaluations"]:
            assert e["episodes"] >= 100 and os.path.exists(os.path.join(os.path.dirname(card_path), e["file"]))


@pytest.mark.parametrize("card_path", CARDS, ids=[os.path.basename(os.path.dirname(c)) for c in CARDS])
def test_a_shipped_policy_reproduces_its_card(card_path):
    from agents.host.policy import resolve_policy
    from agents.tools.evaluate import evaluate_policy

    card = json.load(open(card_path))
    (e,) = [e for e in card["evaluations"] if e["file"].endswith(".msgpack") and e["backend"] == "mujoco"]
    env_cfg, env, loaded = resolve_policy(os.path.join(os.path.dirname(card_path), e["file"]), None)
    assert env_cfg.task == card["task"] and env.backend == "mujoco"  # the CPU's engine, as the card's row
    out = evaluate_policy(env, loaded.policy, e["episodes"], e["seed"])
    assert abs(out["success"] - e["success"]) <= 0.03, (out, e)
