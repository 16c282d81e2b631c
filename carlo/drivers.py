"""Simulated human drivers for intent inference and shared autonomy (Problem 4).

A driver drives N episodes at once: `driver.act(obs)` takes the (N, obs_size) batch of
one step and returns (N, 2) `[steering, throttle]`. Each episode has its own goal
(`goals`, an (N,) array of goal indices), and all randomness comes from the generator the
driver was given, so a seeded run repeats exactly.

- `ExpertDriver`: the scripted expert of `carlo.experts`, the driver whose
  demonstrations the ILDIST networks imitate.
- `NoisyHumanDriver`: a believable imperfect human at the keyboard, for lanechange and
  circularroad (where a human only steers and the scripted driver gives the throttle).
- `IntersectionKeyboardHuman`: a person driving the intersection with the arrow keys, as
  the course's demonstrators did (steers and throttles; `KeyboardHuman` picks the right
  human for a scenario, the driver named 'human', or 'noisy' by its old name).

`CommonRandomNumbers` lets two rows of a batch draw the same random numbers, so that an
episode run twice (alone and assisted) meets the same lapses and the same noise.

These live in `carlo/` because they are pure NumPy on top of the experts: nothing here
imports TensorFlow.
"""
from __future__ import annotations

from collections import deque

import numpy as np

from .agents import CAR_FRICTION
from .experts import BANG_STEERING, HALF_WHEELBASE, get_expert, wrap_angle
from .scenarios import SCENARIOS
from .scenarios.base import DT, KEYBOARD_THROTTLE_LIMIT, LANE_MARKER_WIDTH, LANE_WIDTH
from .scenarios.intersection import LANE_OFFSET, RIGHT_LANE_X, IntersectionScenario

# The scenarios where a human only steers (the scripted driver gives the throttle, as in
# the course): the noisy human drives these, and shared autonomy assists in them.
STEERING_ONLY_SCENARIOS = ("lanechange", "circularroad")

# The simulated keyboard human. Each value describes people, not the task:
KEY_STEERING = BANG_STEERING  # an arrow key gives the keyboard limit, +-0.15 (spec section 3)
REACTION_DELAY = 0.3  # s: a two-choice visual reaction (left or right?) plus the key press
HEADING_TOLERANCE = 0.05  # rad, about 3 degrees: smaller misalignments go unnoticed
LAPSE_INTERVAL = 5.0  # s: on average one glance away from the screen every 5 s ...
LAPSE_DURATION = (0.5, 1.5)  # s: ... lasting about a second, as glances away from a road do;
# during it the hands stay as they were (a held key stays held), as drivers hold the
# steering wheel still while they look away.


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


