"""What the report measures: the shipped policies, the drivers, the demonstrations, the
training logs, intent inference and shared autonomy, each run headless and seeded through
the library the scripts use. Every call into hri.intent and hri.assistance is here."""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import pandas as pd

from carlo.experts import get_expert
from hri import targets
from hri import evaluation, intent
from utils import data_path, goals, obs_sizes, split_drives

# Held-out starts: the demonstrations were collected from seeds 0, 1, ... (collect_data.py
# --seed 0), the same seeds the test scripts evaluate on by default. Seeds from here on
# give starts no policy was trained from.
HELD_OUT_SEED_OFFSET = 1_000_000

# The shipped policies' rows: (kind, scenario, goal, success bar) from hri.targets. CoIL's
# goal is the command u; IL's "all" succeeds at any target.
POLICIES = [(t.who, t.scenario, t.goal, t.bar) for t in targets.policy_targets()]
# The intersection's demonstrations come from the simulated keyboard human; the
# same kinds trained on the path tracker's drives (<data-dir>/expert) are kept in
# <policy-dir>/expert for comparison. Lanechange and circularroad keep the course's
# scripted drivers, so their policies have no comparison row.
COMPARISON_FOLDER = "expert"
COMPARED_SCENARIOS = ("intersection",)
SHIPPED_TRAINED_ON = {"intersection": "keyboard human"}  # elsewhere: "scripted driver"
COMPARISON_TRAINED_ON = "path tracker"
# Intent inference and shared autonomy are held to hri.targets' bars of the default rule
# ("posterior", the course's). In the intersection the shipped ILDIST networks model the
# keyboard human, so the path tracker is not a driver they are meant to read (its models,
# in policies/expert, read its drives in the rules table).
INTENT_RUNS = [("intersection", "expert"), ("intersection", "human"),
               ("lanechange", "expert"), ("lanechange", "human"),
               ("circularroad", "expert"), ("circularroad", "human")]
ASSISTANCE_SCENARIOS = ("lanechange", "circularroad")
ASSISTANCE_DRIVERS = ("human", "expert")  # "human": carlo.drivers' keyboard human


# ---- policies -----------------------------------------------------------------------------
@dataclass
class PolicyRun:
    kind: str
    scenario: str
    goal: str
    target: float | None  # None: a comparison row, which has no target
    status: str  # "ok", "not trained", "not shipped", or why the file could not be used
    result: evaluation.RolloutResult | None = None
    held_out: evaluation.RolloutResult | None = None
    trained_on: str = "scripted driver"  # whose demonstrations the policy learnt from

    @property
    def comparison(self) -> bool:
        return self.target is None


def policy_act(kind: str, scenario: str, goal: str, policy_dir: str, missing: str = "not trained"):
    """(act, status): the saved policy as an act function, as the test scripts build it,
    or None and the reason (`missing` for a missing file)."""
    from hri import policy_files

    path = policy_files.policy_path(policy_dir, scenario, goal, kind)
    if not os.path.exists(path):
        return None, missing
    try:
        model = policy_files.load_policy(path)
        evaluation.check_model(model, scenario, kind, path)
    except (ValueError, policy_files.TrainingError) as err:
        return None, f"unusable: {err}"
    if kind == "IL":
        return evaluation.il_act(model, scenario), "ok"
    if kind == "ILDIST":
        return evaluation.ildist_act(model, scenario), "ok"  # the mean, as test_ildist.py
    return evaluation.coil_act(model, scenario, goals[scenario].index(goal)), "ok"


def comparison_dir(folder: str) -> str:
    """<folder>/expert: where the path tracker's demonstrations, or the policies trained on
    them, are kept."""
    return os.path.join(folder, COMPARISON_FOLDER)


def policy_runs() -> list[tuple[str, str, str, float | None, str]]:
    """(kind, scenario, goal, target, trained on) of every row of the policy table: each
    shipped policy, and after each one of COMPARED_SCENARIOS its path-tracker twin (no target)."""
    rows = []
    for kind, scenario, goal, target in POLICIES:
        rows.append((kind, scenario, goal, target, SHIPPED_TRAINED_ON.get(scenario, "scripted driver")))
        if scenario in COMPARED_SCENARIOS:
            rows.append((kind, scenario, goal, None, COMPARISON_TRAINED_ON))
    return rows


