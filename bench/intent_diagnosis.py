"""Why the course's intent rule misreads the slow and the late-turning people.

    python -m bench.intent_diagnosis                     # about 10 min, 8.5 of them retraining
    python -m bench.intent_diagnosis --retrain           # no retraining: about 1 min
    python -m bench.intent_diagnosis --retrain floor --retrain-dir /tmp/nets   # reuses /tmp/nets
    python -m bench.intent_diagnosis --persons ours slow --drives 200 --retrain --csv PATH

(Minutes on one core: OMP_NUM_THREADS=1 TF_NUM_INTRAOP_THREADS=1 TF_NUM_INTEROP_THREADS=1;
each of the nine retrained networks takes 50-60 s.) Seeded: the same arguments give the same CSV.

The people are the project's keyboard human (`ours`) and the variants of
`carlo.people` (`python -m bench.human_variants` writes how the shipped networks
read them). Each drives `--drives` successful drives per goal, collected by
`carlo.collection.collect`'s rule from `--data-seed` (default 0: the drives of
bench.human_variants; for `ours` they are the shipped data/ files, the IL networks'
demonstrations; the shipped Gaussian policies learnt from data/people, other drives). The driver of each collection round is rebuilt from the round's generator to
read each drive's traits (reaction time, how far into a turn one looks, speeds), which the
constructor draws before the first step. The shipped Gaussian policies (`--policy-dir`) then
read every counted step (the approach to the crossing, y - iy in (-11.65, 0.25)) with the
assignment's `goal_posterior` (the course's rule) and `gaussian_nll` (the log-likelihood
rule), as `intent_inference.py --demonstrations` does.

Definitions. A drive's *rival* is its highest-scoring wrong goal (for a misread drive, the
goal it is read as); a step's *tip* is P(rival | o, a) - P(true | o, a), so a drive is misread
where its tips sum to more than 0. *Phases* of a turning drive: `approach` (the counted steps
before the first step inside the counted stretch with the steering beyond 0.3 towards the
goal, the turn's first press), `turn, key down` and `turn, key up` (from that press on, with
|steering| above or below 0.3); of a straight drive: `approach` (before the crossing road,
y - iy < -4.65) and `crossing`. *Settles*: metres before the crossing's centre line (minus
y - iy) of the first counted step from which the running prediction stays the true goal
(`intent.knowing_positions`); `settle_p10_m` is the 10th percentile of those metres (nine drives
in ten settle at least that far before; a drive that never settles counts as the latest).
Calibration: the share of the person's actions inside the true goal's 1- and 2-sigma
ellipses (Mahalanobis distance <= 1, <= 2; a Gaussian puts 0.393 and 0.865 there) and within
one standard deviation per action (0.683).

Fixes, recomputed on the recorded predictions without retraining (table `fix`):
`steering floor F` raises every network's variances to at least F^2 (what `train_ildist.py
--min-std F` gives where the data's own spread is below F); `covariance x K` inflates every
covariance; `calibrated on held-out people` scales each network's two standard deviations by
the factors that maximize the likelihood of the actions of the people named by
`--calibration-people` (their own goal's counted steps); `steering alone` and `throttle alone`
read the rule on one action's marginal.

Fixes retrained (`--retrain`, default all three; each the default command of
`train_ildist.py --scenario intersection` for the three goals, networks read like the
shipped ones): `floor`, on data/ (one person) with `--min-std --retrain-min-std` (default
0.12); `mixture`, on drives by every person of PERSONS in equal shares (the issue's "traits
drawn per drive", with the people studied here among them, though not their drives read
here: an optimistic estimate for them) with the one-person floor ONE_PERSON_MIN_STD;
`mixture+floor`, both (the shipped recipe's data and floor where --retrain-min-std is 0.12). They go to `--retrain-dir` (default a
temporary folder), and networks already there are read, not retrained: delete the folder
after changing the recipe.

The CSV (default reports/intent_diagnosis.csv) is long: one number per row, in columns
table, setting, rule, person, goal, group, phase, network, statistic, value. Tables: `persons`,
`reading` (accuracy, drives read right and settling per person, rule and goal),
`tipping` (per 1 m of y - iy, and per STRETCHES: steps and tip per drive, per person, goal
and group), `phases`
(per phase: steps, tip, the person's action and speed, and each of the true and the rival
goal's networks: means, standard deviations, Mahalanobis distance), `calibration`, `onset`
(where the turn's first press comes, the share misread by it, and the misreads the onsets
alone give at the misread share per onset bin of all the people together), `traits` (medians of the
drives' traits, misread against read right), `speed` (the person's speeds against ours, and
the accuracy on the drives whose speeds stay within ours), `fix`.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")  # keep TensorFlow's start-up chatter out

import pandas as pd  # noqa: E402

from analysis.human_variants import GOALS, SCENARIO  # noqa: E402
from analysis.intent_reading import (PRESS, Person, add_reading_arguments, collect_person,  # noqa: E402
                                     reading, settle_metres)
from carlo.people import TRAINING_PEOPLE, collect_people  # noqa: E402
from carlo.files import save_array, write_atomically  # noqa: E402
from hri import intent  # noqa: E402
from hri.goal_policies import GoalPolicies  # noqa: E402
from hri.policy_files import policy_path  # noqa: E402
from utils import data_path  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CSV = "reports/intent_diagnosis.csv"
PERSONS = TRAINING_PEOPLE  # ours and the variants
CALIBRATION_PEOPLE = ("wanderer", "brake-tapper", "hesitant")
BINS = np.arange(-12.0, 2.0, 1.0)  # y - iy, 1 m bins over the counted stretch (-11.65, 0.25)
STRETCHES = ((-12.0, -8.0), (-8.0, -4.0), (-4.0, -2.0), (-2.0, 1.0))  # ... and coarser ones
ONSET_BINS = (-np.inf, -8.0, -6.0, -4.0, -3.0, -2.0, np.inf)  # y - iy of the turn's first press
RETRAINS = ("floor", "mixture", "mixture+floor")
MIXTURE_SEED = 100000  # the mixture's drives start here: none of them is read
ONE_PERSON_MIN_STD = 0.03  # the floor of the networks that learnt from one person's drives
FLOORS = (0.05, 0.07, 0.1, 0.12, 0.15, 0.2)
INFLATIONS = (2.0, 4.0)
FIX_STATISTICS = ("accuracy", "read_right", "settle_median_m", "settle_p10_m", "never_settles")
SCALE_GRID = np.exp(np.linspace(np.log(0.25), np.log(4.0), 33))  # includes 1


# ---- the drives and what the networks make of them --------------------------------------
def is_training_data(rows, drive, goals) -> bool:
    """Whether these drives are the shipped data/ files (ours' demonstrations)."""
    for g, name in enumerate(GOALS):
        path = os.path.join(ROOT, data_path(SCENARIO, name, "data"))
        mine = rows[np.isin(drive, np.flatnonzero(goals == g))]
        if not os.path.exists(path) or not np.array_equal(np.load(path), mine):
            return False
    return True


def mahalanobis(actions, means, covariances) -> np.ndarray:
    """(M,) the Mahalanobis distance of each action under its Gaussian."""
    d = actions - means
    return np.sqrt(np.einsum("ni,nij,nj->n", d, np.linalg.inv(covariances), d))


# ---- the tables ---------------------------------------------------------------------------
class Table:
    def __init__(self):
        self.rows = []

    def add(self, table, statistic, value, setting="", person="", goal="", group="", phase="",
            network="", rule=""):
        self.rows.append({"table": table, "setting": setting, "rule": rule, "person": person, "goal": goal,
                          "group": group, "phase": phase, "network": network,
                          "statistic": statistic, "value": float(value)})

    def frame(self):
        return pd.DataFrame(self.rows)


def add_reading(out: Table, setting: str, person: Person, read: dict):
    """Accuracy, drives read right and settling per rule and goal."""
    for rule, (steps, predictions) in read.items():
        metres = settle_metres(person, steps)
        for g, goal in [(None, "all")] + list(enumerate(GOALS)):
            mine = np.ones(len(person.goals), bool) if g is None else person.goals == g
            right = predictions[mine] == person.goals[mine]
            with np.errstate(invalid="ignore"):  # never-settling drives (-inf): NaN where they decide
                median, p10 = np.median(metres[mine]), np.percentile(metres[mine], 10)
            values = {"accuracy": right.mean(), "read_right": right.sum(), "drives": mine.sum(),
                      "settle_median_m": median, "settle_p10_m": p10,
                      "settle_5m_share": np.mean(metres[mine] >= intent.KNOWS_EARLY),
                      "never_settles": np.sum(np.isinf(metres[mine]))}
            if g is not None:
                values.update({f"read_as_{other}": np.sum(predictions[mine] == k)
                               for k, other in enumerate(GOALS) if k != g})
            shipped = setting == "shipped"
            for statistic, value in values.items():
                if not shipped and statistic not in FIX_STATISTICS:
                    continue
                out.add("reading" if shipped else "fix", statistic,
                        value if np.isfinite(value) else np.nan, setting, person.name, goal,
                        rule=rule)


def groups(person: Person, predictions):
    """[(goal index, group name, (D,) mask)]: per goal the drives read right and those read
    as each other goal."""
    found = []
    for g, goal in enumerate(GOALS):
        for k, name in enumerate(GOALS):
            mine = (person.goals == g) & (predictions == k)
            if mine.any():
                found.append((g, "read right" if k == g else f"read as {name}", mine))
    return found


def add_diagnosis(out: Table, person: Person, ours: Person | None):
    posterior, predictions = reading(person)["posterior"]
    drive_scores = intent.drive_scores(posterior, person.drive, None, len(person.goals))[0]
    masked = drive_scores.copy()
    masked[np.arange(len(person.goals)), person.goals] = -np.inf
    rival = np.argmax(masked, axis=1)  # the highest-scoring wrong goal of each drive
    step_rival, step_true = rival[person.drive], person.step_goal
    rows = np.arange(len(person.drive))
    tip = posterior[rows, step_rival] - posterior[rows, step_true]
    phases = person.phases()
    bins = np.digitize(person.offset, BINS) - 1
    for g, group, drives in groups(person, predictions):
        goal, n = GOALS[g], drives.sum()
        mine = drives[person.drive]
        common = dict(person=person.name, goal=goal, group=group)
        out.add("tipping", "drives", n, **common)
        stretches = [(BINS[b], BINS[b + 1], bins == b) for b in range(len(BINS) - 1)]
        stretches += [(low, high, (person.offset >= low) & (person.offset < high))
                      for low, high in STRETCHES]
        for low, high, inside in stretches:
            here = mine & inside
            label = f"[{low:g}, {high:g})"
            out.add("tipping", "steps_per_drive", here.sum() / n, phase=label, **common)
            out.add("tipping", "tip_per_drive", tip[here].sum() / n, phase=label, **common)
        for phase, in_phase in phases.items():
            here = mine & in_phase
            if not here.any():
                continue
            stats = {"steps_per_drive": here.sum() / n, "tip_per_drive": tip[here].sum() / n,
                     "p_true": posterior[here, step_true[here]].mean(),
                     "p_rival": posterior[here, step_rival[here]].mean(),
                     "key_down_share": np.mean(np.abs(person.actions[here, 0]) > PRESS),
                     "person_steering_mean": person.actions[here, 0].mean(),
                     "person_throttle_mean": person.actions[here, 1].mean(),
                     "speed_median": np.median(person.speed[here])}
            for statistic, value in stats.items():
                out.add("phases", statistic, value, phase=phase, **common)
            for role, which in (("true", step_true[here]), ("rival", step_rival[here])):
                idx = np.flatnonzero(here)
                m, c = person.means[idx, which], person.covariances[idx, which]
                distance = mahalanobis(person.actions[idx], m, c)
                sd = np.sqrt(np.diagonal(c, axis1=1, axis2=2))
                network = (f"{role}: {GOALS[int(np.bincount(which).argmax())]}")
                for statistic, value in {"steering_mean": m[:, 0].mean(), "steering_sd": sd[:, 0].mean(),
                                         "throttle_mean": m[:, 1].mean(), "throttle_sd": sd[:, 1].mean(),
                                         "mahalanobis_median": np.median(distance),
                                         "inside_1sigma": np.mean(distance <= 1)}.items():
                    out.add("phases", statistic, value, phase=phase, network=network, **common)

    # calibration of the true goal's network, per goal and phase
    idx = np.arange(len(person.drive))
    true_m, true_c = person.means[idx, step_true], person.covariances[idx, step_true]
    distance = mahalanobis(person.actions, true_m, true_c)
    z = np.abs(person.actions - true_m) / np.sqrt(np.diagonal(true_c, axis1=1, axis2=2))
    for g, goal in enumerate(GOALS):
        for phase, in_phase in [("all counted", np.ones(len(idx), bool))] + list(phases.items()):
            here = (step_true == g) & in_phase
            if not here.any():
                continue
            for statistic, value in {"steps": here.sum(), "inside_1sigma": np.mean(distance[here] <= 1),
                                     "inside_2sigma": np.mean(distance[here] <= 2),
                                     "steering_within_1sd": np.mean(z[here, 0] <= 1),
                                     "throttle_within_1sd": np.mean(z[here, 1] <= 1)}.items():
                out.add("calibration", statistic, value, person=person.name, goal=goal, phase=phase,
                        network=goal)

    # where the turn's first press comes, and the share misread by it
    by_onset = {}
    for g in (0, 2):
        goal, mine = GOALS[g], person.goals == g
        onset, wrong = person.onset[mine], predictions[mine] != g
        common = dict(person=person.name, goal=goal)
        finite = onset[np.isfinite(onset)]
        for statistic, value in {"onset_median": np.median(finite), "onset_p10": np.percentile(finite, 10),
                                 "onset_p90": np.percentile(finite, 90),
                                 "no_press_in_stretch": np.sum(~np.isfinite(onset)),
                                 "later_than_3m_share": np.mean(onset > -3.0)}.items():
            out.add("onset", statistic, value, **common)
        counts = []
        for low, high in zip(ONSET_BINS[:-1], ONSET_BINS[1:]):
            here = (onset >= low) & (onset < high)
            label = f"[{low:g}, {high:g})"
            out.add("onset", "drives", here.sum(), phase=label, **common)
            out.add("onset", "misread_share", wrong[here].mean() if here.any() else np.nan, phase=label,
                    **common)
            counts.append((here.sum(), wrong[here].sum()))
        by_onset[goal] = np.array(counts)
        for name, values in person.traits.items():
            for group, which in (("misread", wrong), ("read right", ~wrong)):
                if which.any():
                    out.add("traits", name, np.median(values[mine][which]), group=group, **common)

    # speed: the person's against ours, and the drives whose speeds stay within ours
    if ours is not None:
        within = np.ones(len(person.goals), bool)
        for g, goal in enumerate(GOALS):
            low, high = np.percentile(ours.speed[ours.step_goal == g], [1, 99])
            here = person.step_goal == g
            outside = here & ((person.speed < low) | (person.speed > high))
            np.logical_and.at(within, person.drive[outside], False)
            speeds = person.speed[here]
            inside, beyond = within & (person.goals == g), ~within & (person.goals == g)
            stats = {"speed_p5": np.percentile(speeds, 5), "speed_median": np.median(speeds),
                     "speed_p95": np.percentile(speeds, 95),
                     "outside_ours_p1_p99_share": outside.sum() / here.sum(),
                     "drives_within_ours": inside.sum(),
                     "accuracy_within_ours": np.mean(predictions[inside] == g),
                     "accuracy_outside_ours": (np.mean(predictions[beyond] == g) if beyond.any()
                                               else np.nan)}
            for statistic, value in stats.items():
                out.add("speed", statistic, value, person=person.name, goal=goal)
    return by_onset


def add_onset_expectation(out: Table, by_onset: dict):
    """Per person and turning goal: the drives misread, and how many the person's onsets
    alone would give at the misread share per onset bin of all the people together."""
    for goal in ("left", "right"):
        pooled = sum(counts[goal] for counts in by_onset.values())
        share = pooled[:, 1] / np.maximum(pooled[:, 0], 1)
        for name, counts in by_onset.items():
            out.add("onset", "misread", counts[goal][:, 1].sum(), person=name, goal=goal)
            out.add("onset", "misread_expected_from_onset", (counts[goal][:, 0] * share).sum(),
                    person=name, goal=goal)


def calibration_scales(people: list[Person]) -> np.ndarray:
    """(G, 2) per network the factors on its [steering, throttle] standard deviations that
    maximize the likelihood of `people`'s actions on their own goal's counted steps."""
    scales = np.ones((len(GOALS), 2))
    for g in range(len(GOALS)):
        a = np.concatenate([p.actions[p.step_goal == g] for p in people])
        m = np.concatenate([p.means[p.step_goal == g, g] for p in people])
        c = np.concatenate([p.covariances[p.step_goal == g, g] for p in people])
        d = a - m
        best = -np.inf
        for s1 in SCALE_GRID:
            for s2 in SCALE_GRID:
                scaled = c * np.outer([s1, s2], [s1, s2])
                det = np.linalg.det(scaled)
                quad = np.einsum("ni,nij,nj->n", d, np.linalg.inv(scaled), d)
                value = np.mean(-0.5 * (quad + np.log(det)))
                if value > best:
                    best, scales[g] = value, (s1, s2)
    return scales


def floored(covariances, floor: float):
    c = covariances.copy()
    for k in (0, 1):
        c[..., k, k] = np.maximum(c[..., k, k], floor * floor)
    return c


def mixture_data(folder: str, drives: int) -> str:
    """`drives` drives per goal by all of PERSONS in equal shares (carlo.people.collect_people
    from MIXTURE_SEED: none of them the drives read here; what `collect_data.py --driver
    people --seed 100000` ships in data/people), into folder/intersection_<goal>.npy.
    Returns folder."""
    os.makedirs(folder, exist_ok=True)
    for goal in GOALS:
        data, _ = collect_people(goal, drives, MIXTURE_SEED, PERSONS, verbose=False)
        save_array(os.path.join(folder, f"{SCENARIO}_{goal}.npy"), data)
    return folder


def retrained(folder: str, data_dir: str, min_std: float | None) -> GoalPolicies:
    """The three intersection Gaussian policies of train_ildist.py's default command on
    `data_dir` (with --min-std `min_std` where given) in `folder`, trained unless all three
    are there already."""
    for goal in GOALS:
        if os.path.exists(policy_path(folder, SCENARIO, goal, "ILDIST")):
            continue
        command = [sys.executable, "train_ildist.py", "--scenario", SCENARIO, "--goal", goal,
                   "--data-dir", data_dir, "--policy-dir", folder, "--no-drive-check"]
        command += [] if min_std is None else ["--min-std", str(min_std)]
        print("  " + " ".join(command[1:]), flush=True)
        subprocess.run(command, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    return GoalPolicies(SCENARIO, folder)


def summary_line(person: Person, read: dict) -> str:
    parts = []
    for rule, (steps, predictions) in read.items():
        right = [np.sum((predictions == g) & (person.goals == g)) for g in range(len(GOALS))]
        metres = settle_metres(person, steps)
        parts.append(f"{rule} {np.mean(predictions == person.goals):.3f} ("
                     + "/".join(str(r) for r in right) + f"), settles {np.median(metres):.1f} m")
    return f"  {person.name:17s} " + "; ".join(parts)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_reading_arguments(parser, PERSONS, "--persons")
    parser.add_argument("--calibration-people", nargs="+", choices=list(PERSONS),
                        default=list(CALIBRATION_PEOPLE), metavar="PERSON",
                        help="whose actions the held-out calibration is fitted on (default "
                             + " ".join(CALIBRATION_PEOPLE) + ")")
    parser.add_argument("--retrain", nargs="*", choices=RETRAINS, default=list(RETRAINS),
                        metavar="NAME",
                        help="which retrained networks to read (default all; none: --retrain "
                             "with no name): 'floor' (data/, --min-std --retrain-min-std), "
                             "'mixture' (drives of every person), 'mixture+floor'")
    parser.add_argument("--retrain-min-std", type=float, default=0.12,
                        help="the floor the retrained networks get (default 0.12)")
    parser.add_argument("--retrain-dir", default=None,
                        help="where retrained networks and the mixture's drives go, and are "
                             "reused from when present (default: a new temporary folder)")
    parser.add_argument("--csv", default=CSV, help=f"the CSV the tables go to (default {CSV})")
    args = parser.parse_args(argv)

    policies = GoalPolicies(SCENARIO, os.path.join(ROOT, args.policy_dir))
    out, people = Table(), {}
    for name in dict.fromkeys(["ours"] + args.persons):  # ours first: the speed reference
        rows, drive, goals, traits = collect_person(PERSONS[name], args.drives, args.data_seed)
        people[name] = Person(name, rows, drive, goals, traits, policies)
        out.add("persons", "drives", len(goals), person=name)
        out.add("persons", "counted_steps", len(people[name].drive), person=name)
        out.add("persons", "training_drives", is_training_data(rows, drive, goals), person=name)
    shown = [people[name] for name in args.persons]

    print(f"The shipped networks ({args.policy_dir}) read {args.drives} drives per goal "
          "(accuracy, drives read right left/straight/right, median metres before the crossing "
          "where the prediction settles):")
    by_onset = {}
    for person in shown:
        read = reading(person)
        add_reading(out, "shipped", person, read)
        print(summary_line(person, read))
        by_onset[person.name] = add_diagnosis(out, person, people["ours"])
    add_onset_expectation(out, by_onset)

    settings = {"steering alone": lambda p: reading(p, dims=(0,)),
                "throttle alone": lambda p: reading(p, dims=(1,))}
    for floor in FLOORS:
        settings[f"steering floor {floor:g}"] = lambda p, f=floor: reading(p, floored(p.covariances, f))
    for k in INFLATIONS:
        settings[f"covariance x{k:g}"] = lambda p, k=k: reading(p, p.covariances * k)
    missing = [name for name in args.calibration_people if name not in people]
    for name in missing:
        rows, drive, goals, traits = collect_person(PERSONS[name], args.drives, args.data_seed)
        people[name] = Person(name, rows, drive, goals, traits, policies)
    scales = calibration_scales([people[name] for name in args.calibration_people])
    for g, goal in enumerate(GOALS):
        for k, action in enumerate(("steering", "throttle")):
            out.add("fix", f"sd_scale_{action}", scales[g, k], "calibrated on held-out people",
                    network=goal)
    calibrated = np.einsum("gi,gj->gij", scales, scales)
    settings["calibrated on held-out people"] = lambda p: reading(p, p.covariances * calibrated[None])

    temporary = None if args.retrain_dir or not args.retrain else tempfile.TemporaryDirectory(
        prefix="intent_diagnosis_")
    folder = os.path.abspath(args.retrain_dir or (temporary.name if temporary else "."))
    floor = args.retrain_min_std
    plans = {"floor": (f"retrained --min-std {floor:g}", "data", floor),
             "mixture": ("retrained on a mix of people", None, ONE_PERSON_MIN_STD),
             "mixture+floor": (f"retrained on a mix of people, --min-std {floor:g}", None, floor)}
    for choice in args.retrain:
        setting, data_dir, min_std = plans[choice]
        if data_dir is None:
            data_dir = os.path.join(folder, "mixture_data")
            if not os.path.exists(os.path.join(data_dir, f"{SCENARIO}_{GOALS[-1]}.npy")):
                mixture_data(data_dir, args.drives)
        print(f"networks for '{setting}' (trained where missing):", flush=True)
        networks = retrained(os.path.join(folder, choice.replace("+", "_")), data_dir, min_std)

        def read_retrained(person, networks=networks):
            means, covariances = networks.gaussians(person.obs)
            return reading(person, covariances, means)

        settings[setting] = read_retrained
    for setting, read in settings.items():
        print(f"{setting}:")
        for person in shown:
            result = read(person)
            add_reading(out, setting, person, result)
            print(summary_line(person, result))
    if temporary is not None:
        temporary.cleanup()
    frame = out.frame()
    write_atomically(args.csv, lambda path: frame.to_csv(path, index=False, float_format="%.6g"),
                     suffix=".csv")
    print(f"wrote {args.csv} ({len(frame)} rows)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
