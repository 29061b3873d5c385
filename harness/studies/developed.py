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
    """A dam break per scheme at the same n, each timed from its state at develop_time."""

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
    theirs = _source_settings(source)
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


def _source_settings(source: Path) -> dict[str, Any]:
    """The settings of the study `source`, which holds developed states; HarnessInputError
    (one line) where it is no such study."""
    if not source.is_dir():
        raise HarnessInputError(f"--developed-from {source}: no such folder")
    try:
        settings = json.loads((source / "meta.json").read_text(encoding="utf-8"))["settings"]
        if not isinstance(settings["developed"], dict):
            raise TypeError
    except (OSError, ValueError, KeyError, TypeError):
        raise HarnessInputError(f"--developed-from {source}: not a study with developed states "
                                "(a ladder or skin study's meta.json)") from None
    return settings


def source_scenes(source: Path, driver: Driver, repo_root: Path = REPO_ROOT) -> tuple[list[Scene], dict[str, Any]]:
    """The dam breaks the study `source` developed, at its spacing, and its settings (what
    `reused` checks the states against): a study that times another's states as they were
    made, whatever its own options (`sphbench ab --developed-from`)."""
    settings = _source_settings(source)
    try:
        scene_paths = tuple(Path(path) if Path(path).is_absolute() else Path(repo_root) / path
                            for path in settings["scene_paths"])
        spacing = float(settings["spacing"])
    except (KeyError, TypeError, ValueError):
        raise HarnessInputError(f"--developed-from {source}: its meta.json names no scenes and spacing") from None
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
    initial = Path("initial.npy") if scene.has_velocity else None
    ours = _flags(driver.command(scene, "-", initial, time=settings.get("develop_time"), out=Path("-"),
                                 threads=1)[1:])
    theirs = _flags(recorded)
    for flag in sorted((set(ours) | set(theirs)) - _NOT_THE_FLOW):
        if _resolved(driver, ours, flag) != _resolved(driver, theirs, flag):
            raise HarnessInputError(f"--developed-from {source}: its {scene.name} was developed with {flag} "
                                    f"{theirs.get(flag, '(none)')}, this study's scene gives "
                                    f"{ours.get(flag, '(none)')}: another flow")


def _resolved(driver: Driver, flags: dict[str, str], name: str) -> Any:
    """The value flag `name` takes in a command of these flags, as the driver resolves it: its
    text read as its kind, or, where it is not given, its default (under the command's scheme,
    given its other flags); the text as it is for a flag this driver does not know."""
    known = {flag.name: flag for flag in driver.flags}
    flag = known.get(name)
    if flag is None:
        return flags.get(name)
    if name in flags:
        try:
            return flag.read(flags[name])
        except ValueError:
            return flags[name]
    scheme = flags.get("--scheme", known["--scheme"].default if "--scheme" in known else None)
    return flag.default_for(str(scheme), given=flags)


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