def evaluate_policies(args, progress) -> list[PolicyRun]:
    runs = []
    for kind, scenario, goal, target, trained_on in policy_runs():
        if target is None:
            act, status = policy_act(kind, scenario, goal, comparison_dir(args.policy_dir), "not shipped")
        else:
            act, status = policy_act(kind, scenario, goal, args.policy_dir)
        run = PolicyRun(kind, scenario, goal, target, status, trained_on=trained_on)
        name = f"{kind} {scenario} {goal} ({trained_on})"
        if act is not None:
            run.result = evaluation.rollout(scenario, goal, act, args.episodes, args.seed, record=True)
            run.held_out = evaluation.rollout(scenario, goal, act, args.episodes,
                                              HELD_OUT_SEED_OFFSET + args.seed)
            progress(f"{name}: success {run.result.success_rate:.3f} "
                     f"(held-out {run.held_out.success_rate:.3f}) over {args.episodes} episodes")
        else:
            progress(f"{name}: {status}")
        runs.append(run)
    return runs


# ---- experts and the keyboard human -----------------------------------------------------
def evaluate_experts(args, progress) -> dict:
    """Each scenario's scripted expert per goal: seeds seed.., its noise from a generator
    seeded [seed, 0], so the rates equal `collect_data.py --driver expert --evaluate`'s."""
    results = {}
    for scenario in goals:
        expert = get_expert(scenario)
        for g, goal in enumerate(goals[scenario]):
            rng = np.random.default_rng([args.seed, 0])
            act = lambda obs, g=g, rng=rng: expert(obs, g, rng)  # noqa: E731
            results[scenario, goal] = evaluation.rollout(scenario, goal, act, args.episodes,
                                                         args.seed, record=True)
            progress(f"expert {scenario} {goal}: success {results[scenario, goal].success_rate:.3f}")
    return results


def evaluate_humans(args, progress) -> dict:
    """The simulated keyboard human (carlo.drivers, 'human') per scenario and goal, as
    `collect_data.py --driver human --evaluate` scores it: seeds seed.., every episode
    going for the goal, the driver's randomness from a generator seeded [seed, 0]."""
    from carlo.drivers import make_driver

    results = {}
    for scenario in goals:
        for g, goal in enumerate(goals[scenario]):
            driver = make_driver("human", scenario, np.full(args.episodes, g),
                                 np.random.default_rng([args.seed, 0]))
            results[scenario, goal] = evaluation.rollout(scenario, goal, driver.act, args.episodes,
                                                         args.seed, record=True)
            progress(f"keyboard human {scenario} {goal}: success "
                     f"{results[scenario, goal].success_rate:.3f}")
    return results


# ---- demonstrations -----------------------------------------------------------------------
@dataclass
class DemonstrationSet:
    """The demonstration files of one folder: {(scenario, goal): list of episodes}."""
    folder: str
    comparison: bool  # True: <data-dir>/expert, the path tracker's intersection drives
    demos: dict

    def driver(self, scenario: str) -> str:
        if self.comparison:
            return COMPARISON_TRAINED_ON
        return SHIPPED_TRAINED_ON.get(scenario, "scripted driver")


def load_demonstrations(args, progress) -> list[DemonstrationSet]:
    """The files present in --data-dir, and the intersection's in <data-dir>/expert."""
    from utils import data_path

    sets = []
    for folder, comparison, scenarios in ((args.data_dir, False, list(goals)),
                                          (comparison_dir(args.data_dir), True, COMPARED_SCENARIOS)):
        demos = {}
        for scenario in scenarios:
            for goal in goals[scenario]:
                path = data_path(scenario, goal, folder)
                if not os.path.exists(path):
                    progress(f"demonstrations {path}: missing")
                    continue
                demos[scenario, goal] = split_drives(scenario, np.load(path), every_scenario=True)
                progress(f"demonstrations {path}: {len(demos[scenario, goal])} episodes")
        sets.append(DemonstrationSet(folder, comparison, demos))
    return sets


# ---- training logs ------------------------------------------------------------------------
def training_logs(policy_dir: str) -> dict:
    """{(kind, scenario, goal, trained on): log DataFrame} for the shipped policies' CSV logs
    and those of their path-tracker twins in <policy-dir>/expert."""
    from hri import policy_files

    logs = {}
    for kind, scenario, goal, target, trained_on in policy_runs():
        folder = policy_dir if target is not None else comparison_dir(policy_dir)
        key = (kind, scenario, "all" if kind == "CoIL" else goal, trained_on)
        path = policy_files.log_path(policy_files.policy_path(folder, scenario, goal, kind))
        if key in logs or not os.path.exists(path):
            continue
        try:
            log = pd.read_csv(path)
        except Exception:  # an unreadable log leaves its row out, not the report
            continue
        if {"epoch", "loss", "lr"} <= set(log.columns) and len(log):
            logs[key] = log
    return logs


