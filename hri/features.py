"""What the three networks see and how their losses weigh the actions: an observation's
features (angles as (cos, sin), positions relative to the road, normalized inside the
model) and the actions' ranges.
"""
from __future__ import annotations

import numpy as np

from carlo.scenarios import SCENARIOS
from carlo.scenarios.circularroad import CircularroadScenario
from carlo.scenarios.intersection import RIGHT_LANE_X, IntersectionScenario

# Action ranges from the simulator's clipping (carlo/scenarios/base.py): steering [-0.5, 0.5],
# throttle [-2.0, 1.5]. Losses divide each action error by its range so that the two
# dimensions count alike although throttle spans 3.5 times as much as steering.
STEERING_RANGE = 1.0
THROTTLE_RANGE = 3.5


def action_scale():
    """[1 / STEERING_RANGE, 1 / THROTTLE_RANGE], the weights of the range-weighted squared
    error of train_il.py and train_coil.py, as a float32 constant made outside the compiled
    training step (which then captures it rather than folding it into its graph: the graph
    the shipped policies were trained with, so that retraining repeats them bit for bit)."""
    import tensorflow as tf

    with tf.init_scope():
        return tf.constant([1.0 / STEERING_RANGE, 1.0 / THROTTLE_RANGE])

# Entries of each observation that are angles (each scenario's angle_observations): they
# wrap at 2 pi (a right turn ends at heading 0 = 2 pi, the ring's angle goes all the way
# round), so the networks see them as (cos, sin) pairs, which are continuous.
ANGLE_COLUMNS = {name: tuple(cls.column(angle) for angle in cls.angle_observations)
                 for name, cls in SCENARIOS.items()}
# Angle differences the networks also see as (cos, sin). The ring road looks the same all
# the way round, so what the driver reacts to is the heading relative to the car's angle
# about the centre. From the separate (cos, sin) pairs a small network learns it only
# roughly, and its smoothed copy of the bang-bang driver then settles 0.5 m inside the
# outer lane's tolerance; given the difference it holds the lane like the expert.
RELATIVE_ANGLES = {"intersection": (), "lanechange": (),
                   "circularroad": ((CircularroadScenario.column("heading"),
                                     CircularroadScenario.column("angle")),)}
# Positions the networks see relative to the road, in place of the raw columns: what a
# driver reacts to is where the car is in its lane and how far the crossing is, not where
# the map happens to put them. The intersection's x becomes the offset from the lane's
# centre and y the distance past the crossing (y - intersection_y); the crossing's own
# height then says nothing more and is dropped. A network given raw y and iy must learn
# their difference from the data, and on a person's drives it learns it only roughly.
_X, _Y, _IY = (IntersectionScenario.column(name) for name in ("x", "y", "intersection_y"))
RELATIVE_POSITIONS = {
    "intersection": {"offset": (_X, RIGHT_LANE_X), "difference": (_Y, _IY), "replaced": (_X, _Y, _IY)},
}


def observation_features(obs, scenario: str, x_train: np.ndarray):
    """The normalized features of raw observations `obs` (a keras.Input), inside the model.

    Angle entries become (cos, sin); then a keras Normalization layer, adapted on the
    training observations, scales every feature to zero mean and unit variance. A saved
    policy therefore takes raw observations.
    """
    import keras

    normalize = keras.layers.Normalization(name="normalize")
    normalize.adapt(_angle_features(keras.ops.convert_to_tensor(x_train), scenario))
    return normalize(_angle_features(obs, scenario))


def _angle_features(obs, scenario: str):
    from keras import ops

    columns = []
    relative = RELATIVE_POSITIONS.get(scenario)
    if relative:
        k, origin = relative["offset"]
        a, b = relative["difference"]
        columns += [obs[:, k:k + 1] - origin, obs[:, a:a + 1] - obs[:, b:b + 1]]
    for k in range(obs.shape[-1]):
        if relative and k in relative["replaced"]:
            continue
        column = obs[:, k:k + 1]
        columns += [ops.cos(column), ops.sin(column)] if k in ANGLE_COLUMNS[scenario] else [column]
    for a, b in RELATIVE_ANGLES[scenario]:
        difference = obs[:, a:a + 1] - obs[:, b:b + 1]
        columns += [ops.cos(difference), ops.sin(difference)]
    return ops.concatenate(columns, axis=1)
