"""The assignment's parts: the one table of them, and reading them from the files a student
fills in.

`PARTS` lists every part a student writes: its id (what the starter, the grader and
`python -m coursekit check PART` call it), the handout's problem number, the file and the
functions that hold it, and what it is. In the solution each part's lines stand between
`# BEGIN SOLUTION <number> <id>` and `# END SOLUTION` (coursekit.markers reads them); the
starter replaces them with the course's frame and a `raise NotImplementedError("Problem
<number>: ...")`, which `unfilled_part` recognizes so that a script can say which part is
missing in one line.

The scripts hand their parts to the library by argument. A bench, which is not one of
those scripts, asks for them here: `assignment_part("goal_posterior")` runs
intent_inference.py as a module (not as `__main__`) and returns its function. `root`
points at another tree (a student's).
"""
from __future__ import annotations

import os
import runpy
from dataclasses import dataclass

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@dataclass(frozen=True)
class Part:
    """One part of the assignment a student writes.

    id: its stable name (`il_loss`); number: the handout's problem (`2(ii)`); file: the
    assignment file that holds it; functions: the functions whose bodies are the part, the
    first the one graded; description: what to write, in a line."""
    id: str
    number: str
    file: str
    functions: tuple[str, ...]
    description: str


PARTS = (
    Part("il_model", "2(ii)", "train_il.py", ("build_model",),
         "the network's layers and forward pass, observation -> [steering, throttle]"),
    Part("il_loss", "2(ii)", "train_il.py", ("loss_fn",),
         "the loss between the network's actions and the expert's"),
    Part("il_step", "2(ii)", "train_il.py", ("train_step",),
         "one GradientTape step: the loss, its gradients, the optimizer's update"),
    Part("ildist_model", "2(viii)", "train_ildist.py", ("build_model",),
         "the network's layers and forward pass, observation -> mean and covariance"),
    Part("ildist_loss", "2(viii)", "train_ildist.py", ("loss_fn", "gaussian_nll"),
         "the negative log-likelihood of the expert's actions"),
    Part("ildist_step", "2(viii)", "train_ildist.py", ("train_step",),
         "one GradientTape step of the Gaussian policy"),
    Part("coil_model", "3(ii)", "train_coil.py", ("build_model",),
         "the branched network: a shared trunk, one head per goal, u picks the head"),
    Part("coil_loss", "3(ii)", "train_coil.py", ("loss_fn",),
         "the loss between the commanded head's actions and the expert's"),
    Part("coil_step", "3(ii)", "train_coil.py", ("train_step",),
         "one GradientTape step of the branched network"),
    Part("intent_posterior", "4(ii)", "intent_inference.py", ("goal_posterior",),
         "the goal posterior P(g | o, a), uniform prior"),
    Part("sa_posterior", "4(vi)", "shared_autonomy.py", ("goal_posterior",),
         "the goal posterior P(g | o, a), as in intent_inference.py"),
    Part("sa_robot_action", "4(vi)", "shared_autonomy.py", ("robot_action",),
         "the robot's action a_R, clipped to its limits"),
)
PART_IDS = {part.id: part for part in PARTS}
ASSIGNMENT_FILES = tuple(dict.fromkeys(part.file for part in PARTS))


def _part_files() -> dict[str, tuple[str, ...]]:
    files: dict[str, tuple[str, ...]] = {}
    for part in PARTS:
        for function in part.functions:
            files[function] = files.get(function, ()) + (part.file,)
    return files


# Each function and the files of the handout that hold it; a function the handout asks for
# in two files (the goal posterior) is read from the first.
PART_FILES = _part_files()


def part_named(part_id: str) -> Part:
    """The part whose id is `part_id`; a ValueError names the valid ids."""
    if part_id not in PART_IDS:
        raise ValueError(f"unknown part {part_id!r}: choose one of {', '.join(PART_IDS)}")
    return PART_IDS[part_id]


def select_parts(selector: str) -> tuple[Part, ...]:
    """The parts that `selector` names: a part id (`il_loss`), a problem number of the
    handout (`2(ii)`: its parts) or an assignment file (`train_il.py`: its parts). A
    ValueError names what is valid."""
    chosen = tuple(part for part in PARTS if selector in (part.id, part.number, part.file))
    if not chosen:
        numbers = ", ".join(dict.fromkeys(part.number for part in PARTS))
        raise ValueError(f"unknown part {selector!r}: give a part id ({', '.join(PART_IDS)}), "
                         f"a problem ({numbers}) or a file ({', '.join(ASSIGNMENT_FILES)})")
    return chosen


def unfilled_message(part: Part, function: str) -> str:
    """The message of the NotImplementedError that the starter raises where `function` of
    `part` is still to be written."""
    return f"Problem {part.number}: write {function}: {part.description}"


def unfilled_part(error: BaseException) -> tuple[Part, str] | None:
    """(the part, the function) whose starter frame raised `error`, or None where `error` is
    anything else.

    The starter's raise is a NotImplementedError with `unfilled_message`, raised in the
    part's own function of its own file. Inside a tf.function TensorFlow runs a converted
    copy of that function (named `tf__<name>`, in a generated file, with the module's
    globals) and re-raises the error as a new one of the same type, the original as its
    context; so the chain of causes and contexts is searched and both names are accepted.
    A NotImplementedError raised anywhere else, or with another message, is not a part's.
    """
    seen = set()
    while error is not None and id(error) not in seen:
        seen.add(id(error))
        if isinstance(error, NotImplementedError) and error.__traceback__ is not None:
            innermost = error.__traceback__
            while innermost.tb_next is not None:
                innermost = innermost.tb_next
            frame = innermost.tb_frame
            files = {os.path.basename(frame.f_code.co_filename),
                     os.path.basename(frame.f_globals.get("__file__") or "")}
            function = frame.f_code.co_name.removeprefix("tf__")
            for part in PARTS:
                if (part.file in files and function in part.functions
                        and str(error) == unfilled_message(part, function)):
                    return part, function
        error = error.__cause__ or error.__context__
    return None


_LOADED: dict = {}  # each assignment file's globals, by path: run once per process


def assignment_part(name: str, script: str | None = None, root: str = ROOT):
    """The function `name` of the assignment file `script` (default: the first file that
    PART_FILES gives for it) under `root`. Each file is run once per process."""
    if name not in PART_FILES:
        raise ValueError(f"unknown part {name!r}: choose one of {', '.join(PART_FILES)}")
    script = script or PART_FILES[name][0]
    if script not in PART_FILES[name]:
        raise ValueError(f"{script} holds no {name}: {name} is in {', '.join(PART_FILES[name])}")
    path = os.path.join(root, script)
    if path not in _LOADED:
        _LOADED[path] = runpy.run_path(path, run_name=os.path.splitext(script)[0] + "_part")
    return _LOADED[path][name]