# ---- intent inference ---------------------------------------------------------------------
@dataclass
class IntentRun:
    scenario: str
    driver: str
    status: str
    result: object = None


def evaluate_intents(args, progress, goal_posterior, gaussian_nll) -> list[IntentRun]:
    """intent_inference.py --driver D --episodes N --seed S, for each run: goals drawn per
    episode from default_rng(seed), the driver's noise from default_rng([seed, 1]).
    `goal_posterior` is intent_inference.py's, `gaussian_nll` train_ildist.py's (each step's
    log P(a | o, g) is kept, so that the run is scored by both rules)."""
    from carlo.drivers import make_driver
    from hri.goal_policies import goal_policies_status, plan_episodes

    runs = []
    for scenario, driver in INTENT_RUNS:
        policies, status = goal_policies_status(scenario, args.policy_dir)
        run = IntentRun(scenario, driver, status)
        if policies is not None:
            plan = plan_episodes(scenario, args.episodes, args.seed)
            simulated = make_driver(driver, scenario, plan.goals, plan.driver_rng)
            try:
                run.result = intent.run_intent_inference(scenario, simulated, policies, plan.goals,
                                                         plan.seeds, goal_posterior=goal_posterior,
                                                         gaussian_nll=gaussian_nll)
                progress(f"intent {scenario} {driver}: accuracy {run.result.accuracy:.3f}")
            except ValueError as err:
                run.status = f"failed: {err}"
        if run.result is None:
            progress(f"intent {scenario} {driver}: {run.status}")
        runs.append(run)
    return runs


# ---- the two intent rules side by side ----------------------------------------------------
@dataclass
class RuleResult:
    """One set of drives scored by one rule of intent.RULES."""
    drives: str  # what was driven: "simulated keyboard human", "keyboard human demonstrations, data/"
    scenario: str
    models: str  # whose drives the goals' ILDIST networks learnt from
    rule: str
    status: str
    true_goals: np.ndarray | None = None
    predictions: np.ndarray | None = None
    knowing: np.ndarray | None = None  # (D,) y - iy where it knows the goal (intersection)

    @property
    def accuracy(self) -> float:
        return float(np.mean(self.predictions == self.true_goals))


SIMULATED_DRIVERS = {"expert": "simulated expert", "human": "simulated keyboard human"}


def simulated_rule_results(runs: list[IntentRun]) -> list[RuleResult]:
    """Both rules over each simulated-driver run: the same steps' log-likelihoods, summed
    the two ways (IntentResult.predictions_by), no second drive."""
    results = []
    for run in runs:
        drives = SIMULATED_DRIVERS.get(run.driver, run.driver)
        models = SHIPPED_TRAINED_ON.get(run.scenario, "scripted driver")
        for rule in intent.RULES:
            entry = RuleResult(drives, run.scenario, models, rule, run.status)
            result = run.result
            if result is not None:
                entry.predictions = result.predictions_by(rule)
                entry.true_goals = result.goals
                if run.scenario == "intersection":
                    entry.knowing = result.knowing_positions(rule)
            results.append(entry)
    return results


def median_cell(median: float) -> str:
    """intent.knowing_summary's median as a cell: '-11.29 m', or 'never' where most drives
    never settle on their goal (the median is then a drive that never knows)."""
    return "never (most drives)" if np.isinf(median) else f"{median:+.2f} m"


