"""The worker's operations: what the checks ask the sandbox to run of a submission
(coursekit.sandbox starts the worker and carries the requests and replies).

Every operation here runs in the worker, beside the submission's code; nothing here runs
in the grader's process. Each returns (info, arrays): a JSON-able dict and NumPy arrays.
"""
from __future__ import annotations

import os
import re
import traceback

import numpy as np

ASSIGNMENT_FILES = ("train_il.py", "train_ildist.py", "train_coil.py", "intent_inference.py",
                    "shared_autonomy.py")
POLICY_NAME = re.compile(r"[a-z]+_[a-z]+_(IL|ILDIST|CoIL)")


# A frame's line in TensorFlow's "in user code:" message (an error inside a traced
# function); the frame's line of code follows it.
USER_CODE_FRAME = re.compile(r'\s*File "(?P<file>[^"]+)", line (?P<line>\d+), in (?P<name>\S+)')


def error_text(err: BaseException, tree: str) -> str:
    """The submission's error in a line, as running the script shows it: the error, then
    where in the assignment's files, with that line's code."""
    from hri.parts import unfilled_part

    if isinstance(err, SubmissionMessage):
        return str(err)[:1000]
    unfilled = unfilled_part(err) if isinstance(err, Exception) else None
    if unfilled is not None:
        part, function = unfilled
        return f"not written yet: {function} in {part.file} (part {part.id}) raises NotImplementedError"
    if isinstance(err, SystemExit):
        return f"called sys.exit({err.code!r})"
    lines = str(err).replace(tree + os.sep, "").strip().splitlines()  # paths as the student knows them
    cause, where = (lines[0] if lines else ""), None
    for frame in reversed(traceback.extract_tb(err.__traceback__)):
        if os.path.basename(frame.filename) in ASSIGNMENT_FILES:
            where = (os.path.basename(frame.filename), frame.lineno, frame.name, frame.line)
            break
    if cause.strip() == "in user code:":  # traced by tf.function: the real error is in the text
        text, where = user_code_error(lines, where)
    else:
        text = f"{type(err).__name__}: {cause}"
    if where is not None:
        file, line, name, code = where
        text += f" ({file}, line {line}, in {name}" + (f": {code.strip()})" if code else ")")
    return text[:1000]


def user_code_error(lines, where):
    """From TensorFlow's "in user code:" message, the real error's line ("ValueError: ...",
    as TensorFlow writes it) and the deepest of its frames in the assignment's files (or
    `where`, when none of them is)."""
    frames = [(k, match) for k, match in ((k, USER_CODE_FRAME.match(line)) for k, line in enumerate(lines))
              if match]
    for k, match in reversed(frames):
        if os.path.basename(match["file"]) in ASSIGNMENT_FILES:
            code = lines[k + 1] if k + 1 < len(lines) and not USER_CODE_FRAME.match(lines[k + 1]) else ""
            where = (os.path.basename(match["file"]), int(match["line"]), match["name"], code)
            break
    after = lines[frames[-1][0] + 2:] if frames else lines[1:]  # past the last frame and its code
    cause = next((line.strip() for line in after if line.strip()), "in user code:")
    return cause, where


class SubmissionMessage(Exception):
    """The submission's failure, said by the worker in words of its own (the error's line
    with its cause and what to do), passed on as it is."""


# Where a function reads the batch size from a tensor's static shape, which is None while
# training traces it: `y.shape[0]`, `y.shape.as_list()[0]`, `len(y)`.
STATIC_BATCH_SIZE = re.compile(r"\.shape\s*\[\s*0\s*\]|\.shape\.as_list\(\)\s*\[\s*0\s*\]|\blen\s*\(")


def traced_as_training(function, example, failure):
    """`function` as a tf.function traced as training's compiled epoch (hri.fitting) traces
    the parts: the rows of every tensor in `example` (its arguments, nested in lists and
    tuples) unknown. Where that trace fails and one with `example`'s sizes works, the
    unknown size is the cause: raises failure(the error)."""
    import tensorflow as tf

    signature = tf.nest.map_structure(
        lambda tensor: tf.TensorSpec((None,) + tuple(tensor.shape[1:]), tensor.dtype), list(example))
    traced = tf.function(function, input_signature=signature)
    try:
        traced.get_concrete_function()
    except Exception as err:
        try:
            tf.function(function).get_concrete_function(*example)
        except Exception:  # noqa: BLE001 -- it fails either way: its own error says why
            raise err from None
        raise failure(err) from None
    return traced


