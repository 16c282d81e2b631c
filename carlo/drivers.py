"""Simulated drivers for the demonstrations, intent inference and shared autonomy.

A driver drives N episodes at once: `driver.act(obs)` takes the (N, obs_size) batch of
one step and returns (N, 2) `[steering, throttle]`. Each episode has its own goal
(`goals`, an (N,) array of goal indices), and all randomness comes from the generator the
driver was given, so a seeded run repeats exactly.

- `ExpertDriver`: the scripted expert of `carlo.experts`, the driver whose
  demonstrations the ILDIST networks imitate.
- `SteeringKeyboardHuman`: a person at the keyboard who only steers, in lanechange and
  circularroad (the scripted driver gives the throttle, as the course has it).
- `IntersectionKeyboardHuman`: a person driving the intersection with the arrow keys, as
  the course's demonstrators did (steers and throttles).
- `keyboard_human` picks the human of a scenario: the driver named 'human'.

A person's traits are a value handed to the driver: `SteeringHumanTraits` and
`IntersectionHumanTraits`, whose defaults are the person the project simulates. Another
person is `dataclasses.replace(IntersectionHumanTraits(), reaction=(0.3, 0.6))`.

`CommonRandomNumbers` lets two rows of a batch draw the same random numbers, so that an
episode run twice (alone and assisted) meets the same lapses and the same noise.

Pure NumPy on top of the experts: nothing here imports TensorFlow.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from .agents import CAR_FRICTION
from .experts import BANG_STEERING, HALF_WHEELBASE, get_expert, wrap_angle
from .scenarios import SCENARIOS
from .scenarios.base import DT, KEYBOARD_THROTTLE_LIMIT, LANE_MARKER_WIDTH, LANE_WIDTH
from .scenarios.intersection import LANE_OFFSET, RIGHT_LANE_X, IntersectionScenario

# The scenarios where a human only steers (the scripted driver gives the throttle, as in
# the course): the steering human drives these, and shared autonomy assists in them.
STEERING_ONLY_SCENARIOS = ("lanechange", "circularroad")

# The keyboard, as in the course's simulator: an arrow key gives the scenario's limit.
KEY_STEERING = BANG_STEERING  # +-0.15 in lanechange and circularroad
KEY_STEERING_INTERSECTION = 0.5  # +-0.5 in the intersection
KEY_THROTTLE = KEYBOARD_THROTTLE_LIMIT  # +-1.5
CROSSING_EDGE = -(LANE_MARKER_WIDTH / 2 + LANE_WIDTH)  # y - iy where the crossing road begins
# The course's recorded [steering, throttle] stays within these bounds: noise past one is
# folded back (no pile-up at the bound).
RECORDED_LIMITS = np.array([0.6, 1.8])
UNIFORM_HALF_WIDTH = np.sqrt(3.0)  # a uniform draw on +-sqrt(3) has std 1


class CommonRandomNumbers:
    """A generator for a batch whose rows come in groups that share their random numbers.

    Row i draws from stream `streams[i]`: `random`, `standard_normal` and `integers` with a
    size whose first entry is the number of rows draw one value (or row) per stream and
    give it to every row of that stream. Two runs of one episode, the human alone and the
    human with help, then see the same lapses and the same noise, so the difference
    between them is the help, not luck (common random numbers, a variance reduction).
    """

    def __init__(self, rng: np.random.Generator, streams):
        self.rng = rng
        self.streams = np.asarray(streams, dtype=np.int64)
        self.num_streams = int(self.streams.max()) + 1

    def _per_stream(self, size):
        size = (size,) if np.ndim(size) == 0 else tuple(size)
        if size[0] != len(self.streams):
            raise ValueError(f"draws of size {size} for a batch of {len(self.streams)} rows: the "
                             "first size must be the number of rows")
        return (self.num_streams,) + size[1:]

    def random(self, size):
        return self.rng.random(self._per_stream(size))[self.streams]

    def standard_normal(self, size):
        return self.rng.standard_normal(self._per_stream(size))[self.streams]

    def integers(self, low, high, size):
        return self.rng.integers(low, high, size=self._per_stream(size))[self.streams]


class ExpertDriver:
    """The scenario's scripted expert for each episode's goal, noise included."""

    def __init__(self, scenario: str, goals, rng, noise: bool = True):
        self.scenario = scenario
        self.goals = np.asarray(goals, dtype=np.int64)
        self.expert = get_expert(scenario)
        self.rng = rng
        self.noise = noise

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.expert(obs, self.goals, self.rng, noise=self.noise)


# ---- the person who only steers (lanechange, circularroad) ------------------------------
@dataclass(frozen=True)
class SteeringHumanTraits:
    """A person who only steers: how late they see, how much misalignment they let be, and
    how often and how long they look away."""

    reaction_delay: float = 0.3  # s: a two-choice visual reaction (left or right?) and the press
    heading_tolerance: float = 0.05  # rad, about 3 degrees: smaller misalignments go unnoticed
    lapse_interval: float = 5.0  # s: on average one glance away from the screen this often ...
    # ... lasting about a second, as glances away from a road do; the hands stay as they were
    # (a held key stays held), as drivers hold the wheel still while they look away.
    lapse_duration: tuple[float, float] = (0.5, 1.5)  # s


class SteeringKeyboardHuman:
    """A person at the keyboard steering towards each episode's goal.

    Steering, per episode and step:
    - the person sees the road `reaction_delay` seconds late (the observation of that many
      steps ago; the start until then);
    - they hold the arrow towards the expert's aim point, +-KEY_STEERING, only when the
      heading is off by more than `heading_tolerance`, i.e. when the expert would steer
      the same way with the heading `heading_tolerance` to either side; otherwise they
      release the keys (steering 0);
    - a lapse (looking away) starts with probability dt / `lapse_interval` per step and
      lasts a uniform `lapse_duration` seconds; during it the keys stay as they were.
    Throttle: the scripted driver's (noisy) throttle at the current observation, which the
    course gives a human who only steers.
    """

    def __init__(self, scenario: str, goals, rng, traits: SteeringHumanTraits = SteeringHumanTraits()):
        if scenario not in STEERING_ONLY_SCENARIOS:
            raise ValueError(f"the steering human drives in {' and '.join(STEERING_ONLY_SCENARIOS)} "
                             f"(where a human only steers), not in {scenario!r}")
        reaction_delay, heading_tolerance = traits.reaction_delay, traits.heading_tolerance
        lapse_interval, lapse_duration = traits.lapse_interval, traits.lapse_duration
        if not (reaction_delay >= 0 and heading_tolerance >= 0 and lapse_interval > 0
                and 0 <= lapse_duration[0] <= lapse_duration[1]):
            raise ValueError(f"reaction_delay={reaction_delay}, heading_tolerance={heading_tolerance} "
                             f"and lapse_duration={lapse_duration} must be >= 0 (the duration a "
                             f"(shortest, longest) pair) and lapse_interval={lapse_interval} > 0")
        self.scenario = scenario
        self.goals = np.asarray(goals, dtype=np.int64)
        self.rng = rng
        self.traits = traits
        self.expert = get_expert(scenario)
        self.heading_index = SCENARIOS[scenario].column("heading")
        self.delay_steps = int(round(reaction_delay / DT))
        self.heading_tolerance = heading_tolerance
        self.lapse_probability = DT / lapse_interval
        self.lapse_steps = (int(round(lapse_duration[0] / DT)), int(round(lapse_duration[1] / DT)))
        n = len(self.goals)
        self._seen = deque(maxlen=self.delay_steps + 1)
        self.keys = np.zeros(n)  # the steering the keys held give
        self.lapse_left = np.zeros(n, dtype=np.int64)
        self.lapsing = np.zeros(n, dtype=bool)  # whether the last act() was in a lapse

    def key_press(self, obs: np.ndarray) -> np.ndarray:
        """-1, 0 or +1 per episode: the arrow a person who sees `obs` holds."""
        turns = []
        for offset in (self.heading_tolerance, -self.heading_tolerance):
            seen = np.array(obs, dtype=np.float64)
            seen[:, self.heading_index] += offset
            turns.append(np.sign(self.expert(seen, self.goals, noise=False)[:, 0]))
        return np.where(turns[0] == turns[1], turns[0], 0.0)

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        if not self._seen:
            self._seen.extend([obs] * (self.delay_steps + 1))
        else:
            self._seen.append(obs)
        n = len(obs)
        # Draw for every row each step, so that rows sharing a stream stay in step.
        starts = self.rng.random(n) < self.lapse_probability
        durations = self.rng.integers(self.lapse_steps[0], self.lapse_steps[1] + 1, size=n)
        starting = (self.lapse_left == 0) & starts
        self.lapse_left = np.where(starting, durations, self.lapse_left)
        self.lapsing = self.lapse_left > 0
        attending = KEY_STEERING * self.key_press(self._seen[0])
        self.keys = np.where(self.lapsing, self.keys, attending)
        self.lapse_left = np.maximum(self.lapse_left - 1, 0)
        throttle = self.expert(obs, self.goals, self.rng, noise=True)[:, 1]
        return np.stack([self.keys, throttle], axis=1)


# ---- the keyboard human of the intersection ---------------------------------------------
@dataclass(frozen=True)
class PerGoal:
    """A trait that depends on the goal: a (low, high) range for each goal that has it."""

    left: tuple[float, float] | None = None
    straight: tuple[float, float] | None = None
    right: tuple[float, float] | None = None


@dataclass(frozen=True)
class IntersectionHumanTraits:
    """A person at the keyboard in the intersection, as the course's demonstrators drove
    (see `IntersectionKeyboardHuman`). Every number describes people or their hands; each
    (low, high) pair is the range a trait is drawn from, uniformly, once per drive: people
    differ, and one person differs from drive to drive."""

    reaction: tuple[float, float] = (0.2, 0.4)  # s: seeing a change and pressing or releasing a key
    start_wait: tuple[float, float] = (0.2, 0.9)  # s before the first key of a drive: finding the keys
    look_ahead: tuple[float, float] = (3.0, 6.0)  # m, plus look_ahead_time * speed: where one looks
    look_ahead_time: tuple[float, float] = (0.6, 1.2)  # s
    press_error: tuple[float, float] = (0.05, 0.09)  # rad: a heading this far off the aim starts a press ...
    release_error: tuple[float, float] = (0.0, 0.03)  # rad: ... which ends once the error is this small
    lane_aim: float = 0.15  # m (std): where one takes the lane's centre to be, per drive
    # The path a person means to take through a turn: the radius of their arc and where in
    # the exit lane they mean to end up. Full lock (+-0.5) turns the car's centre on a 7.6 m
    # circle, but its slip angle (0.26 rad) points it inwards the moment the key goes down,
    # so a quarter turn held at full lock takes only about 5.5 m forward (and 9.5 m
    # sideways). The course's left turns are taps (presses of 3 steps, 90%: 15) on a wider
    # arc; its right turns are long holds (90%: 27 steps), on the arc full lock drives.
    turn_radius: PerGoal = PerGoal(left=(7.6, 9.0), right=(5.5, 6.5))  # m
    turn_look: tuple[float, float] = (0.3, 0.55)  # x the radius: how far along a turn one looks, into it ...
    exit_look: float = 2.0  # ... and out of it, once past the arc's middle, up to this many times as far
    # A right turn passes the corner pedestrian on its inside: held at full lock from the
    # lane's centre it clears the pedestrian (by 0.5 m) only if it ends 0.75 m or more above
    # the exit lane's centre, so people end their right turns high and drift down afterwards.
    exit_offset: PerGoal = PerGoal(left=(-0.9, 0.7), right=(0.6, 1.6))  # m above the exit lane's centre
    # Some swing out first instead, from further back (the course's early right presses):
    right_swing_chance: float = 0.2  # the share of right drives that do ...
    right_swing_shift: tuple[float, float] = (0.7, 1.3)  # m: ... by this much ...
    swing_from: tuple[float, float] = (6.0, 15.0)  # m: ... from this far before the arc
    # Some, going left, move towards the road's centre line long before the turn:
    early_left_chance: float = 0.15  # the share of left drives that do ...
    early_left_shift: tuple[float, float] = (1.0, 2.0)  # m: ... by this much ...
    early_left_from: tuple[float, float] = (20.0, 45.0)  # m: ... from this far before the arc
    # Either move is on purpose: people steer to the new line, allowing less slack about it
    # than in lane keeping.
    move_over_tolerance: float = 0.3  # m
    # A key goes down or up part-way through a step in this share of presses and releases of
    # the steering keys (the step records the part held); the throttle's always show it.
    partial_steering_chance: float = 0.4
    steer_from_speed: float = 1.0  # m/s: below it no steering press starts
    lane_tolerance: tuple[float, float] = (0.6, 1.4)  # m off the lane's centre that a person lets be
    wrong_key_chance: float = 0.01  # chance that a steering press starts on the wrong arrow ...
    wrong_key_steps: tuple[int, int] = (1, 2)  # ... noticed and corrected this many steps later
    # Speeds a person aims for, m/s: on the road, at the crossing (and through a turn), and
    # on the way out. Someone who means to turn drives slower from the start; going
    # straight, most slow down for the crossing and its pedestrians.
    cruise_speed: PerGoal = PerGoal(left=(5.0, 9.0), straight=(6.5, 11.0), right=(4.5, 8.0))
    crossing_speed: PerGoal = PerGoal(left=(5.0, 9.0), straight=(3.0, 7.0), right=(4.0, 7.5))
    exit_speed: tuple[float, float] = (8.0, 15.0)
    speed_slack: tuple[float, float] = (0.2, 1.0)  # m/s under the aim before pressing Up again
    brake_slack: tuple[float, float] = (0.3, 1.0)  # m/s over the aim before braking
    brake_from: tuple[float, float] = (-26.0, -10.0)  # m before the crossing (y - iy) where one gets ready to slow
    # People brake in taps, then look again; a tap lasts about this share of the time
    # braking would take to shed the whole excess speed (at the key's -1.5 m/s^2).
    brake_tap: tuple[float, float] = (0.3, 0.9)
    hesitation_chance: float = 0.08  # chance per drive of slowing almost to a stop before the crossing
    hesitation_wait: tuple[float, float] = (0.5, 2.0)  # s waited there, once stopped: ...
    stopped_speed: float = 0.3  # m/s ... slower than this
    lapse_interval: float = 8.0  # s: on average one glance away ...
    lapse_duration: tuple[float, float] = (0.2, 0.8)  # s: ... this long, the keys held as they were
    # The recorded action is the key plus noise (the course's files: +-0.5 with noise,
    # clipped only when applied). Steering noise has two parts. A resting hand jitters a
    # little, almost independently from step to step; motor noise grows with the activity
    # of the hand (signal-dependent noise) and is slower, a hand drifting as it works the
    # keys: its std is steering_noise_active x the recent share of time a steering key was
    # down. Each is an AR(1) process with the given step-to-step correlation.
    steering_noise_rest: float = 0.007
    steering_rest_correlation: float = 0.2
    steering_noise_active: float = 0.1
    steering_active_correlation: float = 0.95
    steering_activity_time: float = 1.5  # s over which "recent" is taken
    throttle_noise: float = 0.22  # throttle: white normal noise of this std around each key level


class Hesitation(IntEnum):
    """Where a hesitant drive is in its stop before the crossing."""

    AHEAD = 0  # not near the crossing yet
    STOPPING = 1  # slowing to a stop
    WAITING = 2  # stopped, waiting
    DONE = 3  # gone on (after waiting, or rolling on past a missed stop)


def _fold(values: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """Values reflected back into [-limits, limits] (once: noise is small against them)."""
    values = np.where(values > limits, 2 * limits - values, values)
    return np.where(values < -limits, -2 * limits - values, values)


def _uniform(rng, bounds, n: int) -> np.ndarray:
    low, high = bounds
    return low + (high - low) * rng.random(n)


class IntersectionKeyboardHuman:
    """A person driving the intersection with the arrow keys, as the course's demonstrators
    did: steering 0 or +-0.5, throttle 0 or +-1.5, each recorded with noise.

    Per drive the person has traits drawn once from the ranges of `traits` (reaction
    time, where they look, how large an error they tolerate, the speeds they like, the arc
    they mean to drive through a turn). Per step, on what they saw `reaction` seconds ago:
    - steering: they look at a point `look_ahead` metres ahead on the path they mean to
      drive (up the lane, an arc, out along the exit lane) and hold the arrow towards it
      while the heading is off by more than `press_error`, releasing it once the error is
      below `release_error`. With the delay this gives short taps, long holds in tight
      turns, overshoots corrected by a press the other way, and drift in the lane until it
      is large enough to notice. A press starts on the wrong arrow now and then.
    - throttle: Up while slower than the speed they aim for (cruise, then the crossing or
      the turn, then the exit), nothing while coasting, Down in taps when too fast before
      the crossing. A few drives stop almost dead before the crossing, wait, and go on (or,
      still rolling as the crossing begins, drive on).
    - lapses: now and then they look away; the keys stay as they were.
    - the first key of a drive comes after a moment of finding the keys.
    The action is the keys plus motor noise (for steering a resting jitter plus a slower
    part that grows with recent key presses; white for throttle), folded back into the
    course's recorded range (steering +-0.6, throttle +-1.8); a step in which a key went
    down or up records the part of the step it was held. The values are as recorded, not
    clipped to the keyboard's limits: the environment clips them.
    """

    def __init__(self, goals, rng, traits: IntersectionHumanTraits = IntersectionHumanTraits()):
        self.goals = np.asarray(goals, dtype=np.int64)
        self.rng = rng
        self.traits = t = traits
        n = len(self.goals)

        def per_goal(ranges: PerGoal) -> np.ndarray:
            """Each drive's draw from its goal's range (0 where its goal has none); a goal
            with a range draws for every drive, one without draws nothing."""
            draws = [np.zeros(n) if bounds is None else _uniform(rng, bounds, n)
                     for bounds in (ranges.left, ranges.straight, ranges.right)]
            return np.stack(draws)[self.goals, np.arange(n)]

        self.reaction = np.round(_uniform(rng, t.reaction, n) / DT).astype(np.int64)
        self.start_wait = np.round(_uniform(rng, t.start_wait, n) / DT).astype(np.int64)
        self.look_ahead = _uniform(rng, t.look_ahead, n)
        self.look_ahead_time = _uniform(rng, t.look_ahead_time, n)
        self.press_error = _uniform(rng, t.press_error, n)
        self.release_error = _uniform(rng, t.release_error, n)
        self.turn = np.array([1.0, 0.0, -1.0])[self.goals]  # +1 left, -1 right, 0 straight
        self.radius = per_goal(t.turn_radius)
        self.turn_look = _uniform(rng, t.turn_look, n)
        self.lane_tolerance = _uniform(rng, t.lane_tolerance, n)
        self.lane_x = RIGHT_LANE_X + t.lane_aim * rng.standard_normal(n)
        early_left = (self.turn > 0) & (rng.random(n) < t.early_left_chance)
        right_swing = (self.turn < 0) & (rng.random(n) < t.right_swing_chance)
        self.swing = np.where(right_swing, _uniform(rng, t.right_swing_shift, n),
                              early_left * _uniform(rng, t.early_left_shift, n))
        self.swing_from = np.where(early_left, _uniform(rng, t.early_left_from, n),
                                   _uniform(rng, t.swing_from, n))
        # The slack about the line one moves over to (no move: the lane's own slack).
        self.swing_tolerance = np.where(early_left | right_swing,
                                        np.minimum(self.lane_tolerance, t.move_over_tolerance),
                                        self.lane_tolerance)
        exit_offset = per_goal(t.exit_offset)
        self.exit_lane = np.where(self.turn > 0, LANE_OFFSET, -LANE_OFFSET)
        self.exit_y = self.exit_lane + exit_offset  # where the arc they mean to drive ends
        self.cruise_speed = per_goal(t.cruise_speed)
        self.crossing_speed = per_goal(t.crossing_speed)
        self.exit_speed = _uniform(rng, t.exit_speed, n)
        self.speed_slack = _uniform(rng, t.speed_slack, n)
        self.brake_slack = _uniform(rng, t.brake_slack, n)
        self.brake_from = _uniform(rng, t.brake_from, n)
        self.hesitates = rng.random(n) < t.hesitation_chance
        self.hesitation_wait = np.round(_uniform(rng, t.hesitation_wait, n) / DT).astype(np.int64)
        # What changes from step to step.
        self.step_count = 0
        self._seen = deque(maxlen=int(np.round(t.reaction[1] / DT)) + 1)
        self._keys_held = deque([np.zeros(n)], maxlen=int(np.round(t.reaction[1] / DT)))
        self.steering_key = np.zeros(n)  # -1, 0, +1
        self.throttle_key = np.zeros(n)
        self.recorded_keys = np.zeros((n, 2))  # the key part of the last recorded action
        self.brake_left = np.zeros(n, dtype=np.int64)  # steps left in the current brake tap
        self.brake_pause = np.zeros(n, dtype=np.int64)  # steps until the speed is judged again
        self.hesitation = np.full(n, Hesitation.AHEAD, dtype=np.int64)  # a Hesitation per drive
        self.waited = np.zeros(n, dtype=np.int64)
        self.lapse_left = np.zeros(n, dtype=np.int64)
        self.wrong_left = np.zeros(n, dtype=np.int64)  # steps a wrong press is still held
        self.steering_activity = np.zeros(n)
        self.steering_noise = np.zeros((n, 2))  # the resting and the active part

    # -- what the person means to drive --
    def aim_point(self, x, y_rel, look, on_exit):
        """The point `look` metres ahead along each drive's intended path, relative
        coordinates (x, y - iy). The path: up the lane at x = lane_x, a quarter circle of
        `radius` turning towards the goal and ending at y = exit_y, then out along the exit
        lane (straight: the lane alone). `on_exit`: `past_arc_middle(x)`. Also returns
        whether each drive is in its turn (on the arc or past its middle)."""
        turn, radius, tolerance = self.turn, self.radius, self.lane_tolerance
        turning = turn != 0
        cy = self.exit_y - radius  # the arc's centre ...
        swinging = y_rel > cy - self.swing_from
        approach_x = self.lane_x - swinging * self.swing
        cx = self.arc_centre_x(approach_x)  # ... and its x
        # Within `lane_tolerance` of a lane's centre people are content: they look straight
        # down the lane from where they are.
        lane_tolerance = np.where(swinging, self.swing_tolerance, tolerance)
        lane_x = approach_x + np.clip(x - approach_x, -lane_tolerance, lane_tolerance)
        exit_y = self.exit_lane + np.clip(y_rel - self.exit_lane, -tolerance, tolerance)
        # How far along the path the car is (0 where the arc begins).
        angle = np.arctan2(y_rel - cy, turn * (x - cx) + (~turning))
        on_arc = turning & (y_rel >= cy) & ~on_exit
        along = np.where(on_arc, radius * np.clip(angle, 0, np.pi / 2), y_rel - cy)
        along = np.where(on_exit, radius * np.pi / 2 + turn * (cx - x), along)
        target = along + look
        arc_angle = np.clip(target / np.where(turning, radius, 1.0), 0, np.pi / 2)
        aim_x = np.where(target <= 0, lane_x, cx + turn * radius * np.cos(arc_angle))
        aim_y = np.where(target <= 0, cy + target, cy + radius * np.sin(arc_angle))
        beyond = turning & (target > radius * np.pi / 2)
        aim_x = np.where(beyond, cx - turn * (target - radius * np.pi / 2), aim_x)
        aim_y = np.where(beyond, exit_y, aim_y)
        straight = ~turning
        aim_x = np.where(straight, lane_x, aim_x)
        aim_y = np.where(straight, y_rel + look, aim_y)
        return aim_x, aim_y, on_arc | on_exit

    def arc_centre_x(self, approach_x):
        """x of the centre of the arc each turning drive means to take from `approach_x`."""
        return approach_x - self.turn * self.radius

    def past_arc_middle(self, x) -> np.ndarray:
        """Whether each turning drive is past its arc's middle (beyond its centre's x), on its
        way out of the turn."""
        return (self.turn != 0) & (self.turn * (self.arc_centre_x(self.lane_x - self.swing) - x) >= 0)

    def _seen_obs(self) -> np.ndarray:
        """What each person sees now: the observation `reaction` steps ago."""
        history = np.stack(list(self._seen))  # (k, N, 5), oldest first
        back = np.minimum(self.reaction, len(history) - 1)
        return history[len(history) - 1 - back, np.arange(len(self.goals))]

    def _turn_since_seen(self, speed) -> np.ndarray:
        """How far the steering keys held since the seen observation turned the car."""
        keys = np.stack(list(self._keys_held))  # (k, N), oldest first
        recent = np.arange(len(keys))[::-1][:, None] < self.reaction[None, :]
        beta = np.arctan(0.5 * np.tan(KEY_STEERING_INTERSECTION * keys))
        return np.sum(recent * speed * DT / HALF_WHEELBASE * np.sin(beta), axis=0)

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        n = len(obs)
        self._seen.append(obs)
        seen = self._seen_obs()
        x, y, speed, heading, intersection_y = IntersectionScenario.entries(
            seen, "x", "y", "speed", "heading", "intersection_y")
        y_rel = y - intersection_y
        rng, t = self.rng, self.traits
        # Draws for every row each step, in a fixed order: a seeded run repeats exactly.
        lapse_start = rng.random(n) < DT / t.lapse_interval
        lapse_steps = np.round(_uniform(rng, t.lapse_duration, n) / DT).astype(np.int64)
        wrong_key = rng.random(n) < t.wrong_key_chance
        wrong_steps = rng.integers(t.wrong_key_steps[0], t.wrong_key_steps[1] + 1, size=n)
        brake_share = _uniform(rng, t.brake_tap, n)
        press_part = rng.random((n, 2))
        press_part[:, 0] = np.where(rng.random(n) < t.partial_steering_chance, press_part[:, 0], 1.0)
        steering_shock = UNIFORM_HALF_WIDTH * (2 * rng.random((n, 2)) - 1)
        throttle_shock = rng.standard_normal(n)

        # Steering: towards the point looked at, with a dead band.
        look = self.look_ahead + self.look_ahead_time * speed
        # Into a turn people look at the curve close ahead, not far along it: this keeps the
        # right turn from cutting into the corner pedestrian. Coming out of it, they look
        # further down the new road again.
        near_turn = (self.turn != 0) & (y_rel > self.exit_y - self.radius - look)
        turned = self.past_arc_middle(x)
        turn_look = self.turn_look * self.radius
        turn_look = np.where(turned, t.exit_look * turn_look, turn_look)
        look = np.where(near_turn, np.minimum(look, turn_look), look)
        aim_x, aim_y, in_turn = self.aim_point(x, y_rel, look, turned)

        # People glance away where the road asks nothing of them: not in a turn, not while
        # steering.
        awake = self.step_count >= self.start_wait
        calm = awake & (self.steering_key == 0) & ~(near_turn & ~turned)
        self.lapse_left = np.where((self.lapse_left == 0) & lapse_start & calm, lapse_steps,
                                   self.lapse_left)
        attending = awake & (self.lapse_left == 0)
        # People make up for their own delay: they know which keys they held since what
        # they see happened, and expect the car to have turned by that much (a forward
        # model of the car driven by a copy of their own commands).
        expected_heading = heading + self._turn_since_seen(speed)
        error = wrap_angle(np.arctan2(aim_y - y_rel, aim_x - x) - expected_heading)
        key = self.steering_key
        # A press starts only while the car moves: at a standstill steering shows nothing.
        new_key = np.where((np.abs(error) > self.press_error) & (speed > t.steer_from_speed),
                           np.sign(error), key)
        new_key = np.where((key != 0) & (key * error < self.release_error), 0.0, new_key)
        # A press on the wrong arrow is felt and corrected within a step or two.
        slip = (key == 0) & (new_key != 0) & wrong_key & attending
        new_key = np.where(slip, -new_key, new_key)
        steering_free = attending & (self.wrong_left == 0)
        self.steering_key = np.where(steering_free, new_key, key)
        self._keys_held.append(self.steering_key.copy())
        self.wrong_left = np.where(slip & steering_free, wrong_steps,
                                   np.maximum(self.wrong_left - attending, 0))

        # Throttle: the speed aimed for, by where the car is.
        before_crossing = y_rel < 0
        aim_speed = np.where(y_rel < self.brake_from, self.cruise_speed, self.crossing_speed)
        aim_speed = np.where(self.turn == 0, np.where(before_crossing, aim_speed, self.exit_speed),
                             np.where(turned, self.exit_speed, aim_speed))
        # A hesitant drive stops almost dead once near the crossing, waits, and goes on. One
        # still rolling when it reaches the crossing has missed its stop and drives on: nobody
        # stops in the middle of a crossing, or coasts on aiming to.
        near = self.hesitates & (y_rel >= self.brake_from) & before_crossing & ~in_turn
        hesitation = self.hesitation
        hesitation = np.where(near & (hesitation == Hesitation.AHEAD), Hesitation.STOPPING, hesitation)
        hesitation = np.where((hesitation == Hesitation.STOPPING) & (speed < t.stopped_speed),
                              Hesitation.WAITING, hesitation)
        missed_stop = (hesitation == Hesitation.STOPPING) & (y_rel >= CROSSING_EDGE)
        hesitation = np.where(missed_stop, Hesitation.DONE, hesitation)
        self.waited += (hesitation == Hesitation.WAITING) & attending
        hesitation = np.where((hesitation == Hesitation.WAITING) & (self.waited >= self.hesitation_wait),
                              Hesitation.DONE, hesitation)
        self.hesitation = hesitation
        aim_speed = np.where(hesitation == Hesitation.STOPPING, 0.0, aim_speed)
        stopped = hesitation == Hesitation.WAITING

        # Down in taps when too fast before the crossing, Up while too slow, else coast.
        tapping = self.brake_left > 0
        may_brake = (~tapping & (self.brake_pause == 0) & (y_rel >= self.brake_from)
                     & (y_rel < CROSSING_EDGE) & ~in_turn & (speed > aim_speed + self.brake_slack))
        excess_steps = (speed - aim_speed) / ((KEY_THROTTLE + CAR_FRICTION) * DT)
        brake_tap = np.maximum(np.round(brake_share * excess_steps), 1).astype(np.int64)
        holding_up = (self.throttle_key > 0) & (speed < aim_speed)
        up = ~stopped & ((speed < aim_speed - self.speed_slack) | holding_up)
        new_throttle = np.where(tapping | may_brake, -1.0, np.where(up, 1.0, 0.0))
        tap_left = np.where(may_brake, brake_tap, self.brake_left) - (tapping | may_brake)
        self.throttle_key = np.where(attending, new_throttle, self.throttle_key)
        tap_ended = attending & (tapping | may_brake) & (tap_left == 0)
        self.brake_pause = np.where(tap_ended, self.reaction + 1,
                                    np.maximum(self.brake_pause - attending, 0))
        self.brake_left = np.where(attending, tap_left, self.brake_left)

        # What is recorded: the keys (a step where one changed gets part of it) plus noise.
        keys = np.stack([KEY_STEERING_INTERSECTION * self.steering_key,
                         KEY_THROTTLE * self.throttle_key], axis=1)
        changed = keys != self.recorded_keys
        recorded = np.where(changed, self.recorded_keys + (keys - self.recorded_keys) * press_part,
                            keys)
        self.recorded_keys = keys
        pressed = np.abs(self.steering_key)
        self.steering_activity += (pressed - self.steering_activity) * DT / t.steering_activity_time
        rho = np.array([t.steering_rest_correlation, t.steering_active_correlation])
        self.steering_noise = rho * self.steering_noise + np.sqrt(1 - rho ** 2) * steering_shock
        recorded[:, 0] += (t.steering_noise_rest * self.steering_noise[:, 0]
                           + t.steering_noise_active * self.steering_activity * self.steering_noise[:, 1])
        recorded[:, 1] += t.throttle_noise * throttle_shock
        recorded = _fold(recorded, RECORDED_LIMITS)
        self.lapse_left = np.maximum(self.lapse_left - 1, 0)
        self.step_count += 1
        return recorded


def keyboard_human(scenario: str, goals, rng, traits=None):
    """The simulated keyboard human of a scenario: `IntersectionKeyboardHuman` in the
    intersection (it steers and throttles), `SteeringKeyboardHuman` elsewhere (it steers;
    the scripted driver gives the throttle, as the course gives a human who only steers).
    `traits`: that driver's traits (`IntersectionHumanTraits` or `SteeringHumanTraits`;
    default: the project's person)."""
    kind = IntersectionHumanTraits if scenario == "intersection" else SteeringHumanTraits
    if traits is None:
        traits = kind()
    elif not isinstance(traits, kind):
        raise TypeError(f"the keyboard human of {scenario!r} takes {kind.__name__}, "
                        f"not {type(traits).__name__}")
    if scenario == "intersection":
        return IntersectionKeyboardHuman(goals, rng, traits)
    return SteeringKeyboardHuman(scenario, goals, rng, traits)


DRIVERS = {"expert": ExpertDriver, "human": keyboard_human}


def make_driver(name: str, scenario: str, goals, rng, **options):
    """A simulated driver by name, 'expert' or 'human', for N episodes of `scenario`.
    `options` go to the driver: `noise=False` for the expert, `traits=` for the human."""
    if name not in DRIVERS:
        raise ValueError(f"unknown driver {name!r}: choose one of {', '.join(DRIVERS)}")
    if scenario not in SCENARIOS:
        raise ValueError(f"unknown scenario {scenario!r}: choose one of {', '.join(SCENARIOS)}")
    return DRIVERS[name](scenario, goals, rng, **options)


def draw_episode_goals(scenario: str, episodes: int, seed: int, goal: str | None = None) -> np.ndarray:
    """The simulated driver's goal index in each episode: `goal` in every one, or drawn
    per episode from a generator seeded by `seed` (the scripts' and the report's rule)."""
    names = SCENARIOS[scenario].goals
    if goal is not None:
        return np.full(episodes, names.index(goal))
    return np.random.default_rng(seed).integers(len(names), size=episodes)