def evaluate_intent_demonstrations(args, progress, goal_posterior, gaussian_nll) -> list[RuleResult]:
    """`intent_inference.py --scenario intersection --demonstrations DIR [--rule R]` over the
    intersection drives of --data-dir and <data-dir>/expert, with the shipped ILDIST
    networks and those trained on the path tracker's drives (<policy-dir>/expert), by
    every rule: intent.read_demonstrations, then one pass of the counted rows through the
    networks per pair, and each rule's sum of them. `goal_posterior` is intent_inference.py's,
    `gaussian_nll` train_ildist.py's."""
    from hri.goal_policies import goal_policies_status

    scenario = "intersection"
    n_obs = obs_sizes[scenario]
    policy_sets = [(args.policy_dir, SHIPPED_TRAINED_ON[scenario], "not trained"),
                   (comparison_dir(args.policy_dir), COMPARISON_TRAINED_ON, "not shipped")]
    loaded = {}
    results = []
    for folder, comparison in ((args.data_dir, False), (comparison_dir(args.data_dir), True)):
        driver = COMPARISON_TRAINED_ON if comparison else SHIPPED_TRAINED_ON[scenario]
        drives = f"{driver} demonstrations, {folder}/"
        try:
            data, drive, true_goals, files = intent.read_demonstrations(scenario, folder)
        except (FileNotFoundError, ValueError) as err:
            progress(f"intent rules over {folder}/: {err}")
            continue
        obs, actions = data[:, :n_obs], data[:, n_obs:]
        counted = intent.scored_steps(scenario, obs)
        offsets = intent.crossing_offsets(scenario, obs)
        for policy_dir, models, missing in policy_sets:
            if policy_dir not in loaded:
                policies, status = goal_policies_status(scenario, policy_dir)
                loaded[policy_dir] = (policies, missing if status == "not trained" else status)
            policies, status = loaded[policy_dir]
            steps = None
            if policies is not None:
                try:
                    steps = intent.counted_step_scores(policies.gaussians, obs, actions, counted,
                                                       len(goals[scenario]), intent.RULES,
                                                       goal_posterior, gaussian_nll)
                    status = "ok"
                except ValueError as err:  # e.g. a covariance that is not positive definite
                    status = f"failed: {err}"
            for rule in intent.RULES:
                entry = RuleResult(drives, scenario, models, rule, status)
                if steps is not None:
                    _, entry.predictions = intent.drive_scores(steps[rule], drive, counted,
                                                               len(true_goals))
                    entry.true_goals = true_goals
                    entry.knowing = intent.knowing_positions(steps[rule], drive, true_goals,
                                                             offsets, counted)
                    median, share, _ = intent.knowing_summary(entry.knowing)
                    progress(f"intent over {folder}/ ({len(true_goals)} drives), ILDIST of the "
                             f"{models}, {rule}: accuracy {entry.accuracy:.3f}, knows the goal at "
                             f"median y - iy {median_cell(median)}, {share:.3f} of drives "
                             f">= {intent.KNOWS_EARLY:g} m before")
                else:
                    progress(f"intent over {folder}/, ILDIST of the {models}: {status}")
                results.append(entry)
    return results


# ---- shared autonomy ----------------------------------------------------------------------
@dataclass
class AssistanceRun:
    scenario: str
    driver: str
    model: str  # which ILDIST networks the robot uses as its model of the human
    status: str
    result: object = None


def evaluate_assistance(args, progress, goal_posterior, robot_action) -> list[AssistanceRun]:
    """shared_autonomy.py --driver D --episodes N --seed S for each scenario and driver:
    goals from default_rng(seed), the driver's noise from default_rng([seed, 1]). Where
    <policy-dir>/human holds models of the keyboard human, it is also run with those.
    `goal_posterior` and `robot_action` are shared_autonomy.py's."""
    from hri.assistance import run_shared_autonomy
    from hri.goal_policies import goal_policies_status, plan_episodes

    runs = []
    for scenario in ASSISTANCE_SCENARIOS:
        models = [("policies", args.policy_dir)]
        human_dir = os.path.join(args.policy_dir, "human")
        if all(os.path.exists(os.path.join(human_dir, f"{scenario}_{g}_ILDIST.keras")) for g in goals[scenario]):
            models.append(("human", human_dir))
        for model_name, model_dir in models:
            policies, status = goal_policies_status(scenario, model_dir)
            for driver in ASSISTANCE_DRIVERS:
                run = AssistanceRun(scenario, driver, model_name, status)
                if policies is not None:
                    plan = plan_episodes(scenario, args.episodes, args.seed)
                    try:
                        run.result = run_shared_autonomy(scenario, driver, policies, plan.goals,
                                                         plan.seeds, plan.driver_rng,
                                                         goal_posterior=goal_posterior,
                                                         robot_action=robot_action)
                        progress(f"shared autonomy {scenario} {driver} ({model_name}): alone "
                                 f"{run.result.success_rate(False):.3f}, assisted {run.result.success_rate(True):.3f}")
                    except ValueError as err:
                        run.status = f"failed: {err}"
                if run.result is None:
                    progress(f"shared autonomy {scenario} {driver}: {run.status}")
                runs.append(run)
    return runs
