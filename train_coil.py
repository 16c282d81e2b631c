"""Conditional imitation learning (Problem 3(ii)-(iii)): one branched network for every goal.

    python train_coil.py --scenario intersection

trains the branched network of Codevilla et al. (2018), Fig. 3b, on every goal's data of
the scenario: a shared trunk reads the observation, one head per goal maps the trunk's
features to [steering, throttle], and the command u (the goal index of each row) picks
the head. Saves policies/<scenario>_all_CoIL.keras with its training log beside it. The
model takes [obs (N, obs_size) float32, u (N,) int32] and returns (N, 2). `--restore`
continues the saved policy with its optimizer state.

The handout's names: its `NN` is `build_model`, its `loss` is `loss_fn`, its `nn`'s
GradientTape step is `train_step`, and `nn`'s loop is the library's `fitting.fit`.
"""
from hri import features, fitting, train_args, training_data
from hri.errors import reported
from hri.policy_files import policy_name
import utils

# Keras and TensorFlow are imported inside the functions, after the arguments are checked:
# a mistyped flag is said at once, not after the seconds TensorFlow takes to load.


# ---- the network: shared trunk, one head per goal, u selects the head ----
def build_model(x_train, scenario: str, name: str):
    import keras
    from keras import ops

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


# ---- the loss: IL's range-weighted squared error (train_il.py explains the weights) ----
def loss_fn(y_true, y_pred):
    import tensorflow as tf

    weighted = (y_pred - y_true) * features.action_scale()  # each error / its action's range
    return tf.reduce_mean(tf.reduce_sum(tf.square(weighted), axis=1))


# ---- the training step: one GradientTape step on a batch, run inside fit's compiled epoch ----
def train_step(model, optimizer, loss_fn, inputs, targets):
    import tensorflow as tf

    with tf.GradientTape() as tape:
        loss = loss_fn(targets, model(inputs, training=True))
    gradients = tape.gradient(loss, model.trainable_variables)
    optimizer.apply_gradients(zip(gradients, model.trainable_variables))
    return loss


def main(argv=None):
    """Train and save the policy the command line asks for."""
    # ---- arguments and data: every goal's rows, u_train = each row's goal index ----
    args = train_args.parse_args("CoIL", __doc__, epochs=100, lr=3e-3, lr_half_life=25, argv=argv)
    # In the intersection a person's drives: those that stop on the way are left out, and
    # copies of the lane-keeping rows turned off course (half of them also moved sideways),
    # labelled with the steering back, are added (demonstrations.learnable_drives;
    # docs/human_driving.md says why).
    data = training_data.load_demonstrations(args)
    x_train, u_train, y_train = data["x_train"], data["u_train"], data["y_train"]

    # ---- seeding, the model, and the training loop: compiled epochs, Adam, progress bar,
    # csv log, atomic saves ----
    fitting.seed_everything(args.seed)
    model = build_model(x_train, args.scenario, policy_name(args.scenario, "all", "CoIL"))
    fitting.fit(model, loss_fn, train_step, [x_train, u_train], y_train, args, batch_size=4096)


if __name__ == "__main__":
    with reported():
        main()