def static_batch_lines(functions) -> list[str]:
    """'line N: code' of each line of `functions` (the submission's) that reads a batch size
    from a static shape (STATIC_BATCH_SIZE)."""
    import ast
    import inspect
    import textwrap

    found = []
    for function in functions:
        try:
            lines, start = inspect.getsourcelines(function)
            body = ast.parse(textwrap.dedent("".join(lines))).body[0].body
        except (OSError, TypeError, SyntaxError, IndexError, AttributeError):
            continue
        docstring = set()  # its words may name what not to write
        if isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
            docstring = set(range(body[0].lineno - 1, body[0].end_lineno))
        found += [f"line {start + k}: {line.strip()}" for k, line in enumerate(lines)
                  if k not in docstring and STATIC_BATCH_SIZE.search(line.split("#")[0])]
    return found


def unknown_batch_failure(err: BaseException, tree: str, function: str, script: str, functions,
                          tensor: str):
    """The SubmissionMessage for `function` of `script` failing where the batch size is
    unknown (as inside training's compiled epoch) though it runs where the size is known;
    `tensor`: the name of its argument to take the size from."""
    lines = static_batch_lines(functions)
    where = (f"{'; '.join(lines)} reads it from the static shape, None there"
             if lines else f"a size read from a static shape ({tensor}.shape[0], len({tensor})) is None there")
    return SubmissionMessage(
        f"{error_text(err, tree)}. {function} runs on a batch of known size but fails on one of "
        f"unknown size, as {script}'s compiled epoch gives it (every batch's shape[0] is None "
        f"while it is traced): {where}; take the batch size from tf.shape({tensor})[0] (an int32 "
        "tensor: tf.cast it to float32 to divide by it), or average with tf.reduce_mean")


