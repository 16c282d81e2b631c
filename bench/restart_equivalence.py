"""Problem 1(iv): does stopping and restarting training give the same network?

Trains one small network three ways on the same batches, with plain SGD and with Adam:
  (1) 2N epochs in one run;
  (2) N epochs, then a fresh optimizer for N more epochs (a restart that keeps only the
      weights);
  (3) N epochs, then N more with the optimizer's state restored (what `--restore` does).
and prints the largest weight difference of (2) and (3) from (1).

Expected: SGD keeps no state, so (2) and (3) equal (1) bit for bit. Adam keeps moment
estimates and a step counter, so (2) differs while (3) equals (1).

    python -m bench.restart_equivalence [--epochs 20] [--seed 0]
"""
from __future__ import annotations

import argparse
import os

os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")

import numpy as np
import tensorflow as tf
import keras


def make_data(seed: int, rows: int = 2048):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(rows, 5)).astype(np.float32)
    y = np.stack([np.tanh(x[:, 0] - x[:, 1]), 0.5 * x[:, 2] * x[:, 3]], axis=1).astype(np.float32)
    return x, y


def make_model(seed: int) -> keras.Model:
    keras.utils.set_random_seed(seed)
    init = keras.initializers.GlorotUniform(seed=seed)
    return keras.Sequential([keras.Input((5,)), keras.layers.Dense(32, "relu", kernel_initializer=init),
                             keras.layers.Dense(2, kernel_initializer=init)])


def batches(x, y, epoch: int, seed: int, batch_size: int = 256):
    """The same batches for a given epoch, however the run was split."""
    order = np.random.default_rng([seed, epoch]).permutation(len(x))
    for start in range(0, len(x), batch_size):
        index = order[start:start + batch_size]
        yield x[index], y[index]


def train(model, optimizer, x, y, first_epoch: int, epochs: int, seed: int):
    @tf.function
    def step(xb, yb):
        with tf.GradientTape() as tape:
            loss = tf.reduce_mean(tf.square(model(xb, training=True) - yb))
        optimizer.apply_gradients(zip(tape.gradient(loss, model.trainable_variables),
                                      model.trainable_variables))

    for epoch in range(first_epoch, first_epoch + epochs):
        for xb, yb in batches(x, y, epoch, seed):
            step(tf.constant(xb), tf.constant(yb))


def weights_of(model) -> np.ndarray:
    return np.concatenate([w.numpy().ravel() for w in model.trainable_variables])


def run(make_optimizer, epochs: int, seed: int) -> dict:
    x, y = make_data(seed)
    whole = make_model(seed)
    train(whole, make_optimizer(), x, y, 0, 2 * epochs, seed)

    restarted, resumed = make_model(seed), make_model(seed)
    first_half = make_optimizer()
    train(resumed, first_half, x, y, 0, epochs, seed)
    restarted.set_weights(resumed.get_weights())
    train(restarted, make_optimizer(), x, y, epochs, epochs, seed)  # optimizer state lost
    train(resumed, first_half, x, y, epochs, epochs, seed)  # optimizer state kept
    reference = weights_of(whole)
    return {"fresh optimizer": float(np.max(np.abs(weights_of(restarted) - reference))),
            "optimizer state restored": float(np.max(np.abs(weights_of(resumed) - reference)))}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--epochs", type=int, default=20, help="epochs before and after the restart")
    parser.add_argument("--seed", type=int, default=0, help="seed of data, weights and batches")
    parser.add_argument("--lr", type=float, default=1e-2, help="learning rate of both optimizers")
    args = parser.parse_args()
    tf.config.experimental.enable_op_determinism()
    optimizers = {"SGD": lambda: keras.optimizers.SGD(args.lr),
                  "Adam": lambda: keras.optimizers.Adam(args.lr)}
    print(f"max |weight difference| from one uninterrupted run of {2 * args.epochs} epochs")
    for name, make_optimizer in optimizers.items():
        for restart, difference in run(make_optimizer, args.epochs, args.seed).items():
            verdict = "identical" if difference == 0.0 else "differs"
            print(f"{name:5s} restart with {restart:25s}: {difference:.3e}  ({verdict})")


if __name__ == "__main__":
    main()
