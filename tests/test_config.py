"""The training schema (hepi.rl.config): every key typed, defaulted and bounded in one place."""

import dataclasses

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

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


def _flat(tree, prefix=""):
    """{"a.b": leaf} of a nested dict (an empty dict is a leaf)."""
    if isinstance(tree, dict) and tree:
        return {k: v for key, value in tree.items() for k, v in _flat(value, f"{prefix}{key}.").items()}
    return {prefix.rstrip("."): tree}


CONFIGS = train_cli.CONFIG_DIR
IDENTITY = ("task.id", "model.name", "algo.name")  # what a group's file is: never "redundant"


def _yaml(path, package=""):
    """A config file's values by dotted key at its package (``package`` + "."), Hydra's ``defaults``
    and ``hydra`` left out; {} for a file that does not exist."""
    if not path.is_file():
        return {}
    values = OmegaConf.to_container(OmegaConf.load(path), resolve=False)
    values = {k: v for k, v in (values or {}).items() if k not in ("defaults", "hydra")}
    return _flat({package: values} if package else values) if values else {}


def _layers(preset, task, model, algo):
    """The files ``config.yaml``'s defaults list merges for one choice of each group, in order."""
    per_task, per_model = CONFIGS / "preset_task" / preset, CONFIGS / "preset_model" / preset
    return [(f"task/{task}.yaml", _yaml(CONFIGS / "task" / f"{task}.yaml", "task")),
            (f"model/{model}.yaml", _yaml(CONFIGS / "model" / f"{model}.yaml", "model")),
            (f"algo/{algo}.yaml", _yaml(CONFIGS / "algo" / f"{algo}.yaml", "algo")),
            ("config.yaml", _yaml(CONFIGS / "config.yaml")),
            (f"preset/{preset}.yaml", _yaml(CONFIGS / "preset" / f"{preset}.yaml")),
            (f"preset_task/{preset}/{task}.yaml", _yaml(per_task / f"{task}.yaml")),
            (f"preset_model/{preset}/{model}.yaml", _yaml(per_model / f"{model}.yaml"))]


def _defaults(model, algo):
    """Every key's value before any file: the schema's, and the model's and algorithm's signatures'."""
    from hepi.nn import POLICIES
    from hepi.rl.losses import ALGOS

    target, fixed = POLICIES[model]
    options = {**_signature_defaults(target), **fixed}
    return {**_flat(OmegaConf.to_container(OmegaConf.structured(config.TrainConfig))),
            **{f"model.options.{k}": v for k, v in options.items() if k != "spec"},
            **{f"algo.{k}": v for k, v in _signature_defaults(ALGOS[algo]).items()}}


def _choices(group):
    return sorted(p.stem for p in (CONFIGS / group).glob("*.yaml"))


def test_a_config_file_sets_only_what_differs_from_what_it_overrides():
    """One home per setting: a value in configs/ that equals what it overrides (the schema's default,
    a class signature's, or an earlier file's) for every choice of the other groups is redundant,
    and so is one that a later file overrides in every composition it takes part in.
    (configs/model/ and configs/algo/ restate their signatures' options on purpose: the test above.)"""
    same, shadowed = {}, {}  # (file, key) -> whether it holds in every composition seen so far
    for preset in _choices("preset"):
        for task in _choices("task"):
            for model in _choices("model"):
                for algo in _choices("algo"):
                    current = _defaults(model, algo)
                    layers = _layers(preset, task, model, algo)
                    for i, (name, values) in enumerate(layers):
                        later = set().union(*(v for _, v in layers[i + 1:]))
                        for key, value in values.items():
                            if key in IDENTITY or "${" in str(value):
                                continue
                            equal = key in current and current[key] == value
                            same[name, key] = same.get((name, key), True) and equal
                            shadowed[name, key] = shadowed.get((name, key), True) and key in later
                        current.update(values)
    restated = [k for k, v in same.items() if v and not k[0].startswith(("model/", "algo/"))]
    assert not restated, f"values equal to what they override: {restated}"
    unused = [k for k, v in shadowed.items() if v]
    assert not unused, f"values every composition overrides: {unused}"
