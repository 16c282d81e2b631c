"""Gaussian behavior cloning (Problems 2(viii)-(x), 4(iv)): pi*(a | o) as a bivariate Gaussian.

    python train_ildist.py --scenario intersection --goal left

trains a network h(o) -> (mean, covariance) on data/<scenario>_<goal>.npy by minimizing
the mean negative log-likelihood of the expert's actions, and saves
policies/<scenario>_<goal>_ILDIST.keras with its training log beside it. The network
outputs (N, 6): the mean [steering, throttle] first, then the 2x2 covariance flattened
row-major (S11, S12, S21, S22). `--restore` continues the saved policy with its optimizer
state.

Without `--epochs` the default epochs end with the driving check: the policy drives 100
validation episodes of its own seeds, and at its bar (hri.targets) training is done;
below it, training goes on at `--lr`, checked every half of the default epochs, to 1000
epochs at most, so that a network that learns slower than ours trains longer. The log's
`validation` column holds each check's success rate. `--epochs N` trains exactly N epochs.

The handout's names: its `NN` is `build_model`, its `loss` is `loss_fn`, its `nn`'s
GradientTape step is `train_step`, and `nn`'s loop is the loop at the end of `main`.
"""
import math

from carlo.people import PEOPLE_DATA_DIR
from hri import features, fitting, train_args, training_data
from hri.errors import reported
from hri.policy_files import policy_name

# Keras and TensorFlow are imported inside the functions, after the arguments are checked:
# a mistyped flag is said at once, not after the seconds TensorFlow takes to load.

# The smallest standard deviation the network gives an action (build_model's min_std):
# 0.01 lies below the scripted experts' noise.
MIN_STD = 0.01
# People at the keyboard: their steering is 0 or +-0.5, a key up or down, and where a turn's
# key goes down differs from person to person by metres. The floor sits at a quarter of a
# key's steering, so that no goal's network claims a released key more tightly than the
# turning goals' networks, which must cover "not yet pressed" and "pressed" at once: the
# straight network, trained on drives that never press, would otherwise out-vote a turn's
# network at every step before a late turn begins, and the course's intent rule read late
# turners as going straight (`python -m bench.intent_diagnosis` says which steps tip it; its
# table `fix` shows wider floors reading people worse). The car is driven with the mean,
# which the floor hardly moves.
KEYBOARD_MIN_STD = 0.12
# ... and the people: the intersection's Gaussian policies learn from 400 drives per goal by
# eight simulated people in equal shares (data/people, carlo.people.people_command()), so that
# their Gaussians are as wide as people differ, not as one person does (PEOPLE_DATA_DIR).


# ---- the network: raw observation -> mean (2) and covariance (2x2) ----
def build_model(x_train, scenario: str, name: str, min_std: float = MIN_STD):
    """The Gaussian policy's network h(o) -> (mean, covariance), a keras.Model named `name`:
    raw observations (N, obs_size) in, (N, 6) out: the mean [steering, throttle] first, then
    the 2x2 covariance flattened row-major (S11, S12, S21, S22). The covariance must be
    positive definite (Problem 2(vi)), with min_std^2 added to its diagonal (min_std: the
    smallest standard deviation). x_train (N, obs_size), the training observations, sets the
    normalization. On Keras inputs (symbolic tensors) use keras.ops, not TensorFlow's tf
    ops, which Keras 3 refuses on them."""
    import keras
    from keras import ops

    # features.observation_features(obs, scenario, x_train) normalizes the observation
    # inside the model. Initialize the weights with keras.initializers.GlorotUniform()
    # (Problem 1(ii)), a new instance for each layer (or one seeded per layer): in Keras 3,
    # layers that share one unseeded instance start with identical weights.
    # keras.ops has the operations on layers' outputs (softplus, concatenate, ...); use
    # the same network for every goal.
    # BEGIN SOLUTION 2(viii) ildist_model
    obs = keras.Input(shape=(x_train.shape[1],), name="obs")
    h = features.observation_features(obs, scenario, x_train)  # normalized inside the model
    for width in (64, 64):
        h = keras.layers.Dense(width, activation="relu",
                               kernel_initializer=keras.initializers.GlorotUniform())(h)
    mean = keras.layers.Dense(2, kernel_initializer=keras.initializers.GlorotUniform(),
                              name="mean")(h)
    # A Cholesky factor L = [[l11, 0], [l21, l22]] with a positive diagonal (softplus):
    # Sigma = L L^T is then positive definite (Problem 2(vi): A A^T is PSD for any A).
    factor = keras.layers.Dense(3, kernel_initializer=keras.initializers.GlorotUniform(),
                                name="cholesky")(h)
    l11 = ops.softplus(factor[:, 0:1])
    l21 = factor[:, 1:2]
    l22 = ops.softplus(factor[:, 2:3])
    # Sigma = L L^T + min_std^2 I. Without the floor the likelihood of actions the network
    # can predict almost exactly has no upper bound (Problem 2(vii)): a variance shrinking
    # towards 0 drives the loss towards -infinity, which is where training turns unstable.
    floor = min_std * min_std
    s11 = l11 * l11 + floor
    s12 = l11 * l21
    s22 = l21 * l21 + l22 * l22 + floor
    covariance = ops.concatenate([s11, s12, s12, s22], axis=1)  # row-major 2x2
    outputs = ops.concatenate([mean, covariance], axis=1)
    return keras.Model(obs, outputs, name=name)
    # END SOLUTION


