"""Study options written once (harness/options.py): a config field is its option, so the
parser, the mapping from arguments to the config and the stored settings follow the field."""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass

import pytest

from harness.options import add_options, cli_fields, config_from, floats, option


@dataclass(frozen=True)
class _Preset:
    hs: tuple[float, ...]
    description: str


@dataclass(frozen=True, kw_only=True)
class _Toy:
    hs: tuple[float, ...] = option("--h", "comma list of h", default=(1.0,), parse=floats, preset=True)
    threads: int = option("--threads", "threads", default=1, parse=int)
    mode: str = option("--mode", "a mode", default="a", choices=("a", "b"))
    label: str = "not an option"


PRESETS = {"quick": _Preset((0.5, 0.25), "two sizes"), "full": _Preset((0.5, 0.25, 0.125), "three")}


def _parsed(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_options(parser, _Toy, PRESETS)
    return parser.parse_args(list(argv))


def test_a_field_is_its_option_its_default_and_its_help() -> None:
    parser = argparse.ArgumentParser(formatter_class=lambda prog: argparse.HelpFormatter(prog, width=300))
    add_options(parser, _Toy, PRESETS)
    text = parser.format_help()
    assert "--h H" in text and "(default: the preset's; quick: 0.5,0.25)" in text
    assert "threads (default: 1)" in text and "--label" not in text
    assert config_from(_parsed(), _Toy, PRESETS) == _Toy(hs=(0.5, 0.25))
    assert config_from(_parsed("--preset", "full"), _Toy, PRESETS).hs == (0.5, 0.25, 0.125)
    assert config_from(_parsed("--h", "0.1,0.2", "--threads", "3", "--mode", "b"), _Toy, PRESETS) == \
        _Toy(hs=(0.1, 0.2), threads=3, mode="b")
    assert config_from(_parsed(), _Toy, PRESETS, label="given").label == "given"
    with pytest.raises(SystemExit):
        _parsed("--mode", "c")


def test_every_study_command_offers_its_config_s_options() -> None:
    """The real parser: each study's subcommand has one option per option field of its config."""
    from harness.studies.accuracy import AccuracyConfig
    from harness.cli import build_parser
    from harness.studies.effects import EffectSweepConfig
    from harness.studies.ladder import LadderConfig
    from harness.studies.skin import SkinSweepConfig
    from harness.studies.peers import PeersConfig
    from harness.studies.stress import StressConfig
    from harness.studies.sweep import SweepConfig
    from harness.studies.threads import ThreadSweepConfig

    parser = build_parser()
    commands = next(action for action in parser._actions if isinstance(action, argparse._SubParsersAction))
    for command, config_type in (("sweep-n", SweepConfig), ("sweep-threads", ThreadSweepConfig),
                                 ("sweep-effects", EffectSweepConfig), ("accuracy", AccuracyConfig),
                                 ("stress", StressConfig), ("peers", PeersConfig), ("sweep-skin", SkinSweepConfig),
                                 ("sweep-ladder", LadderConfig)):
        offered = {string for action in commands.choices[command]._actions for string in action.option_strings}
        wanted = {cli.flag for _, cli in cli_fields(config_type)}
        assert wanted <= offered, (command, sorted(wanted - offered))
        assert all(field.name in {f.name for f in dataclasses.fields(config_type)} for field, _ in cli_fields(config_type))
