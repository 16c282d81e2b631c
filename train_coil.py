"""Conditional imitation learning (Problem 3(ii)-(iii)): one branched network for every goal.

    python train_coil.py --scenario intersection

trains the branched network of Codevilla et al. (2018), Fig. 3b, on every goal's data of
the scenario: a shared trunk reads the observation, one head per goal maps the trunk's
features to [steering, throttle], and the command u (the goal index of each row) picks
the head. Saves policies/<scenario>_all_CoIL.keras with its training log beside it. The
model takes [obs (N, obs_size) float32, u (N,) int32] and returns (N, 2). `--restore`
continues the saved policy with its optimizer state.

Without `--epochs` the default epochs end with the driving check: the policy drives 100
validation episodes of its own seeds under each command, and at every goal's bar
(hri.targets) training is done; below, training goes on at `--lr`, checked every half of
the default epochs, to 1000 epochs at most, so that a network that learns slower than ours
trains longer. The log's
`validation` column holds each check's success rate. `--epochs N` trains exactly N epochs.

The handout's names: its `NN` is `build_model`, its `loss` is `loss_fn`, its `nn`'s
GradientTape step is `train_step`, and `nn`'s loop is the loop at the end of `main`.
"""
from hri import features, fitting, train_args, training_data
from hri.errors import reported
from hri.policy_files import policy_name
import utils

# Keras and TensorFlow are imported inside the functions, after the arguments are checked:
# a mistyped flag is said at once, not after the seconds TensorFlow takes to load.


# ---- the network: shared trunk, one head per goal, u selects the head ----
def build_model(x_train, scenario: str, name: str):
    """The branched network of Codevilla et al. (2018), Fig. 3b, a keras.Model named `name`:
    inputs [obs (N, obs_size) float32 raw observations, u (N,) int32 the command, each row's
    goal index in utils.goals[scenario]], output (N, 2) [steering, throttle]. The observation
    goes through layers shared by every goal; then one branch per goal, and u picks whose
    action comes out. x_train (N, obs_size), the training observations, sets the
    normalization. On Keras inputs (symbolic tensors) use keras.ops, not TensorFlow's tf
    ops, which Keras 3 refuses on them."""
    import keras
    from keras import ops

    # features.observation_features(obs, scenario, x_train) normalizes the observation
    # inside the model. Initialize the weights with keras.initializers.GlorotUniform()
    # (Problem 1(ii)), a new instance for each layer (or one seeded per layer): in Keras 3,
    # layers that share one unseeded instance start with identical weights (identical
    # branches ignore the command until training tells them apart).
    # keras.ops has the operations on layers' outputs (one_hot, stack, ...).
    # BEGIN SOLUTION 3(ii) coil_model
    goal_names = utils.goals[scenario]
    obs = keras.Input(shape=(x_train.shape[1],), name="obs")
    u = keras.Input(shape=(), dtype="int32", name="u")
    h = features.observation_features(obs, scenario, x_train)  # normalized inside the model
    for width in (64, 64):  # the trunk, shared by all goals
        h = keras.layers.Dense(width, activation="relu",
                               kernel_initializer=keras.initializers.GlorotUniform())(h)
    heads = []
    for goal in goal_names:  # one branch per command
        branch = keras.layers.Dense(32, activation="relu", name=f"{goal}_hidden",
                                    kernel_initializer=keras.initializers.GlorotUniform())(h)
        heads.append(keras.layers.Dense(2, name=f"{goal}_action",
                                        kernel_initializer=keras.initializers.GlorotUniform())(branch))
    # Every head runs on every row; the one-hot of u keeps the commanded head's action:
    # a batched select, no per-sample Python loop.
    all_actions = ops.stack(heads, axis=1)                             # (N, goals, 2)
    pick = ops.expand_dims(ops.one_hot(u, len(goal_names)), axis=-1)   # (N, goals, 1)
    action = ops.sum(all_actions * pick, axis=1)                       # (N, 2)
    return keras.Model([obs, u], action, name=name)
    # END SOLUTION


# ---- the loss: how far the network's actions are from the expert's ----
def loss_fn(y_true, y_pred):
    """The loss of a batch: y_true (N, 2), the expert's [steering, throttle], and y_pred
    (N, 2), the network's for the commanded goal, both float32 tensors. Returns a scalar
    float32 tensor: the MEAN over the batch's N rows of each row's loss (not their sum: the
    checks require the batch twice over to cost what it costs once, and every row to
    count), 0 for a perfect prediction, more for an error in either action and for larger
    errors. Computed with TensorFlow operations on the tensors given, as training
    differentiates it. features.action_scale() is 1 / each action's range; the checks take
    any positive weights of the two actions. Training traces it with batches of unknown
    size, where y_true.shape[0] is None: a batch size, where you need one, comes from
    tf.shape(y_true)[0]."""
    import tensorflow as tf

    # BEGIN SOLUTION 3(ii) coil_loss
    # IL's range-weighted squared error (train_il.py explains the weights).
    weighted = (y_pred - y_true) * features.action_scale()  # each error / its action's range
    return tf.reduce_mean(tf.reduce_sum(tf.square(weighted), axis=1))
    # END SOLUTION


# ---- the training step: one GradientTape step on a batch, run inside the compiled epoch ----
def train_step(model, optimizer, loss_fn, inputs, targets):
    """One optimization step on a batch; returns its loss (a scalar: the batch's loss before
    this step's update). inputs is the list [obs, u]. Computes loss_fn(targets,
    model(inputs, training=True)) under a tf.GradientTape, its gradients with respect to
    model.trainable_variables, and applies them once with `optimizer`. The tape watches the
    trainable variables by itself: no tape.watch on them (Keras 3 rejects Keras variables
    there)."""
    import tensorflow as tf

    # BEGIN SOLUTION 3(ii) coil_step
    with tf.GradientTape() as tape:
        loss = loss_fn(targets, model(inputs, training=True))
    gradients = tape.gradient(loss, model.trainable_variables)
    optimizer.apply_gradients(zip(gradients, model.trainable_variables))
    return loss
    # END SOLUTION


def main(argv=None):
    """Train and save the policy the command line asks for."""
    args = train_args.parse_args("CoIL", __doc__, epochs=100, lr=3e-3, lr_half_life=25, argv=argv)

    # ---- the data: every goal's demonstrations, u_train = each row's goal index. In the
    # intersection they are a person's drives, made fit to imitate, as for train_il.py ----
    demos = training_data.load(args)  # with --drives N, each file's first N drives
    if args.scenario == "intersection":
        demos = demos.without_stopping_drives().from_first_key().with_recovery_rows(args.seed)
        print(demos.summary())  # a line per file: what was left out and added
    x_train, u_train, y_train = demos.observations(), demos.goal_indices(), demos.actions()

    # ---- the network and the training loop: every epoch one compiled pass of train_step
    # over the shuffled batches of [obs, u] rows, then the log; the block's end saves it
    # (fitting.Training, as in train_il.py) ----
    fitting.seed_everything(args.seed)
    model = build_model(x_train, args.scenario, policy_name(args.scenario, "all", "CoIL"))
    with fitting.Training(model, [x_train, u_train], y_train, args, batch_size=4096) as training:
        train_epoch = training.compiled_epoch(train_step, loss_fn)
        for epoch in training.epochs():
            loss = train_epoch(training.shuffled(epoch))
            training.log(epoch, loss)


if __name__ == "__main__":
    with reported():
        main()
