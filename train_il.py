"""Behavior cloning (Problems 2(ii)-(iv), 3(i)): regress the expert's action on the observation.

    python train_il.py --scenario intersection --goal left

trains an MLP h(o) -> [steering, throttle] on data/<scenario>_<goal>.npy by minimizing a
range-weighted squared error, and saves policies/<scenario>_<goal>_IL.keras with its
training log beside it. `--goal all` trains one network on every goal's data stacked
(Problem 3(i)). `--restore` continues the saved policy with its optimizer state.

Without `--epochs` the default epochs end with the driving check: the policy drives 100
validation episodes of its own seeds, and at its bar (hri.targets) training is done;
below it, training goes on at `--lr`, checked every half of the default epochs, to 1000
epochs at most, so that a network that learns slower than ours trains longer. The log's
`validation` column holds each check's success rate. `--epochs N` trains exactly N epochs.

The handout's names: its `NN` is `build_model`, its `loss` is `loss_fn`, its `nn`'s
GradientTape step is `train_step`, and `nn`'s loop is the loop at the end of `main`.
"""
from hri import features, fitting, train_args, training_data
from hri.errors import reported
from hri.policy_files import policy_name

# Keras and TensorFlow are imported inside the functions, after the arguments are checked:
# a mistyped flag is said at once, not after the seconds TensorFlow takes to load.


# ---- the network: raw observation -> [steering, throttle] ----
def build_model(x_train, scenario: str, name: str):
    """The behavior-cloning network h(o) -> a, a keras.Model named `name`: raw observations
    (N, obs_size) in, actions (N, 2) [steering, throttle] out. x_train (N, obs_size), the
    training observations, sets the normalization. On Keras inputs (symbolic tensors) use
    keras.ops, not TensorFlow's tf ops, which Keras 3 refuses on them."""
    import keras

    # features.observation_features(obs, scenario, x_train) normalizes the observation
    # inside the model. Initialize the weights with keras.initializers.GlorotUniform()
    # (Problem 1(ii)), a new instance for each layer (or one seeded per layer): in Keras 3,
    # layers that share one unseeded instance start with identical weights.
    # Use the same network for every goal.
    # BEGIN SOLUTION 2(ii) il_model
    obs = keras.Input(shape=(x_train.shape[1],), name="obs")
    h = features.observation_features(obs, scenario, x_train)  # normalized inside the model
    for width in (64, 64):
        h = keras.layers.Dense(width, activation="relu",
                               kernel_initializer=keras.initializers.GlorotUniform())(h)
    action = keras.layers.Dense(2, kernel_initializer=keras.initializers.GlorotUniform(),
                                name="action")(h)
    return keras.Model(obs, action, name=name)
    # END SOLUTION


# ---- the loss: how far the network's actions are from the expert's ----
def loss_fn(y_true, y_pred):
    """The loss of a batch: y_true (N, 2), the expert's [steering, throttle], and y_pred
    (N, 2), the network's, both float32 tensors. Returns a scalar float32 tensor: the MEAN
    over the batch's N rows of each row's loss (not their sum: the checks require the batch
    twice over to cost what it costs once, and every row to count), 0 for a perfect
    prediction, more for an error in either action and for larger errors. Computed with
    TensorFlow operations on the tensors given, as training differentiates it. Steering
    spans -0.5..0.5 and throttle -2..1.5 (features.action_scale() is 1 / each range): weigh
    the two as you judge (Problem 2(ii)); the checks take any positive weights. Training
    traces it with batches of unknown size, where y_true.shape[0] is None: a batch size,
    where you need one, comes from tf.shape(y_true)[0]."""
    import tensorflow as tf

    # BEGIN SOLUTION 2(ii) il_loss
    # Squared error, each action dimension divided by its range. Steering spans 1.0
    # (-0.5..0.5) and throttle 3.5 (-2..1.5). Unscaled, an error of 10% of the range would
    # cost 12 times more in throttle than in steering, yet steering is what decides the turn
    # and what the car is least tolerant of. Dividing each error by its range weighs
    # steering 3.5^2 = 12.25 times more per unit, so both dimensions count by how far off
    # they are relative to what the car can do.
    weighted = (y_pred - y_true) * features.action_scale()  # each error / its action's range
    return tf.reduce_mean(tf.reduce_sum(tf.square(weighted), axis=1))
    # END SOLUTION


# ---- the training step: one GradientTape step on a batch, run inside the compiled epoch ----
def train_step(model, optimizer, loss_fn, inputs, targets):
    """One optimization step on a batch; returns its loss (a scalar: the batch's loss before
    this step's update). Computes loss_fn(targets, model(inputs, training=True)) under a
    tf.GradientTape, its gradients with respect to model.trainable_variables, and applies
    them once with `optimizer`. The tape watches the trainable variables by itself: no
    tape.watch on them (Keras 3 rejects Keras variables there)."""
    import tensorflow as tf

    # BEGIN SOLUTION 2(ii) il_step
    with tf.GradientTape() as tape:
        loss = loss_fn(targets, model(inputs, training=True))
    gradients = tape.gradient(loss, model.trainable_variables)
    optimizer.apply_gradients(zip(gradients, model.trainable_variables))
    return loss
    # END SOLUTION


def main(argv=None):
    """Train and save the policy the command line asks for."""
    # 240 epochs: with the recovery copies of a person's drives, goal `all` trains within
    # its minute.
    args = train_args.parse_args("IL", __doc__, epochs=240, lr=3e-3, lr_half_life=60, argv=argv)

    # ---- the data: the goal's demonstrations (every goal's for `all`). In the intersection
    # they are a person's drives, made fit to imitate (docs/human_driving.md says why) ----
    demos = training_data.load(args)  # with --drives N, each file's first N drives
    if args.scenario == "intersection":
        demos = demos.without_stopping_drives()  # they wait for reasons no observation shows
        demos = demos.from_first_key()  # each drive's rows before its first key press go
        # copies of the lane-keeping rows turned off course (half of them also moved
        # sideways), labelled with the steering that brings the car back
        demos = demos.with_recovery_rows(args.seed)
        print(demos.summary())  # a line per file: what was left out and added
    x_train, y_train = demos.observations(), demos.actions()

    # ---- the network and the training loop: every epoch one compiled pass of train_step
    # over the shuffled batches, then the log. fitting.Training keeps Adam, --restore, the
    # halving rate, checkpoints and Ctrl-C, and saves the policy as the block ends ----
    fitting.seed_everything(args.seed)
    model = build_model(x_train, args.scenario, policy_name(args.scenario, args.goal, "IL"))
    with fitting.Training(model, x_train, y_train, args, batch_size=4096) as training:
        train_epoch = training.compiled_epoch(train_step, loss_fn)
        for epoch in training.epochs():
            loss = train_epoch(training.shuffled(epoch))
            training.log(epoch, loss)


if __name__ == "__main__":
    with reported():
        main()