class NoisyHumanDriver:
    """A human at the keyboard steering towards each episode's goal.

    Steering, per episode and step:
    - the human sees the road `reaction_delay` seconds late (the observation of that many
      steps ago; the start until then);
    - they hold the arrow towards the expert's aim point, +-`key_steering`, only when the
      heading is off by more than `heading_tolerance`, i.e. when the expert would steer
      the same way with the heading `heading_tolerance` to either side; otherwise they
      release the keys (steering 0);
    - a lapse (looking away) starts with probability dt / `lapse_interval` per step and
      lasts a uniform `lapse_duration` seconds; during it the keys stay as they were.
    Throttle: the scripted driver's (noisy) throttle at the current observation, which the
    course gives a human who only steers.
    """

    def __init__(self, scenario: str, goals, rng,
                 reaction_delay: float = REACTION_DELAY, heading_tolerance: float = HEADING_TOLERANCE,
                 lapse_interval: float = LAPSE_INTERVAL, lapse_duration=LAPSE_DURATION,
                 key_steering: float = KEY_STEERING):
        if scenario not in STEERING_ONLY_SCENARIOS:
            raise ValueError(f"the noisy human driver steers in {' and '.join(STEERING_ONLY_SCENARIOS)} "
                             f"(where a human only steers), not in {scenario!r}")
        if not (reaction_delay >= 0 and heading_tolerance >= 0 and lapse_interval > 0
                and 0 <= lapse_duration[0] <= lapse_duration[1]):
            raise ValueError(f"reaction_delay={reaction_delay}, heading_tolerance={heading_tolerance} "
                             f"and lapse_duration={lapse_duration} must be >= 0 (the duration a "
                             f"(shortest, longest) pair) and lapse_interval={lapse_interval} > 0")
        self.scenario = scenario
        self.goals = np.asarray(goals, dtype=np.int64)
        self.rng = rng
        self.expert = get_expert(scenario)
        self.heading_index = SCENARIOS[scenario].column("heading")
        self.delay_steps = int(round(reaction_delay / DT))
        self.heading_tolerance = heading_tolerance
        self.lapse_probability = DT / lapse_interval
        self.lapse_steps = (int(round(lapse_duration[0] / DT)), int(round(lapse_duration[1] / DT)))
        self.key_steering = key_steering
        n = len(self.goals)
        self._seen = deque(maxlen=self.delay_steps + 1)
        self.keys = np.zeros(n)  # the steering the keys held give
        self.lapse_left = np.zeros(n, dtype=np.int64)
        self.lapsing = np.zeros(n, dtype=bool)  # whether the last act() was in a lapse

    def key_press(self, obs: np.ndarray) -> np.ndarray:
        """-1, 0 or +1 per episode: the arrow a human who sees `obs` holds."""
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
        attending = self.key_steering * self.key_press(self._seen[0])
        self.keys = np.where(self.lapsing, self.keys, attending)
        self.lapse_left = np.maximum(self.lapse_left - 1, 0)
        throttle = self.expert(obs, self.goals, self.rng, noise=True)[:, 1]
        return np.stack([self.keys, throttle], axis=1)