class Worker:
    """The operations the checks ask for; every one runs submission code."""

    def __init__(self, tree: str):
        self.tree = tree
        self.policies = {}

    def handle(self, op, params, arrays) -> tuple[dict, list]:
        try:
            method = getattr(self, f"op_{op}", None)
            if method is None:
                raise ValueError(f"unknown operation {op!r}")
            info, results = method(params, arrays)
            return {"ok": True, "info": info}, results
        except BaseException as err:  # noqa: B036 -- sys.exit in the submission is an answer too
            if isinstance(err, KeyboardInterrupt):
                raise
            try:
                return {"ok": False, "error": error_text(err, self.tree)}, []
            except BaseException:  # noqa: B036 -- an error whose text itself fails
                return {"ok": False, "error": type(err).__name__}, []

    def part(self, params):
        from hri.parts import assignment_part

        return assignment_part(params["function"], params["script"], root=self.tree)

    # -- loading a file runs its top level --
    def op_load(self, params, arrays):
        from hri.parts import PART_FILES, assignment_part

        script = params["script"]
        if script not in ASSIGNMENT_FILES:
            raise ValueError(f"{script} is not an assignment file")
        name = next(name for name, files in PART_FILES.items() if script in files)
        assignment_part(name, script, root=self.tree)
        return {}, []

    # -- build_model: built once, run on each batch; with fit_steps, trained, then run again --
    def op_network(self, params, arrays):
        import keras

        keras.utils.set_random_seed(int(params["seed"]))
        x_train, arrays = arrays[0], arrays[1:]
        model = self.part(dict(params, function="build_model"))(x_train, params["scenario"],
                                                                params["name"])
        if not isinstance(model, keras.Model):
            raise TypeError(f"build_model returned a {type(model).__name__}, not a keras.Model")
        inputs = len(model.inputs)
        steps = int(params.get("fit_steps") or 0)
        demonstrations, batches = (arrays[:inputs + 1], arrays[inputs + 1:]) if steps else ([], arrays)
        if inputs not in (1, 2) or len(batches) % inputs:
            raise ValueError(f"the model takes {inputs} inputs")
        outputs = network_outputs(model, batches, inputs)
        if steps:
            fit_briefly(model, demonstrations, steps, float(params["lr"]))
            outputs += network_outputs(model, batches, inputs)
        info = {"inputs": [list(t.shape) for t in model.inputs],
                "outputs": [list(t.shape) for t in model.outputs],
                "saturated": saturation(model, batches, inputs)}  # as the last outputs judged
        return info, outputs

    # -- loss_fn, as training runs it: inside a tf.function traced with an unknown batch
    # size (as the compiled epoch of hri.fitting gives it its batches), with its gradient --
    def op_loss(self, params, arrays):
        import tensorflow as tf

        loss_fn = self.part(dict(params, function="loss_fn"))

        def value_and_gradient(y_true, y_pred):
            with tf.GradientTape() as tape:
                tape.watch(y_pred)
                value = loss_fn(y_true, y_pred)
            gradient = tape.gradient(value, y_pred)
            if gradient is None:  # the loss does not depend on the prediction
                gradient = tf.fill(tf.shape(y_pred), float("nan"))
            return tf.convert_to_tensor(value), gradient

        def failure(err):
            return unknown_batch_failure(err, self.tree, "loss_fn", params["script"],
                                         self.functions(params["script"], ("loss_fn", "gaussian_nll")),
                                         "y_true")

        traced = {}  # one trace per pair of column counts, for every batch size
        results = []
        for y_true, y_pred in zip(arrays[0::2], arrays[1::2]):
            batch = (tf.constant(y_true, tf.float32), tf.constant(y_pred, tf.float32))
            key = (y_true.shape[1:], y_pred.shape[1:])
            if key not in traced:
                traced[key] = traced_as_training(value_and_gradient, batch, failure)
            value, gradient = traced[key](*batch)
            results += [np.asarray(value, dtype=np.float64), np.asarray(gradient, dtype=np.float64)]
        return {}, results

    def functions(self, script: str, names) -> list:
        """Those of the functions `names` that `script` holds as parts (hri.parts)."""
        from hri.parts import PART_FILES, assignment_part

        return [assignment_part(name, script, root=self.tree) for name in names
                if script in PART_FILES.get(name, ())]

    # -- train_step, on the grader's network and loss, compiled as fit compiles it --
    def op_train(self, params, arrays):
        import keras
        import tensorflow as tf

        train_step = self.part(dict(params, function="train_step"))
        weights, inputs, targets = arrays[:4], arrays[4:-1], arrays[-1]
        model = reference_network(inputs[0].shape[1], weights[0].shape[1], bool(params["command"]))
        model.set_weights(weights)
        optimizer = keras.optimizers.Adam(learning_rate=float(params["lr"]))
        optimizer.build(model.trainable_variables)
        batch = [tf.constant(inputs[0], tf.float32)]
        if params["command"]:
            batch.append(tf.constant(inputs[1], tf.int32))
        target = tf.constant(targets, tf.float32)

        def one_step(batch, target):
            loss = train_step(model, optimizer, reference_loss, batch if len(batch) > 1 else batch[0],
                              target)
            return tf.convert_to_tensor(loss)

        step = traced_as_training(one_step, (batch, target), lambda err: unknown_batch_failure(
            err, self.tree, "train_step", params["script"],
            self.functions(params["script"], ("train_step",)), "targets"))
        losses = [np.asarray(step(batch, target), dtype=np.float64).reshape(-1)
                  for _ in range(int(params["steps"]))]
        sizes = {loss.size for loss in losses}
        if sizes != {1}:
            raise ValueError(f"train_step returned {sizes.pop()} values, not the batch's loss")
        return {}, [np.concatenate(losses)] + [np.asarray(w, dtype=np.float64) for w in model.get_weights()]

    # -- goal_posterior and robot_action: NumPy in, NumPy out --
    def op_function(self, params, arrays):
        if params["function"] not in ("goal_posterior", "robot_action"):
            raise ValueError(f"{params['function']} is not called this way")
        keywords = {key: float(value) for key, value in (params.get("keywords") or {}).items()}
        result = self.part(params)(*arrays, **keywords)
        return {}, [np.asarray(result, dtype=np.float64)]

    # -- a submitted policy file, loaded as the test scripts load it, run on observations --
    def op_policy(self, params, arrays):
        import keras

        name = params["name"]
        if not POLICY_NAME.fullmatch(name):
            raise ValueError(f"{name!r} is not a policy's name")
        if name not in self.policies:
            path = os.path.join(self.tree, "policies", name + ".keras")
            if not os.path.isfile(path):
                raise FileNotFoundError(f"policies/{name}.keras is not in the submission")
            try:
                model = keras.models.load_model(path, compile=False, safe_mode=True)
            except Exception as err:
                from hri.policy_files import file_problem

                why = file_problem(path, keras.__version__) or type(err).__name__
                raise ValueError(f"policies/{name}.keras does not load as the test scripts load it "
                                 f"(keras.models.load_model, safe mode): {why}") from None
            self.policies[name] = (model, None)
        model, forward = self.policies[name]
        info = {"inputs": [list(t.shape) for t in model.inputs],
                "outputs": [list(t.shape) for t in model.outputs]}
        if not arrays:
            return info, []
        if len(arrays) != len(model.inputs):
            raise ValueError(f"policies/{name}.keras takes {len(model.inputs)} inputs, "
                             f"not {len(arrays)}")
        if forward is None:  # traced once, as the test scripts run a policy
            from hri.evaluation import compiled

            forward = compiled(model, [(a.shape[1] if a.ndim == 2 else None, str(a.dtype))
                                       for a in arrays])
            self.policies[name] = (model, forward)
        return info, [np.asarray(forward(*arrays), dtype=np.float64)]


    # -- the grader's own known-good work, before any submission's (coursekit.preflight) --
    def op_preflight(self, params, arrays):
        """The grader's network saved and loaded back as a policy file is (Keras' safe
        mode), run; a shipped policy loaded and run; one step of Keras' own training; a
        NumPy computation; and, in the NumPy worker, the standard library's modules that the
        grader's interpreter finds (`params["modules"]`), found and read here as the
        submission would import them. None of it runs the submission."""
        if not self.tensorflow_loaded():
            obs, = arrays
            info = {"unreadable": unreadable_modules(params.get("modules") or [])}
            return info, [np.linalg.cholesky(obs.T @ obs + np.eye(obs.shape[1]))]
        import keras

        from hri.evaluation import compiled

        obs, targets, weights = arrays[0], arrays[1], arrays[2:]
        model = reference_network(obs.shape[1], weights[0].shape[1], False)
        model.set_weights(weights)
        path = os.path.join(os.environ.get("HOME", "."), "preflight.keras")
        model.save(path)
        loaded = keras.models.load_model(path, compile=False, safe_mode=True)
        outputs = [np.asarray(compiled(loaded, [(obs.shape[1], "float32")])(obs), dtype=np.float64)]
        shipped = params.get("policy")
        if shipped:
            policy = keras.models.load_model(os.path.join(self.tree, shipped), compile=False,
                                             safe_mode=True)
            outputs.append(np.asarray(compiled(policy, [(obs.shape[1], "float32")])(obs), np.float64))
        loaded.compile(optimizer=keras.optimizers.Adam(learning_rate=0.01), loss=reference_loss)
        loss = loaded.train_on_batch(obs, targets)
        return {"policy": bool(shipped)}, outputs + [np.asarray(loss, dtype=np.float64).reshape(-1)]

    @staticmethod
    def tensorflow_loaded() -> bool:
        import sys

        return "tensorflow" in sys.modules


