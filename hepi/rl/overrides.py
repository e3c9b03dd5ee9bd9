"""``hepi train``'s overrides checked before Hydra runs: a misspelt key or group choice in one line
naming the closest valid ones (difflib), and the first job of a sweep (for ``-m ... --cfg job``)."""

from __future__ import annotations

import difflib
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

INTERNAL_GROUPS = ("preset_task", "preset_model")  # composed from the others, never picked by a user
_ABSENT = object()


def _parse(overrides: list[str]) -> list[Any]:
    """Hydra's parsed overrides (``hydra.core.override_parser.types.Override``)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    return OverridesParser.create().parse_overrides(overrides)


def _values(override: Any) -> list[str]:
    """The values of an override: each of a sweep's (``a,b``, ``range(3)``, ``choice(...)``), or its one."""
    if override.is_sweep_override():
        return list(override.sweep_string_iterator())
    return [override.get_value_element_as_str()]


def groups(config_dir: Path) -> list[str]:
    """The config groups a user picks: the folders of ``config_dir`` but the internal ones."""
    return sorted(p.name for p in config_dir.iterdir() if p.is_dir() and p.name not in INTERNAL_GROUPS)


def _choices(config_dir: Path, group: str) -> list[str]:
    return sorted(p.stem for p in (config_dir / group).glob("*.yaml"))


def _closest(word: str, candidates: list[str]) -> str:
    """ "did you mean a or b? " for the candidates closest to ``word`` (empty if none is close)."""
    close = difflib.get_close_matches(word, candidates, n=3, cutoff=0.6)
    return f"did you mean {' or '.join(close)}? " if close else ""


def _bad_choice(config_dir: Path, override: Any) -> str | None:
    group = override.key_or_group
    choices = _choices(config_dir, group)
    for value in _values(override):
        if value not in choices:
            return f"unknown {group} {value!r}; {_closest(value, choices)}choose one of: {', '.join(choices)}"
    return None


def _keys(node: Any, prefix: str = "") -> list[str]:
    """Every dotted key of a config: the leaves and the nodes above them."""
    if not isinstance(node, dict):
        return []
    out = []
    for key, value in node.items():
        name = f"{prefix}{key}"
        out += [name, *_keys(value, name + ".")]
    return out


def _is_open(cfg: DictConfig, key: str) -> bool:
    """Whether ``key``'s parent is an open mapping of the schema (task.options, model.options, algo,
    critic: a ``dict[str, Any]``, whose new entries Hydra takes with ``+KEY=VALUE``)."""
    parent = key.rpartition(".")[0]
    node = OmegaConf.select(cfg, parent) if parent else cfg
    return isinstance(node, DictConfig) and node._metadata.object_type is dict


def _bad_key(cfg: DictConfig, override: Any) -> str | None:
    key = override.key_or_group
    if OmegaConf.select(cfg, key, default=_ABSENT, throw_on_missing=False) is not _ABSENT:
        return None
    hint = _closest(key, _keys(OmegaConf.to_container(cfg)))
    if _is_open(cfg, key):
        value = override.get_value_element_as_str() if not override.is_sweep_override() else "VALUE"
        return (f"{key} is not set by this config; {hint}(a new option: +{key}={value}; "
                f"the options: hepi train --cfg job)")
    return f"unknown key {key!r}; {hint}(every key: hepi train --help)"


def compose(config_dir: Path, overrides: list[str], hydra: bool = False) -> DictConfig:
    """``config`` of ``config_dir`` with ``overrides`` (Hydra's compose API; no run), with Hydra's own
    node if ``hydra``."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    with initialize_config_dir(config_dir=str(config_dir), version_base="1.3"):
        return hydra_compose("config", overrides=overrides, return_hydra_config=hydra)


def bad_override(config_dir: Path, overrides: list[str]) -> str | None:
    """The error of an unknown group choice or key among ``overrides`` (one line, with the closest
    valid names), or None. Overrides that add (``+``), delete (``~``) or address Hydra are left to it."""
    try:
        parsed = _parse(overrides)
    except Exception:  # a syntax error: Hydra's own message says where
        return None
    plain = [o for o in parsed if not (o.is_add() or o.is_delete() or o.is_force_add())
             and o.package is None and not o.key_or_group.startswith("hydra")]
    names = groups(config_dir)
    picks = [o for o in plain if o.key_or_group in names]
    for override in picks:
        error = _bad_choice(config_dir, override)
        if error:
            return error
    keys = [o for o in plain if o.key_or_group not in names]
    if not keys:
        return None
    try:
        cfg = compose(config_dir, [f"{o.key_or_group}={_values(o)[0]}" for o in picks])
    except Exception:  # e.g. an experiment that needs -m: the checks that follow say so
        return None
    return next(filter(None, (_bad_key(cfg, o) for o in keys)), None)


def sweep_params(config_dir: Path, overrides: list[str]) -> dict[str, str]:
    """The sweep a config defines itself (``hydra.sweeper.params``, an experiment's), by key."""
    params = OmegaConf.select(compose(config_dir, overrides, hydra=True), "hydra.sweeper.params")
    if params is None:
        return {}
    return {str(k): str(v) for k, v in OmegaConf.to_container(params, resolve=True).items()}


def first_job(config_dir: Path, overrides: list[str]) -> list[str]:
    """The overrides of the first job of the sweep ``hepi train -m <overrides>`` runs: each swept key
    at its first value (the command line's sweeps before the config's own, an experiment's)."""
    parsed = _parse(overrides)
    line = [f"{o.get_key_element()}={_values(o)[0]}" if o.is_sweep_override() else o.input_line
            for o in parsed]
    swept = {o.get_key_element().lstrip("+~") for o in parsed}
    params = sweep_params(config_dir, [o.input_line for o in parsed if not o.is_sweep_override()])
    for key, value in params.items():
        if key not in swept:
            (override,) = _parse([f"{key}={value}"])
            line.append(f"{key}={_values(override)[0]}")
    return line