# ---- the keyboard human of the intersection ---------------------------------------------
# A person at the keyboard, as the course's demonstrators drove (see the docstring of
# IntersectionKeyboardHuman). Every number describes people or their keyboard; each
# (low, high) pair is the range a trait is drawn from, uniformly, once per drive: people
# differ, and one person differs from drive to drive.
KEY_STEERING_INTERSECTION = 0.5  # spec section 3: the intersection's keyboard steering
KEY_THROTTLE = KEYBOARD_THROTTLE_LIMIT  # +-1.5
HUMAN_REACTION = (0.2, 0.4)  # s: seeing a change and pressing or releasing a key
HUMAN_START_WAIT = (0.2, 0.9)  # s before the first key of a drive: finding the keys
HUMAN_LOOK_AHEAD = (3.0, 6.0)  # m, plus HUMAN_LOOK_AHEAD_TIME * speed: where one looks
HUMAN_LOOK_AHEAD_TIME = (0.6, 1.2)  # s
HUMAN_PRESS_ERROR = (0.05, 0.09)  # rad: a heading this far off the aim starts a press ...
HUMAN_RELEASE_ERROR = (0.0, 0.03)  # rad: ... which ends once the error is this small
HUMAN_LANE_AIM = 0.15  # m (std): where one takes the lane's centre to be, per drive
# The path a person means to take through a turn: the radius of their arc and where in the
# exit lane they mean to end up. Full lock (+-0.5) turns the car's centre on a 7.6 m circle,
# but its slip angle (0.26 rad) points it inwards the moment the key goes down, so a quarter
# turn held at full lock takes only about 5.5 m forward (and 9.5 m sideways). The course's
# left turns are taps (presses of 3 steps, 90%: 15) on a wider arc; its right turns are long
# holds (90%: 27 steps), on the arc full lock drives.
HUMAN_TURN_RADIUS = {"left": (7.6, 9.0), "right": (5.5, 6.5)}
HUMAN_TURN_LOOK = (0.3, 0.55)  # x the radius: how far along a turn one looks, into it ...
HUMAN_EXIT_LOOK = 2.0  # ... and out of it, once past the arc's middle, up to this many times as far
# A right turn passes the corner pedestrian on its inside: held at full lock from the lane's
# centre it clears the pedestrian (by 0.5 m) only if it ends 0.75 m or more above the exit
# lane's centre, so people end their right turns high and drift down afterwards.
HUMAN_EXIT_OFFSET = {"left": (-0.9, 0.7), "right": (0.6, 1.6)}  # m above the exit lane's centre
# Some swing out first instead, from further back (the course's early right presses).
HUMAN_RIGHT_SWING, HUMAN_RIGHT_TURN_SWING, HUMAN_SWING_FROM = 0.2, (0.7, 1.3), (6.0, 15.0)
# Some, going left, move towards the road's centre line long before the turn.
HUMAN_EARLY_LEFT, HUMAN_EARLY_LEFT_SHIFT, HUMAN_EARLY_LEFT_FROM = 0.15, (1.0, 2.0), (20.0, 45.0)
# Either move is on purpose: people steer to the new line, allowing less slack about it
# than in lane keeping.
HUMAN_MOVE_OVER_TOLERANCE = 0.3  # m
# A key goes down or up part-way through a step in this share of presses and releases of
# the steering keys (the step records the part held); the throttle's always show it.
HUMAN_PARTIAL_STEERING = 0.4
HUMAN_STEER_FROM_SPEED = 1.0  # m/s: below it no steering press starts
HUMAN_LANE_TOLERANCE = (0.6, 1.4)  # m off the lane's centre that a person lets be
HUMAN_WRONG_KEY = 0.01  # chance that a steering press starts on the wrong arrow ...
HUMAN_WRONG_KEY_STEPS = (1, 2)  # ... noticed and corrected this many steps later
# Speeds a person aims for, m/s: on the road, at the crossing (and through a turn), and on
# the way out. Someone who means to turn drives slower from the start; going straight, most slow down
# for the crossing and its pedestrians.
HUMAN_CRUISE_SPEED = {"left": (5.0, 9.0), "straight": (6.5, 11.0), "right": (4.5, 8.0)}
HUMAN_CROSSING_SPEED = {"left": (5.0, 9.0), "straight": (3.0, 7.0), "right": (4.0, 7.5)}
HUMAN_EXIT_SPEED = (8.0, 15.0)
HUMAN_SPEED_SLACK = (0.2, 1.0)  # m/s under the aim before pressing Up again
HUMAN_BRAKE_SLACK = (0.3, 1.0)  # m/s over the aim before braking
HUMAN_BRAKE_FROM = (-26.0, -10.0)  # m before the crossing (y - iy) where one gets ready to slow
# People brake in taps, then look again; a tap lasts about this share of the time braking
# would take to shed the whole excess speed (at the key's -1.5 m/s^2).
HUMAN_BRAKE_TAP = (0.3, 0.9)
CROSSING_EDGE = -(LANE_MARKER_WIDTH / 2 + LANE_WIDTH)  # y - iy where the crossing road begins
HUMAN_HESITATION = 0.08  # chance per drive of slowing almost to a stop before the crossing
HUMAN_HESITATION_WAIT = (0.5, 2.0)  # s waited there, once stopped: ...
HUMAN_STOPPED_SPEED = 0.3  # m/s ... slower than this
HUMAN_LAPSE_INTERVAL = 8.0  # s: on average one glance away ...
HUMAN_LAPSE_DURATION = (0.2, 0.8)  # s: ... this long, the keys held as they were
# The recorded action is the key plus noise (the course's files: +-0.5 with noise, clipped
# only when applied; bounded: throttle never beyond +-1.8, steering +-0.6).
# Steering noise has two parts. A resting hand jitters a little, almost independently from
# step to step; motor noise grows with the activity of the hand (signal-dependent noise)
# and is slower, a hand drifting as it works the keys: its std is STEERING_NOISE_ACTIVE x
# the recent share of time a steering key was down. Each is an AR(1) process with the
# given step-to-step correlation.
STEERING_NOISE_REST, STEERING_REST_CORRELATION = 0.007, 0.2
STEERING_NOISE_ACTIVE, STEERING_ACTIVE_CORRELATION = 0.1, 0.95
STEERING_ACTIVITY_TIME = 1.5  # s over which "recent" is taken
THROTTLE_NOISE_KEYS = 0.22  # throttle: white normal noise of this std around each key level
# The recorded [steering, throttle] stays within these bounds: noise past one is folded back
# (no pile-up at the bound).
RECORDED_LIMITS = np.array([0.6, 1.8])
UNIFORM_HALF_WIDTH = np.sqrt(3.0)  # a uniform draw on +-sqrt(3) has std 1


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

    Per drive the person has traits drawn once (reaction time, where they look, how large
    an error they tolerate, the speeds they like, the arc they mean to drive through a
    turn). Per step, on what they saw `reaction` seconds ago:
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

    def __init__(self, goals, rng):
        self.goals = np.asarray(goals, dtype=np.int64)
        self.rng = rng
        n = len(self.goals)
        names = ("left", "straight", "right")
        per_goal = lambda table: np.stack([_uniform(rng, table[name], n) if name in table  # noqa: E731
                                           else np.zeros(n) for name in names])[self.goals, np.arange(n)]
        self.reaction = np.round(_uniform(rng, HUMAN_REACTION, n) / DT).astype(np.int64)
        self.start_wait = np.round(_uniform(rng, HUMAN_START_WAIT, n) / DT).astype(np.int64)
        self.look_ahead = _uniform(rng, HUMAN_LOOK_AHEAD, n)
        self.look_ahead_time = _uniform(rng, HUMAN_LOOK_AHEAD_TIME, n)
        self.press_error = _uniform(rng, HUMAN_PRESS_ERROR, n)
        self.release_error = _uniform(rng, HUMAN_RELEASE_ERROR, n)
        self.turn = np.array([1.0, 0.0, -1.0])[self.goals]  # +1 left, -1 right, 0 straight
        self.radius = per_goal(HUMAN_TURN_RADIUS)
        self.turn_look = _uniform(rng, HUMAN_TURN_LOOK, n)
        self.lane_tolerance = _uniform(rng, HUMAN_LANE_TOLERANCE, n)
        self.lane_x = RIGHT_LANE_X + HUMAN_LANE_AIM * rng.standard_normal(n)
        early_left = (self.turn > 0) & (rng.random(n) < HUMAN_EARLY_LEFT)
        right_swing = (self.turn < 0) & (rng.random(n) < HUMAN_RIGHT_SWING)
        self.swing = np.where(right_swing, _uniform(rng, HUMAN_RIGHT_TURN_SWING, n),
                              early_left * _uniform(rng, HUMAN_EARLY_LEFT_SHIFT, n))
        self.swing_from = np.where(early_left, _uniform(rng, HUMAN_EARLY_LEFT_FROM, n),
                                   _uniform(rng, HUMAN_SWING_FROM, n))
        # The slack about the line one moves over to (no move: the lane's own slack).
        self.swing_tolerance = np.where(early_left | right_swing,
                                        np.minimum(self.lane_tolerance, HUMAN_MOVE_OVER_TOLERANCE),
                                        self.lane_tolerance)
        exit_offset = per_goal(HUMAN_EXIT_OFFSET)
        self.exit_lane = np.where(self.turn > 0, LANE_OFFSET, -LANE_OFFSET)
        self.exit_y = self.exit_lane + exit_offset  # where the arc they mean to drive ends
        self.cruise_speed = per_goal(HUMAN_CRUISE_SPEED)
        self.crossing_speed = per_goal(HUMAN_CROSSING_SPEED)
        self.exit_speed = _uniform(rng, HUMAN_EXIT_SPEED, n)
        self.speed_slack = _uniform(rng, HUMAN_SPEED_SLACK, n)
        self.brake_slack = _uniform(rng, HUMAN_BRAKE_SLACK, n)
        self.brake_from = _uniform(rng, HUMAN_BRAKE_FROM, n)
        self.hesitates = rng.random(n) < HUMAN_HESITATION
        self.hesitation_wait = np.round(_uniform(rng, HUMAN_HESITATION_WAIT, n) / DT).astype(np.int64)
        # What changes from step to step.
        self.step_count = 0
        self._seen = deque(maxlen=int(np.round(HUMAN_REACTION[1] / DT)) + 1)
        self._keys_held = deque([np.zeros(n)], maxlen=int(np.round(HUMAN_REACTION[1] / DT)))
        self.steering_key = np.zeros(n)  # -1, 0, +1
        self.throttle_key = np.zeros(n)
        self.recorded_keys = np.zeros((n, 2))  # the key part of the last recorded action
        self.brake_left = np.zeros(n, dtype=np.int64)  # steps left in the current brake tap
        self.brake_pause = np.zeros(n, dtype=np.int64)  # steps until the speed is judged again
        self.hesitation = np.zeros(n, dtype=np.int64)  # 0 not yet, 1 stopping, 2 waiting, 3 done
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
        rng = self.rng
        # Draws for every row each step, in a fixed order: a seeded run repeats exactly.
        lapse_start = rng.random(n) < DT / HUMAN_LAPSE_INTERVAL
        lapse_steps = np.round(_uniform(rng, HUMAN_LAPSE_DURATION, n) / DT).astype(np.int64)
        wrong_key = rng.random(n) < HUMAN_WRONG_KEY
        wrong_steps = rng.integers(HUMAN_WRONG_KEY_STEPS[0], HUMAN_WRONG_KEY_STEPS[1] + 1, size=n)
        brake_share = _uniform(rng, HUMAN_BRAKE_TAP, n)
        press_part = rng.random((n, 2))
        press_part[:, 0] = np.where(rng.random(n) < HUMAN_PARTIAL_STEERING, press_part[:, 0], 1.0)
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
        turn_look = np.where(turned, HUMAN_EXIT_LOOK * turn_look, turn_look)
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
        new_key = np.where((np.abs(error) > self.press_error) & (speed > HUMAN_STEER_FROM_SPEED),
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
        self.hesitation = np.where(near & (self.hesitation == 0), 1, self.hesitation)
        self.hesitation = np.where((self.hesitation == 1) & (speed < HUMAN_STOPPED_SPEED), 2,
                                   self.hesitation)
        missed_stop = (self.hesitation == 1) & (y_rel >= CROSSING_EDGE)
        self.hesitation = np.where(missed_stop, 3, self.hesitation)
        self.waited += (self.hesitation == 2) & attending
        self.hesitation = np.where((self.hesitation == 2) & (self.waited >= self.hesitation_wait),
                                   3, self.hesitation)
        aim_speed = np.where(self.hesitation == 1, 0.0, aim_speed)
        stopped = self.hesitation == 2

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
        self.steering_activity += (pressed - self.steering_activity) * DT / STEERING_ACTIVITY_TIME
        rho = np.array([STEERING_REST_CORRELATION, STEERING_ACTIVE_CORRELATION])
        self.steering_noise = rho * self.steering_noise + np.sqrt(1 - rho ** 2) * steering_shock
        recorded[:, 0] += (STEERING_NOISE_REST * self.steering_noise[:, 0]
                           + STEERING_NOISE_ACTIVE * self.steering_activity * self.steering_noise[:, 1])
        recorded[:, 1] += THROTTLE_NOISE_KEYS * throttle_shock
        recorded = _fold(recorded, RECORDED_LIMITS)
        self.lapse_left = np.maximum(self.lapse_left - 1, 0)
        self.step_count += 1
        return recorded


def KeyboardHuman(scenario: str, goals, rng, **options):
    """The simulated keyboard human of a scenario: `IntersectionKeyboardHuman` in the
    intersection (it steers and throttles), `NoisyHumanDriver` elsewhere (it steers; the
    scripted driver gives the throttle, as the course gives a human who only steers)."""
    if scenario == "intersection":
        return IntersectionKeyboardHuman(goals, rng, **options)
    return NoisyHumanDriver(scenario, goals, rng, **options)


# 'noisy' is the name the human had before it drove the intersection too.
DRIVERS = {"expert": ExpertDriver, "human": KeyboardHuman, "noisy": KeyboardHuman}


def make_driver(name: str, scenario: str, goals, rng, **options):
    """A simulated driver by name, 'expert' or 'human' ('noisy' is its old name), for N
    episodes of `scenario`."""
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
