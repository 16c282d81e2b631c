"""Problem 4's shared part: each goal's Gaussian policy, and the rule of a headless run.

Intent inference (`intent.py`, `intent_inference.py`) and shared autonomy (`assistance.py`,
`shared_autonomy.py`) both ask the goals' ILDIST networks for P(a | o, g), and the report
reruns both scripts' headless runs; this module is what they share, so that none of them
imports another.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from carlo.drivers import DRIVERS, draw_episode_goals
from hri.errors import UserError
from hri.policy_files import TrainingError, load_policy, policy_path
from utils import goals, obs_sizes

# The simulated drivers a script offers: carlo.drivers' own ('human' is the keyboard human).
DRIVER_CHOICES = list(DRIVERS)


class GoalPolicies:
    """Each goal's ILDIST network of a scenario, called once per goal on a whole batch."""

    def __init__(self, scenario: str, policy_dir: str):
        from hri.evaluation import check_model, compiled

        self.scenario = scenario
        self.policy_dir = policy_dir
        self.goal_names = goals[scenario]
        self._forward = []
        for goal in self.goal_names:
            path = policy_path(policy_dir, scenario, goal, "ILDIST")
            model = load_policy(path)
            check_model(model, scenario, "ILDIST", path)
            self._forward.append(compiled(model, [(obs_sizes[scenario], "float32")]))

    def gaussians(self, obs: np.ndarray):
        """Means (N, G, 2) and covariances (N, G, 2, 2) of P(a | o, g) at observations (N, d)."""
        outputs = np.stack([forward(obs) for forward in self._forward], axis=1).astype(np.float64)
        return outputs[..., :2], outputs[..., 2:6].reshape(outputs.shape[:2] + (2, 2))


def load_goal_policies(scenario: str, policy_dir: str, hint: str = "") -> GoalPolicies:
    """The scenario's goal policies; a missing or unusable file is a UserError (exit 2)
    whose message names what to train, then `hint`. (TrainingError, an unreadable policy
    file, is a ValueError.)"""
    try:
        return GoalPolicies(scenario, policy_dir)
    except (FileNotFoundError, ValueError) as err:
        raise UserError(str(err) + hint) from err


def goal_policies_status(scenario: str, policy_dir: str):
    """(GoalPolicies or None, status): "ok", "not trained", or why the files are unusable."""
    try:
        return GoalPolicies(scenario, policy_dir), "ok"
    except FileNotFoundError:
        return None, "not trained"
    except (ValueError, TrainingError) as err:
        return None, f"unusable: {err}"


@dataclass
class EpisodePlan:
    """What a headless Problem 4 run drives: episode i starts from `seeds[i]` with the
    driver going for `goals[i]`; the driver draws its noise from `driver_rng`."""
    goals: np.ndarray
    seeds: np.ndarray
    driver_rng: np.random.Generator


def plan_episodes(scenario: str, episodes: int, seed: int, goal: str | None = None) -> EpisodePlan:
    """The run rule of `intent_inference.py` and `shared_autonomy.py` with `--driver`, and of
    the report that reruns them: episode i starts from seed + i; its goal is `goal`, or drawn
    per episode from default_rng(seed); the driver's noise comes from default_rng([seed, 1])."""
    return EpisodePlan(draw_episode_goals(scenario, episodes, seed, goal),
                       np.arange(seed, seed + episodes), np.random.default_rng([seed, 1]))
