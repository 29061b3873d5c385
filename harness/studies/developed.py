"""Studies timed from a developed flow (sweep-skin, sweep-ladder): a variant
with Verlet lists rebuilds once a particle has moved half its skin, so a dam
break timed from rest, where nothing moves yet, would hide what the rebuilds
cost. Each scene first runs untimed to a simulated time; every timed run
starts from its final state (`<scene>-developed.npy`, kept in the study
folder) with that run's mass and speed of sound, so every run of a scene
times the same steps of the same flow.

The states are made and the runs' steps piloted before the study folder
exists, in a scratch folder (a failure there leaves no study), then moved
into the folder."""

from __future__ import annotations

import json
import shutil
import tempfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from harness.build import REPO_ROOT
from harness.driver import Driver, RunError, openmp_environment
from harness.errors import HarnessInputError
from harness.options import option
from harness.particles import ParticleFileError, load_particles, precision_of
from harness.provenance import physical_cores
from harness.scene import Scene
from harness.schedule import clamp_steps
from harness.studies.runner import DamBreakOptions, dam_break_scenes
from harness.study import StudyWriter

PILOT_STEPS = 5


@dataclass(frozen=True, kw_only=True)
class DevelopedOptions(DamBreakOptions):
    """A dam break per scheme at one fill spacing (the schemes' fills can differ by a row), each
    timed from its state at develop_time."""

    develop_time: float = option("--develop-time", "simulated time each dam break runs, untimed, before the "
                                 "timed runs start from its state", default=0.25, parse=float)
    develop_variant: str = option("--develop-variant", "variant that runs the untimed development (another "
                                  "variant's flow differs by rounding only; a faster one saves minutes at large n)",
                                  default="", default_text="sweep-ladder: the recommended variant; sweep-skin: "
                                  "the first of --variants")
    developed_from: Path | None = option("--developed-from", "a ladder or skin study folder whose developed states "
                                         "the timed runs start from, instead of developing them again (the same "
                                         "flow, bit for bit, on any machine; its scenes, spacing, --develop-time "
                                         "and precision must be these)", default=None, parse=Path)

# What a study whose states are reused must share with the study that reuses them.
SHARED_SETTINGS = ("scene_paths", "spacing", "develop_time")


def developed_study_scenes(options: DevelopedOptions, driver: Driver) -> list[Scene]:
    """The options' scenes (dam_break_scenes); HarnessInputError for a develop_time <= 0 or a
    development variant the driver does not have."""
    if not options.develop_time > 0:
        raise HarnessInputError(f"--develop-time must be > 0, got {options.develop_time}")
    if options.develop_variant and options.developed_from is not None:
        raise HarnessInputError("--develop-variant and --developed-from: the states are developed already, by "
                                "the variant their study's development command names")
    if options.develop_variant and driver.registry.get(options.develop_variant) is None:
        raise HarnessInputError(f"--develop-variant: no variant {options.develop_variant!r} "
                                f"(the driver has {', '.join(driver.registry.names)})")
    return dam_break_scenes(options, driver)


def development_variant(options: DevelopedOptions, default: str) -> str:
    """The variant that develops the flow: --develop-variant, else the study's default."""
    return options.develop_variant or default


@dataclass(frozen=True)
class Developed:
    """A scene's developed state and what its untimed run measured."""

    state: Path
    n: int
    mass: float
    c0: float | None  # the scheme's speed of sound (None: the scheme has no knob c0)
    time: float
    command: tuple[str, ...]

    def options(self) -> tuple[tuple[str, Any], ...]:
        """The flags (by key) every timed run from the state takes."""
        return (("mass", self.mass),) + ((("c0", self.c0),) if self.c0 is not None else ())

    def settings(self) -> dict[str, Any]:
        """For meta.json: how the state was made, and what the runs take from it."""
        return {"n": self.n, "mass": self.mass, "c0": self.c0, "time": self.time, "command": list(self.command)}


