"""Study options written once. A study's config is a dataclass; a field that is
a command-line option says so in its metadata (`option(...)`), and from that
one field come the argparse option (`add_options`), the mapping from the
parsed arguments to the config (`config_from`) and, through the config, the
settings meta.json stores. A study adds an option by adding a field.

Every option's argparse default is None, so "not given" is seen: the config's
own default applies, or the preset's value where the field is a preset's
(`preset=True`: the preset has an attribute of the field's name)."""

from __future__ import annotations

import argparse
import dataclasses
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

PRESET_DEST = "preset"


@dataclass(frozen=True)
class Cli:
    """A config field's command-line option."""

    flag: str
    help: str
    parse: Callable[[str], Any] | None = None
    choices: tuple[str, ...] | None = None
    preset: bool = False             # its default is the preset's
    default_text: str | None = None  # how --help names the default, where its value does not say it


def option(flag: str, help: str, *, default: Any = dataclasses.MISSING,
           default_factory: Callable[[], Any] | Any = dataclasses.MISSING, parse: Callable[[str], Any] | None = None,
           choices: tuple[str, ...] | None = None, preset: bool = False, default_text: str | None = None) -> Any:
    """A dataclass field that is also the option `flag`."""
    cli = Cli(flag, help, parse, choices, preset, default_text)
    return dataclasses.field(default=default, default_factory=default_factory, metadata={"cli": cli})


def cli_fields(config_type: type) -> list[tuple[dataclasses.Field[Any], Cli]]:
    return [(item, item.metadata["cli"]) for item in dataclasses.fields(config_type) if "cli" in item.metadata]


def _default_text(item: dataclasses.Field[Any], cli: Cli, presets: Mapping[str, Any] | None) -> str:
    if cli.default_text is not None:
        return cli.default_text
    if cli.preset and presets:
        first = next(iter(presets))
        return f"the preset's; {first}: {_shown(getattr(presets[first], item.name))}"
    if item.default is dataclasses.MISSING or item.default is None:
        return ""
    return _shown(item.default)


def _shown(value: Any) -> str:
    if isinstance(value, (tuple, list)):
        return ",".join(_shown(part) for part in value) if value else "none"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def add_options(parser: argparse.ArgumentParser, config_type: type,
                presets: Mapping[str, Any] | None = None) -> None:
    """Every option field of `config_type` as an argparse option (and --preset, with each
    preset's description, where the study has presets)."""
    if presets:
        parser.add_argument("--preset", dest=PRESET_DEST, choices=sorted(presets), default=next(iter(presets)),
                            help="; ".join(f"{name}: {preset.description}" for name, preset in presets.items())
                            + f" (default: {next(iter(presets))})")
    for item, cli in cli_fields(config_type):
        default = _default_text(item, cli, presets)
        parser.add_argument(cli.flag, dest=item.name, type=cli.parse, choices=cli.choices, default=None,
                            metavar=None if cli.choices else cli.flag.lstrip("-").upper().replace("-", "_"),
                            help=(cli.help + (f" (default: {default})" if default else "")).replace("%", "%%"))


def config_from(args: argparse.Namespace, config_type: type, presets: Mapping[str, Any] | None = None,
                **given: Any) -> Any:
    """The config from the parsed arguments: each option given, else the preset's value for a
    preset field, else the field's own default; `given` supplies the fields the command
    resolves itself (the binary it built)."""
    preset = presets[getattr(args, PRESET_DEST)] if presets else None
    values: dict[str, Any] = {}
    for item, cli in cli_fields(config_type):
        value = getattr(args, item.name, None)
        if value is None and cli.preset and preset is not None:
            value = getattr(preset, item.name)
        if value is not None:
            values[item.name] = value
    if preset is not None and "preset" in {item.name for item in dataclasses.fields(config_type)}:
        values["preset"] = getattr(args, PRESET_DEST)
    return config_type(**values, **given)


def config_from_settings(config_type: type, settings: Mapping[str, Any], repo_root: Path, **given: Any) -> Any:
    """The config a study ran with, from the settings its meta.json stores (`settings()`:
    paths relative to the repository, tuples as lists), for `sphbench resume`; `given`
    supplies what is not stored (the binary). A stored key that is no field is ignored."""
    hints = typing.get_type_hints(config_type)
    values = {item.name: _typed(hints[item.name], settings[item.name], Path(repo_root))
              for item in dataclasses.fields(config_type) if item.name in settings and item.name not in given}
    return config_type(**values, **given)


def _typed(hint: Any, value: Any, repo_root: Path) -> Any:
    """A JSON value as the type `hint` names: Path (relative to the repository), tuple, or the
    one non-None member of an optional."""
    if value is None:
        return None
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        members = [member for member in typing.get_args(hint) if member is not type(None)]
        return _typed(members[0], value, repo_root) if len(members) == 1 else value
    if origin is tuple:
        member = typing.get_args(hint)[0] if typing.get_args(hint) else Any
        return tuple(_typed(member, item, repo_root) for item in value)
    if hint is Path:
        path = Path(value)
        return path if path.is_absolute() else repo_root / path
    return value


# Parsers of the comma-list options.

def paths(text: str) -> tuple[Path, ...]:
    return tuple(Path(item.strip()) for item in text.split(",") if item.strip())


def names(text: str) -> tuple[str, ...]:
    return tuple(name.strip() for name in text.split(",") if name.strip())


def ints(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(item) for item in text.split(",") if item.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a comma list of whole numbers: {text!r}") from None


def floats(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(item) for item in text.split(",") if item.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a comma list of numbers: {text!r}") from None


def fraction(text: str) -> float:
    """'5%' or '0.05': a fraction in [0, 1)."""
    try:
        value = float(text[:-1]) / 100 if text.endswith("%") else float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a fraction or a percentage: {text!r}") from None
    if not 0 <= value < 1:
        raise argparse.ArgumentTypeError(f"must be in [0%, 100%), got {text!r}")
    return value