# ---- the loss: mean negative log-likelihood of the expert's actions (Problem 2(vii)) ----
#   -1/N sum_i log N(a_i | mu_i, Sigma_i), each row's -log N from gaussian_nll
def loss_fn(y_true, y_pred):
    """The mean negative log-likelihood of a batch: y_true (N, 2), the expert's [steering,
    throttle], and y_pred (N, 6), the network's mean and flattened covariance (build_model's
    layout), both float32 tensors. Returns a scalar float32 tensor, -1/N sum_i log N(a_i |
    mu_i, Sigma_i): the MEAN over the batch's N rows (not their sum: the checks require the
    batch twice over to cost what it costs once), log N's constant log(2 pi) included (most
    checks compare with the exact likelihood). Computed with TensorFlow operations on the
    tensors given, so that its gradient reaches both the mean and the covariance. Training
    traces it with batches of unknown size, where y_true.shape[0] is None: a batch size,
    where you need one, comes from tf.shape(y_true)[0]."""
    import tensorflow as tf

    # BEGIN SOLUTION 2(viii) ildist_loss
    mean = y_pred[:, :2]
    covariance = tf.reshape(y_pred[:, 2:], (-1, 2, 2))
    return tf.reduce_mean(gaussian_nll(y_true, mean, covariance))
    # END SOLUTION


def gaussian_nll(y, mean, cov):
    """Per-sample negative log-density of the 2-D Gaussian N(mean, cov) at y, in TensorFlow
    (intent_inference.py --rule loglik calls it too, on float64 NumPy arrays).

    y, mean: (N, 2); cov: (N, 2, 2), positive definite. Returns (N,): -log N(y_i | mean_i,
    cov_i) for each row i, its constant included. The grader's environment has
    requirements.txt's packages only (no tensorflow_probability): write the log-density of
    Problem 2(vii) with TensorFlow operations (tf.linalg works on stacks of matrices).
    """
    import tensorflow as tf

    # BEGIN SOLUTION 2(viii) ildist_loss
    # det S = S11 S22 - S12 S21,  d^T S^-1 d = (S22 d1^2 - (S12 + S21) d1 d2 + S11 d2^2) / det S
    d1, d2 = y[:, 0] - mean[:, 0], y[:, 1] - mean[:, 1]
    s11, s12, s21, s22 = cov[:, 0, 0], cov[:, 0, 1], cov[:, 1, 0], cov[:, 1, 1]
    det = s11 * s22 - s12 * s21
    quadratic = (s22 * d1 * d1 - (s12 + s21) * d1 * d2 + s11 * d2 * d2) / det
    return 0.5 * (quadratic + tf.math.log(det)) + math.log(2.0 * math.pi)
    # END SOLUTION


# ---- the training step: one GradientTape step on a batch, run inside the compiled epoch ----
def train_step(model, optimizer, loss_fn, inputs, targets):
    """One optimization step on a batch; returns its loss (a scalar: the batch's loss before
    this step's update). Computes loss_fn(targets, model(inputs, training=True)) under a
    tf.GradientTape, its gradients with respect to model.trainable_variables, and applies
    them once with `optimizer`. The tape watches the trainable variables by itself: no
    tape.watch on them (Keras 3 rejects Keras variables there)."""
    import tensorflow as tf

    # BEGIN SOLUTION 2(viii) ildist_step
    with tf.GradientTape() as tape:
        loss = loss_fn(targets, model(inputs, training=True))
    gradients = tape.gradient(loss, model.trainable_variables)
    optimizer.apply_gradients(zip(gradients, model.trainable_variables))
    return loss
    # END SOLUTION


def main(argv=None):
    """Train and save the policy the command line asks for."""
    # A person's drives take longer: the likelihood's gradient on the mean is scaled by
    # 1 / variance, so where the recorded actions are noisy (lane keeping) the mean settles
    # slowly; at 200 epochs it keeps a dead band in which the car drifts. At 600 the
    # Gaussians grow sure of themselves where no person drove, and a driver who holds Up
    # through the crossing reads as turning (docs/answers.md, Problem 2).
    args = train_args.parse_args("ILDIST", __doc__, epochs=200, lr=3e-3, lr_half_life=50,
                                 min_std=MIN_STD,
                                 intersection={"epochs": 400, "lr_half_life": 100,
                                               "min_std": KEYBOARD_MIN_STD, "data_dir": PEOPLE_DATA_DIR},
                                 argv=argv)

    # ---- the data: the goal's demonstrations (every goal's for `all`). In the intersection
    # they are people's drives (by default data/people: eight people, PEOPLE_DATA_DIR), made fit
    # to imitate, as for train_il.py ----
    # args.data_dir; with --drives N, each file's first N drives (data/people holds its people one
    # after another, ours first: 50 drives each)
    demos = training_data.load(args)
    if args.scenario == "intersection":
        demos = demos.without_stopping_drives().from_first_key().with_recovery_rows(args.seed)
        print(demos.summary())  # a line per file: what was left out and added
    x_train, y_train = demos.observations(), demos.actions()

    # ---- the network and the training loop: every epoch one compiled pass of train_step
    # over the shuffled batches, then the log; the block's end saves the policy
    # (fitting.Training, as in train_il.py). Batches twice IL's 4096 (the course's ILDIST
    # batch is larger): the likelihood's gradient is noisier. ----
    fitting.seed_everything(args.seed)
    model = build_model(x_train, args.scenario,
                        policy_name(args.scenario, args.goal, "ILDIST"), args.min_std)
    with fitting.Training(model, x_train, y_train, args, batch_size=8192) as training:
        train_epoch = training.compiled_epoch(train_step, loss_fn)
        for epoch in training.epochs():
            loss = train_epoch(training.shuffled(epoch))
            training.log(epoch, loss)


if __name__ == "__main__":
    with reported():
        main()