def develop(driver: Driver, scene: Scene, variant: str, time: float, folder: Path, timeout: float) -> Developed:
    """The scene run untimed to simulated time `time`, its final state in `folder`; a parallel
    variant on every core (a parallel variant's bits do not depend on its thread count, which
    tests/test_variants.py checks)."""
    state = folder / f"{scene.name}-developed.npy"
    initial = driver.initial_state(scene, folder)
    threads = physical_cores() if driver.registry[variant].parallel else 1
    command = driver.command(scene, variant, initial, time=time, out=state, threads=threads)
    try:
        result = driver.run(command, timeout, env=openmp_environment(threads))
    except RunError as exc:
        raise RunError(f"developing {scene.name} to t = {time:g}: {exc}", exc.returncode, exc.result,
                       exc.stderr) from exc
    finally:
        if initial is not None:
            initial.unlink(missing_ok=True)
    return Developed(state, int(result["n"]), float(result["mass"]), result.get("c0"), float(result["time"]),
                     tuple(str(part) for part in command[1:]))


def pilot_steps(driver: Driver, scene: Scene, variant: str, developed: Developed, warmup: int,
                target_seconds: float, min_steps: int, max_steps: int, timeout: float) -> int:
    """Timed steps for about target_seconds on one thread, from an untimed run from the state."""
    command = driver.command(scene, variant, developed.state, steps=PILOT_STEPS, warmup=warmup,
                             **dict(developed.options()))
    try:
        pilot = driver.run(command, timeout, env=openmp_environment(1))
    except RunError as exc:
        raise RunError(f"pilot run of {variant} on {scene.name}: {exc}", exc.returncode, exc.result,
                       exc.stderr) from exc
    per_step = pilot["seconds"] / max(pilot["steps"], 1)
    return clamp_steps(target_seconds / per_step, min_steps, max_steps)


def reused(driver: Driver, scenes: Sequence[Scene], source: Path, settings: dict[str, Any],
           folder: Path) -> dict[str, Developed]:
    """The developed states of the study `source`, copied into `folder`, with what its
    development measured; HarnessInputError (one line) when it is no such study, lacks a scene's
    state, or was developed otherwise (SHARED_SETTINGS, the build's precision)."""
    theirs = source_settings(source)
    made = theirs["developed"]
    differing = [key for key in SHARED_SETTINGS if theirs.get(key) != settings.get(key)]
    if differing:
        key = differing[0]
        raise HarnessInputError(f"--developed-from {source}: its {key} is {theirs.get(key)!r}, this study's "
                                f"{settings.get(key)!r}: the states are of another flow")
    build = driver.registry.build
    real = None if build is None else "float" if build.real_bytes == 4 else "double"
    states = {}
    for scene in scenes:
        state = source / f"{scene.name}-developed.npy"
        if scene.name not in made or not state.is_file():
            raise HarnessInputError(f"--developed-from {source}: no developed state of {scene.name} "
                                    f"({state.name})")
        entry = made[scene.name]
        _check_state(source, state, int(entry["n"]), real)
        _check_development(driver, scene, source, [str(part) for part in entry["command"]], settings)
        copy = Path(shutil.copy(state, folder / state.name))
        states[scene.name] = Developed(copy, int(entry["n"]), float(entry["mass"]), entry.get("c0"),
                                       float(entry["time"]), tuple(str(part) for part in entry["command"]))
    return states


# The studies that develop their states (an A/B study copies another's, with no scenes of its own).
DEVELOPING_KINDS = ("ladder", "skin_sweep")


def source_settings(source: Path) -> dict[str, Any]:
    """The settings of the study `source`, which holds developed states; HarnessInputError
    (one line) where it is no such study."""
    if not source.is_dir():
        raise HarnessInputError(f"--developed-from {source}: no such folder")
    try:
        meta = json.loads((source / "meta.json").read_text(encoding="utf-8"))
        kind, settings = meta.get("kind"), meta["settings"]
        if not isinstance(settings["developed"], dict):
            raise TypeError
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        raise HarnessInputError(f"--developed-from {source}: not a study with developed states "
                                "(a ladder or skin study's meta.json)") from None
    if kind not in DEVELOPING_KINDS:
        raise HarnessInputError(f"--developed-from {source}: its kind is {kind}, not a ladder or skin study (name "
                                "the study whose states it copied)")
    return settings


