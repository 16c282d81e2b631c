"""bench.foreign_networks: each network fills the model blanks of a copy of the training
files, and the filled scripts build networks of the shapes the scripts expect."""
import ast
import importlib.util
import os

import numpy as np
import pytest

from bench import foreign_networks

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.mark.parametrize("network", list(foreign_networks.TRUNKS))
@pytest.mark.parametrize("kind", list(foreign_networks.SCRIPTS))
def test_each_network_fills_exactly_the_model_blank(network, kind):
    script, _, part = foreign_networks.SCRIPTS[kind]
    with open(os.path.join(ROOT, script), encoding="utf-8") as file:
        text = file.read()
    new = foreign_networks.filled(text, part, foreign_networks.network_source(network, part))
    ast.parse(new)
    assert foreign_networks.TRUNKS[network] in new
    assert new.count("# BEGIN SOLUTION") == text.count("# BEGIN SOLUTION")
    # everything outside the blank is the script's own
    assert new.split(f"{part}\n", 1)[0] == text.split(f"{part}\n", 1)[0]
    assert new.rsplit("# END SOLUTION", 1)[1] == text.rsplit("# END SOLUTION", 1)[1]


def test_a_script_without_the_blank_is_an_error():
    with pytest.raises(RuntimeError, match="no single blank il_model"):
        foreign_networks.filled("def build_model():\n    pass\n", "il_model", "    return 1\n")


def load(path: str, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("network", list(foreign_networks.TRUNKS))
def test_the_filled_scripts_build_networks_of_the_scripts_shapes(network, tmp_path):
    """IL's network gives (N, 2) and ILDIST's (N, 6), its covariance positive definite."""
    tree = foreign_networks.make_tree(str(tmp_path), network)
    x = np.random.default_rng(0).normal(size=(50, 5)) * 10
    il = load(os.path.join(tree, "train_il.py"), f"foreign_il_{network}").build_model(x, "intersection", "m")
    ildist = load(os.path.join(tree, "train_ildist.py"), f"foreign_ildist_{network}").build_model(
        x, "intersection", "m", 0.12)
    assert tuple(il(x[:3]).shape) == (3, 2)
    covariance = np.asarray(ildist(x[:3]))[:, 2:].reshape(3, 2, 2)
    assert np.all(np.linalg.eigvalsh(covariance) >= 0.12 ** 2 * 0.99)


def test_ours_is_the_solution_as_it_is(tmp_path):
    """The baseline row trains the scripts unchanged."""
    tree = foreign_networks.make_tree(str(tmp_path), foreign_networks.OURS)
    for script, _, _ in foreign_networks.SCRIPTS.values():
        with open(os.path.join(ROOT, script), encoding="utf-8") as ours, \
                open(os.path.join(tree, script), encoding="utf-8") as copied:
            assert copied.read() == ours.read()


def test_an_update_replaces_only_the_rows_run():
    import pandas as pd

    old = pd.DataFrame({"network": ["ours", "raw", "raw"], "kind": ["IL", "IL", "ILDIST"],
                        "scenario": ["intersection"] * 3, "goal": ["left"] * 3, "success": [1.0, 0.5, 0.1]})
    new = pd.DataFrame({"network": ["raw", "wide"], "kind": ["ILDIST", "IL"],
                        "scenario": ["intersection"] * 2, "goal": ["left"] * 2, "success": [0.9, 1.0]})
    merged = foreign_networks.updated(old, new)
    assert merged["success"].tolist() == [1.0, 0.5, 0.9, 1.0]
    assert merged["network"].tolist() == ["ours", "raw", "raw", "wide"]
