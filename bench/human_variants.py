"""The default recipe on other people: demonstrations by keyboard humans unlike ours.

    python bench/human_variants.py                       # every variant, training seed 0 (about 4 min each)
    python bench/human_variants.py --variants hesitant wanderer --seeds 0 1 2
    python bench/human_variants.py --variants brake-tapper --kinds IL --episodes 300
    python bench/human_variants.py --no-train            # collect, compare, read with the shipped networks

The course's own human drives are kept aside, and our recipe is checked on them. Where our
simulated person is not that person (bench/human_statistics.py lists the rows still off),
the recipe must not depend on the difference. Each variant here is a different person: a
few of `carlo.drivers`' traits drawn from other ranges, each a way in which people are
known to differ, chosen in the direction in which the course's drives differ from ours or
towards the known failure modes of cloning (stopping, drifting). For each variant it
collects 400 successful drives per goal with `collect_data.py`'s rule (seed `--data-seed`),
prints the keyboard human's success rate and how many of bench/human_statistics.py's rows
land, then runs bench/human_recipe.py on those files (the default train commands, their
success over `--episodes` seeded episodes, and with `--intent` intent inference on the
variant's recorded drives; the simulated human that `--intent` also reads live is ours,
unchanged, so that line says how networks trained on another person read ours).

Before training it also reads the variant's recorded drives with the shipped Gaussian
policies (`--policy-dir`, default policies/), both rules, as `intent_inference.py
--demonstrations` does: that is how the course's drives are checked (networks trained on
our person reading another person's drives; the issue's bar is 0.90).
"""
from __future__ import annotations

import argparse
import contextlib
import os
import subprocess
import sys
import tempfile

BENCH = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(BENCH)
sys.path[:0] = [ROOT, BENCH]

import carlo.drivers as drivers  # noqa: E402
import human_statistics  # noqa: E402
from hri import intent  # noqa: E402
from carlo.collection import collect  # noqa: E402
from carlo.files import save_array  # noqa: E402
from hri.goal_policies import GoalPolicies  # noqa: E402

SCENARIO, GOALS, DRIVES = "intersection", ("left", "straight", "right"), 400
# name: (who this person is, the traits drawn from other ranges)
VARIANTS = {
    "wanderer": ("lets the car drift further in its lane before correcting (the course's "
                 "straight drives steer less: 0.09 presses per drive, ours 0.25)",
                 {"HUMAN_LANE_TOLERANCE": (1.2, 2.0)}),
    "brake-tapper": ("brakes earlier, in shorter taps (the course's left drives: more brake "
                     "presses; its right drives brake earlier)",
                     {"HUMAN_BRAKE_TAP": (0.15, 0.5), "HUMAN_BRAKE_FROM": (-30.0, -12.0)}),
    "hesitant": ("stops almost dead before the crossing in a quarter of the drives, three "
                 "times as often (the failure mode: a clone that stops)",
                 {"HUMAN_HESITATION": 0.25}),
    "slow": ("reacts in 0.3-0.6 s, not 0.2-0.4 s, and glances away twice as often",
             {"HUMAN_REACTION": (0.3, 0.6), "HUMAN_LAPSE_INTERVAL": 4.0}),
    "late-turner": ("looks closer into a turn, 0.2-0.4 of its radius ahead, not 0.3-0.55, so "
                    "left turns begin later (the course's onset: median 5.2 m before the "
                    "crossing, ours 6.5; the late start is what intent inference misreads)",
                    {"HUMAN_TURN_LOOK": (0.2, 0.4)}),
}
VARIANTS["slow-late-turner"] = ("the slow driver who also turns late: the two people intent "
                                "inference misreads most, in one",
                                {**VARIANTS["slow"][1], **VARIANTS["late-turner"][1]})


