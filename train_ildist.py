"""Gaussian behavior cloning (Problem 2(viii)): learn pi*(a | o) as a bivariate Gaussian.

    python train_ildist.py --scenario intersection --goal left

trains a network h(o) -> (mean, covariance) on data/<scenario>_<goal>.npy by minimizing
the mean negative log-likelihood of the expert's actions, and saves
policies/<scenario>_<goal>_ILDIST.keras with its training log beside it. The network
outputs (N, 6): the mean [steering, throttle] first, then the 2x2 covariance flattened
row-major (S11, S12, S21, S22). `--restore` continues the saved policy with its optimizer
state.

The handout's names: its `NN` is `build_model`, its `loss` is `loss_fn` and its `nn` (the
training loop) is `training.fit`.
"""
from hri import training

# Keras and TensorFlow are imported inside the functions, after the arguments are checked:
# a mistyped flag is said at once, not after the seconds TensorFlow takes to load.

# The covariance is L L^T + min_std^2 I. Without a floor the likelihood of actions the
# network can predict almost exactly has no upper bound (Problem 2(vii)): a variance
# shrinking towards 0 drives the loss towards -infinity, which is where training turns
# unstable. A standard deviation of 0.01 lies below the scripted experts' noise.
MIN_STD = 0.01
# A person at the keyboard: a released key's steering wanders by 0.007 on a straight drive
# and by 0.019-0.034 on a turning one (../shared/course-human-data.md). The floor sits at
# the top of that range. With 0.01 the straight network alone, trained on drives that
# never press, could claim a released key to within 0.01, while a turn's network spreads
# over pressing and not yet pressing: every step before a late turn then voted straight
# at 0.7-0.94, and the course's rule read our simulated human right in 0.945 of 1000
# drives (0.02: 0.959, 0.03: 0.982, 0.05: 0.988 but a driver holding Up read as turning;
# `python bench/human_recipe.py --kinds ILDIST --intent`, docs/answers.md, issue 9). The
# car is driven with the mean, which the floor hardly moves.
KEYBOARD_MIN_STD = 0.03


# ---- the network: raw observation -> mean (2) and covariance (2x2) ----
def build_model(x_train, scenario: str, name: str, min_std: float = MIN_STD):
    import keras
    from keras import ops

    obs = keras.Input(shape=(x_train.shape[1],), name="obs")
    h = training.observation_features(obs, scenario, x_train)  # normalized inside the model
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
    floor = min_std * min_std
    s11 = l11 * l11 + floor
    s12 = l11 * l21
    s22 = l21 * l21 + l22 * l22 + floor
    covariance = ops.concatenate([s11, s12, s12, s22], axis=1)  # row-major 2x2
    outputs = ops.concatenate([mean, covariance], axis=1)
    return keras.Model(obs, outputs, name=name)


# ---- the loss: mean negative log-likelihood of the expert's actions ----
#   -1/N sum_i log N(a_i | mu_i, Sigma_i),  where
#   -log N(a | mu, S) = 0.5 (a - mu)^T S^-1 (a - mu) + 0.5 log det S + log(2 pi),
# in closed form for a 2x2 S (training.gaussian_nll).
def loss_fn(y_true, y_pred):
    import tensorflow as tf

    mean = y_pred[:, :2]
    covariance = tf.reshape(y_pred[:, 2:], (-1, 2, 2))
    return tf.reduce_mean(training.gaussian_nll(y_true, mean, covariance))


if __name__ == "__main__":
    # ---- arguments and data ----
    # A person's drives take longer: the likelihood's gradient on the mean is scaled by
    # 1 / variance, so where the recorded actions are noisy (lane keeping) the mean settles
    # slowly; at 200 epochs it keeps a dead band in which the car drifts. At 600 the
    # Gaussians grow sure of themselves where no person drove, and a driver who holds Up
    # through the crossing reads as turning (docs/answers.md, Problem 2).
    args = training.parse_args("ILDIST", __doc__, epochs=200, lr=3e-3, lr_half_life=50,
                               min_std=MIN_STD,
                               intersection={"epochs": 400, "lr_half_life": 100,
                                             "min_std": KEYBOARD_MIN_STD})
    # In the intersection a person's drives: those that stop on the way are left out, and
    # copies of the lane-keeping rows turned off course (half of them also moved sideways),
    # labelled with the steering back, are added (demonstrations.learnable_drives;
    # docs/answers.md says why).
    data = training.load_demonstrations(args)
    x_train, y_train = data["x_train"], data["y_train"]

    # ---- seeding, the model, and the training loop: compiled epochs, Adam, progress bar,
    # csv log, atomic saves. Batches twice IL's 4096 (spec section 8): the likelihood's
    # gradient is noisier. ----
    training.seed_everything(args.seed)
    model = build_model(x_train, args.scenario,
                        training.policy_name(args.scenario, args.goal, "ILDIST"), args.min_std)
    training.fit(model, loss_fn, x_train, y_train, args, batch_size=8192)