def unreadable_modules(names) -> list[str]:
    """Those of the top-level modules `names` that this process can neither find nor read
    (their file, or their package's __init__): what an import of them would fail on, found
    without running any of them."""
    import importlib.util
    import sys

    unreadable = []
    for name in names:
        if name in sys.modules:
            continue
        try:
            spec = importlib.util.find_spec(name)
            if spec is None:
                raise ModuleNotFoundError(name)
            if spec.origin and os.path.isfile(spec.origin):
                with open(spec.origin, "rb") as file:
                    file.read(1)
        except Exception:  # noqa: BLE001 -- whatever stops it, the import would fail too
            unreadable.append(name)
    return unreadable


def network_outputs(model, batches, inputs: int) -> list:
    """The model's output on each batch (`inputs` arrays each), as float64 arrays."""
    outputs = []
    for k in range(0, len(batches), inputs):
        batch = batches[k:k + inputs]
        result = model(batch[0] if inputs == 1 else list(batch), training=False)
        if isinstance(result, (list, tuple, dict)):
            raise TypeError("the model returns several outputs; it should return one array")
        outputs.append(np.asarray(result, dtype=np.float64))
    return outputs


# Activations with bounds that a unit reaches exactly where its input is large (float32:
# tanh is exactly +-1 beyond about 9), and where its gradient is then exactly 0.
BOUNDED_ACTIVATIONS = {"tanh": (-1.0, 1.0), "sigmoid": (0.0, 1.0), "hard_tanh": (-1.0, 1.0),
                       "hard_sigmoid": (0.0, 1.0)}