def check_source(source: Path, precision: str, repo_root: Path = REPO_ROOT) -> None:
    """What can be checked of the study `source` without a driver: it develops its states,
    names its scenes (files that exist) and spacing, and holds each state in this precision;
    HarnessInputError (one line) for the first that fails. A study that builds first calls
    this before the build."""
    settings = source_settings(source)
    _scene_paths_and_spacing(source, settings, repo_root)
    for name in settings["developed"]:
        state = source / f"{name}-developed.npy"
        if not state.is_file():
            raise HarnessInputError(f"--developed-from {source}: no developed state of {name} ({state.name})")
        try:
            theirs = precision_of(load_particles(state).dtype)
        except ParticleFileError as exc:
            raise HarnessInputError(f"--developed-from {source}: {exc}") from None
        if theirs != precision:
            raise HarnessInputError(f"--developed-from {source}: {state.name} is {theirs}, this build {precision}")


def _scene_paths_and_spacing(source: Path, settings: dict[str, Any], repo_root: Path) -> tuple[tuple[Path, ...], float]:
    try:
        scene_paths = tuple(Path(path) if Path(path).is_absolute() else Path(repo_root) / path
                            for path in settings["scene_paths"])
        spacing = float(settings["spacing"])
    except (KeyError, TypeError, ValueError):
        raise HarnessInputError(f"--developed-from {source}: its meta.json names no scenes and spacing") from None
    missing = [path for path in scene_paths if not path.is_file()]
    if missing:
        raise HarnessInputError(f"--developed-from {source}: its scene {missing[0]} is no file here")
    return scene_paths, spacing


def source_scenes(source: Path, driver: Driver, repo_root: Path = REPO_ROOT) -> tuple[list[Scene], dict[str, Any]]:
    """The dam breaks the study `source` developed, at its spacing, and its settings (what
    `reused` checks the states against): a study that times another's states as they were
    made, whatever its own options (`sphbench ab --developed-from`)."""
    settings = source_settings(source)
    scene_paths, spacing = _scene_paths_and_spacing(source, settings, repo_root)
    options = DamBreakOptions(binary=driver.binary, scene_paths=scene_paths, spacing=spacing)
    return dam_break_scenes(options, driver), settings


def _check_state(source: Path, state: Path, n: int, precision: str | None) -> None:
    """The state reads as a particle file of n records in the build's precision (None: a build
    that does not say)."""
    try:
        particles = load_particles(state)
    except ParticleFileError as exc:
        raise HarnessInputError(f"--developed-from {source}: {exc}") from None
    if particles.shape != (n,):
        raise HarnessInputError(f"--developed-from {source}: {state.name} holds {particles.shape} records, its "
                                f"development {n}")
    theirs = precision_of(particles.dtype)
    if precision is not None and theirs != precision:
        raise HarnessInputError(f"--developed-from {source}: {state.name} is {theirs}, this build {precision}")


# A development command's flags that name its files, thread count and variant, not its flow.
_NOT_THE_FLOW = {"--out", "--threads", "--variant", "--in"}


def _flags(command: Sequence[str]) -> dict[str, str]:
    """{flag: value} of a command line (a switch's value is "")."""
    flags, index = {}, 0
    while index < len(command):
        token = command[index]
        if token.startswith("--"):
            value = command[index + 1] if index + 1 < len(command) and not command[index + 1].startswith("--") else ""
            flags[token] = value
            index += 2 if value else 1
        else:
            index += 1
    return flags