@contextlib.contextmanager
def person(traits: dict):
    """`carlo.drivers` with these trait ranges for the keyboard human, restored after."""
    unknown = [name for name in traits if not hasattr(drivers, name)]
    if unknown:  # setting a name the human never reads would change nothing, silently
        raise ValueError(f"carlo.drivers has no trait {', '.join(unknown)}")
    saved = {name: getattr(drivers, name) for name in traits}
    try:
        for name, value in traits.items():
            setattr(drivers, name, value)
        yield
    finally:
        for name, value in saved.items():
            setattr(drivers, name, value)


def collect_variant(traits: dict, data_dir: str, seed: int) -> dict:
    """400 successful drives per goal by the changed person into data_dir; the person's
    success rate per goal."""
    rates = {}
    with person(traits):
        for goal in GOALS:
            data, info = collect(SCENARIO, goal, DRIVES, seed, verbose=False, driver="human")
            save_array(os.path.join(data_dir, f"{SCENARIO}_{goal}.npy"), data)
            rates[goal] = DRIVES / info["seeds_tried"]
    return rates


def statistics_summary(data_dir: str) -> str:
    """bench/human_statistics.py's verdict on the files: how many rows land, which are off."""
    rows = human_statistics.drive_statistics(human_statistics.load_drives(data_dir))
    off = [f"    off: {row.statistic}, {row.goal}: {row.ours_text()} (course {row.course})"
           for row in rows if not row.ok]
    return "\n".join([f"   {sum(row.ok for row in rows)} of {len(rows)} rows within the course's spread"] + off)


def shipped_reading(data_dir: str, policies, name: str) -> str:
    """Intent inference on the variant's recorded drives with `policies` (a GoalPolicies,
    loaded from folder `name`), by each rule: accuracy, and per goal the drives read right."""
    data, drive, true_goals, files = intent.read_demonstrations(SCENARIO, data_dir)
    lines = []
    for rule in intent.RULES:
        result = intent.infer_demonstrations(SCENARIO, policies, data, drive, true_goals, files, rule)
        right = ", ".join(f"{goal} {int(((true_goals == g) & (result.predictions == g)).sum())}"
                          f" of {int((true_goals == g).sum())}" for g, goal in enumerate(GOALS))
        lines.append(f"   the networks in {name} read its drives ({rule}): "
                     f"Accuracy = {result.accuracy:.4f} ({right})")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", nargs="+", choices=list(VARIANTS), default=list(VARIANTS))
    parser.add_argument("--data-seed", type=int, default=0, help="collection seed (default 0)")
    parser.add_argument("--seeds", nargs="+", default=["0"], help="training seeds (default 0)")
    parser.add_argument("--kinds", nargs="+", help="policy kinds (default: every kind)")
    parser.add_argument("--episodes", default="1000", help="evaluation episodes (default 1000)")
    parser.add_argument("--intent", action="store_true", help="also read intent (bench/human_recipe.py --intent)")
    parser.add_argument("--policy-dir", default="policies",
                        help="the Gaussian policies that read each variant's drives (default: the shipped ones)")
    parser.add_argument("--no-train", action="store_true",
                        help="collect, compare and read only: skip bench/human_recipe.py")
    args = parser.parse_args(argv)
    shipped = GoalPolicies(SCENARIO, os.path.join(ROOT, args.policy_dir))
    for name in args.variants:
        who, traits = VARIANTS[name]
        print(f"\n== {name}: {who}\n   traits: {traits}", flush=True)
        with tempfile.TemporaryDirectory() as data_dir:
            rates = collect_variant(traits, data_dir, args.data_seed)
            print("   keyboard human success: " + ", ".join(f"{g} {r:.3f}" for g, r in rates.items()))
            print(statistics_summary(data_dir), flush=True)
            print(shipped_reading(data_dir, shipped, args.policy_dir), flush=True)
            if args.no_train:
                continue
            command = [sys.executable, os.path.join(ROOT, "bench", "human_recipe.py"), "--data-dir", data_dir,
                       "--seeds", *args.seeds, "--episodes", args.episodes]
            command += ["--kinds", *args.kinds] if args.kinds else []
            command += ["--intent"] if args.intent else []
            subprocess.run(command, check=True, cwd=ROOT)
    return 0


if __name__ == "__main__":
    sys.exit(main())
