"""The training schema (hepi.rl.config): every key typed, defaulted and bounded in one place."""

import dataclasses

import pytest
from hydra import compose, initialize_config_dir

from hepi.rl import config, train_cli
from hepi.rl.config import TrainConfig, validated


def _compose(*overrides):
    with initialize_config_dir(config_dir=str(train_cli.CONFIG_DIR), version_base="1.3"):
        return compose("config", overrides=list(overrides))


def test_every_key_has_a_docstring_and_the_composed_config_has_exactly_the_schemas_keys():
    """Each leaf of the schema is followed by its docstring; --help lists them."""
    nested = ("task", "model", "trust_region", "normalizer", "eval")  # the schema's own classes

    def leaves(node, prefix=""):
        for key, value in node.items():
            yield from leaves(value, f"{key}.") if key in nested and not prefix else [prefix + key]

    cfg = _compose("preset=cpu")
    assert set(cfg) == {f.name for f in dataclasses.fields(TrainConfig)}
    documented = config.key_docs()
    assert set(leaves(validated(cfg))) == set(documented)
    assert all(len(doc) > 10 for doc in documented.values())
    assert "eval.every" in config.help_text() and "Iterations between evaluations" in config.help_text()


def test_a_partial_dict_gets_the_defaults_and_the_paper_presets_values_come_from_yaml():
    cfg = validated({"task": {"id": "rope-closing"}, "num_envs": 16})
    assert cfg["task"] == {"id": "rope-closing", "options": {}} and cfg["num_envs"] == 16
    assert cfg["gamma"] == TrainConfig.gamma and cfg["trust_region"]["coef"] == 4.0
    assert validated(_compose("preset=cpu", "task=rigid-pushing"))["max_minutes"] == 90


@pytest.mark.parametrize(("override", "message"), [
    ("num_envs=many", "num_envs"),
    ("+num_env=4", "num_env"),
    ("gamma=1.5", "gamma must be > 0 and <= 1; got 1.5"),
    ("epochs=0", "epochs must be >= 1; got 0"),
    ("eval.num_envs=0", "eval.num_envs must be >= 1; got 0"),
    ("value_clip=-0.1", "value_clip must be > 0 (or null); got -0.1"),
])
def test_a_bad_key_or_value_is_refused_in_one_line_naming_it(override, message):
    with pytest.raises(Exception) as err:
        validated(_compose(override))
    text = str(err.value)
    assert message in text and "\n" not in text, text


def test_validated_names_an_unknown_key_of_a_python_dict():
    with pytest.raises(ValueError, match="lr_actr") as err:
        validated({"lr_actr": 1e-3})
    assert "\n" not in str(err.value)


def _signature_defaults(target) -> dict:
    import importlib
    import inspect

    if isinstance(target, str):
        module, name = target.split(":")
        target = getattr(importlib.import_module(module), name)
    return {k: p.default for k, p in inspect.signature(target.__init__).parameters.items()
            if p.default is not inspect.Parameter.empty}


def test_the_model_and_algo_yamls_restate_the_code_defaults_and_never_differ():
    """configs/model/*.yaml and configs/algo/*.yaml list the paper's values so that --help shows them
    and sweeps can address them; each equals the constructor's default, so a default lives in code."""
    from hepi.nn import POLICIES
    from hepi.rl.losses import ALGOS

    for name, (target, _) in POLICIES.items():
        options = _compose(f"model={name}").model.options
        defaults = _signature_defaults(target)
        assert options and all(defaults[k] == v for k, v in options.items()), (name, dict(options), defaults)
    for name, cls in ALGOS.items():
        algo = {k: v for k, v in validated(_compose(f"algo={name}"))["algo"].items() if k != "name"}
        defaults = _signature_defaults(cls)
        assert algo and all(defaults[k] == v for k, v in algo.items()), (name, algo, defaults)