def saturation(model, batches, inputs: int) -> list | None:
    """For each batch, the share of the model's tanh and sigmoid units (layers with that
    activation) whose output is exactly at a bound: saturated, passing nothing of the
    observation on. None where the model has no such layer or its layers cannot be read
    one by one (a subclassed model)."""
    import keras

    layers = [layer for layer in model.layers
              if getattr(getattr(layer, "activation", None), "__name__", "") in BOUNDED_ACTIVATIONS]
    if not layers:
        return None
    try:
        probe = keras.Model(model.inputs, [layer.output for layer in layers])
        shares = []
        for k in range(0, len(batches), inputs):
            batch = batches[k:k + inputs]
            units = probe(batch[0] if inputs == 1 else list(batch), training=False)
            at_bound = total = 0
            for layer, values in zip(layers, units if isinstance(units, (list, tuple)) else [units]):
                values = np.asarray(values)
                at_bound += int(np.isin(values, BOUNDED_ACTIVATIONS[layer.activation.__name__]).sum())
                total += values.size
            shares.append(at_bound / max(total, 1))
        return shares
    except Exception:  # noqa: BLE001 -- a model whose layers do not come apart: no diagnosis
        return None


def fit_briefly(model, demonstrations, steps: int, lr: float):
    """`steps` full-batch Adam steps of the grader's loss (reference_loss) on
    demonstrations [obs, (u,) actions]: what a network's behaviour is judged after where
    its initial weights alone cannot show it (branches that start identical)."""
    import keras

    *inputs, targets = demonstrations
    batch = [np.asarray(inputs[0], np.float32)] + [np.asarray(u, np.int32) for u in inputs[1:]]
    # Keras' own training, not a step of the kind the assignment asks students to write
    model.compile(optimizer=keras.optimizers.Adam(learning_rate=lr), loss=reference_loss,
                  jit_compile=False)
    for _ in range(steps):
        model.train_on_batch(batch if len(batch) > 1 else batch[0], np.asarray(targets, np.float32))


# ---- the grader's network and loss for the training step's check ----------------------------
# Both sides know them: the checks compute the same loss in NumPy (coursekit.checks.support).
def reference_network(obs_size: int, hidden: int, command: bool):
    """A one-hidden-layer network (weights W1, b1, W2, b2): observation -> [steering,
    throttle]; with `command`, the goal index u (one-hot, 3 goals) joins the observation."""
    import keras

    obs = keras.Input(shape=(obs_size,), name="obs")
    inputs = [obs]
    features = obs
    if command:
        u = keras.Input(shape=(), dtype="int32", name="u")
        inputs.append(u)
        features = keras.ops.concatenate([obs, keras.ops.one_hot(u, 3)], axis=1)
    hidden_layer = keras.layers.Dense(hidden, activation="relu")(features)
    action = keras.layers.Dense(2)(hidden_layer)
    return keras.Model(inputs if command else obs, action)


def reference_loss(y_true, y_pred):
    """The grader's loss for its own training (the step checks, the brief fits, the
    preflight): the log-cosh of each action's error, averaged over the two actions and
    summed over the rows (a Gaussian policy's extra outputs are ignored). Summed, not
    averaged, over the rows, it answers no part; Adam, which every fit here uses, is
    scale-invariant, so it trains as a mean would."""
    import keras

    return keras.ops.sum(keras.losses.log_cosh(y_true, y_pred[:, :2]))