def _check_development(driver: Driver, scene: Scene, source: Path, recorded: list[str],
                       settings: dict[str, Any]) -> None:
    """The recorded development ran this study's scene as it reads now (every flag of the
    flow: the physics, the fill, the box, the effects, the time). A flag one command lacks
    counts as the value the driver takes without it (a knob added after the development, at
    its default, is the same flow)."""
    ours = _flow_flags(driver, scene, settings.get("develop_time"))
    theirs = _flags(recorded)
    for flag in sorted((set(ours) | set(theirs)) - _NOT_THE_FLOW):
        if _resolved((driver,), ours, flag) != _resolved((driver,), theirs, flag):
            given = ours.get(flag, "(none)" if _known(driver, flag) else f"(none: this driver has no {flag})")
            raise HarnessInputError(f"--developed-from {source}: its {scene.name} was developed with {flag} "
                                    f"{theirs.get(flag, '(none)')}, this study's scene gives {given}: another flow")


def check_same_flow(scene: Scene, head: Driver, base: Driver, base_name: str) -> None:
    """Both builds run `scene` as the same flow: every flag of the flow resolves to the same
    value on both (a flag one driver lacks, at the other's default, is the same flow);
    HarnessInputError naming the flag otherwise (an older base that drops a knob the scene sets
    would time another flow)."""
    ours, theirs = _flow_flags(head, scene, None), _flow_flags(base, scene, None)
    for flag in sorted((set(ours) | set(theirs)) - _NOT_THE_FLOW):
        if _resolved((head, base), ours, flag) != _resolved((base, head), theirs, flag):
            given = theirs.get(flag, "(none)" if _known(base, flag) else f"(none: its driver has no {flag})")
            raise HarnessInputError(f"the base build ({base_name}) runs {scene.name} with {flag} {given}, the "
                                    f"head build with {ours.get(flag, '(none)')}: the two would time different "
                                    "flows")


def _flow_flags(driver: Driver, scene: Scene, time: float | None) -> dict[str, str]:
    """{flag: value} of the command with which `driver` runs `scene` (to `time`)."""
    initial = Path("initial.npy") if scene.has_velocity else None
    return _flags(driver.command(scene, "-", initial, time=time, out=Path("-"), threads=1)[1:])


def _known(driver: Driver, name: str) -> bool:
    return any(flag.name == name for flag in driver.flags)


def _resolved(drivers: Sequence[Driver], flags: dict[str, str], name: str) -> Any:
    """The value flag `name` takes in a command of these flags, as the first of `drivers` that
    has the flag resolves it: its text read as its kind, or, where it is not given, its default
    (under the command's scheme, given its other flags); the text as it is for a flag no
    driver knows."""
    flag = next((known for driver in drivers for known in driver.flags if known.name == name), None)
    if flag is None:
        return flags.get(name)
    try:
        if name in flags:
            return flag.read(flags[name])
        scheme = flags.get("--scheme") or next((known.default for driver in drivers for known in driver.flags
                                                if known.name == "--scheme"), None)
        return flag.default_for(str(scheme), given=flags)
    except ValueError:
        return flags.get(name)


@contextmanager
def developed_scenes(driver: Driver, scenes: Sequence[Scene], variant: str, time: float,
                     timeout: float, source: Path | None = None, settings: dict[str, Any] | None = None,
                     ) -> Iterator[tuple[dict[str, Developed], Callable[[StudyWriter], None]]]:
    """Each scene developed into a scratch folder, or with `source` its states copied from that
    study (its `settings` checked against these): (the states by scene name, `keep`). Call
    keep(writer) once the study folder exists: the states move into it, and the dictionary's
    entries then name them there."""
    with tempfile.TemporaryDirectory(prefix="sphbench-developed-") as scratch:
        if source is not None:
            states = reused(driver, scenes, Path(source), settings or {}, Path(scratch))
        else:
            states = {scene.name: develop(driver, scene, variant, time, Path(scratch), timeout)
                      for scene in scenes}

        def keep(writer: StudyWriter) -> None:
            for name, developed in states.items():
                moved = Path(shutil.move(str(developed.state), writer.folder / developed.state.name))
                states[name] = replace(developed, state=moved)

        yield states, keep
