"""The command-line entry: Hydra config in, validated run out, one clear line on bad input."""

from __future__ import annotations

import contextlib
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from ideas import mpi
from ideas.exit_codes import EXIT_BAD_INPUT
from ideas.failures import first_line
from ideas.hyperparameters import ConfigError

if TYPE_CHECKING:
    from ideas.checkpoint import TrainingCheckpoint
    from ideas.config import RunSpec


@dataclass
class ValidatedRun:
    """A command line that passed every check: the run, its config and where it writes."""

    spec: RunSpec
    config: dict[str, Any]
    output_dir: Path
    resumed: TrainingCheckpoint | None


def validate(config: dict[str, Any], overrides: list[str], output_dir: Path) -> ValidatedRun:
    """Every check of a composed config before anything starts (no env, no MLflow run, nothing written
    but a probe file): settings, resume target, output directory, tracking store, video backend.

    Args:
        config: the composed config as a plain dict (interpolations resolved, no ``hydra`` node).
        overrides: the command line's overrides (a resumed run may change only some keys).
        output_dir: where Hydra would put the run.

    Raises:
        ConfigError: one line naming the problem and the fix.
    """
    from ideas.config import load_spec

    resumed = None
    if config.get("resume"):
        from ideas.resume import prepare

        config, resumed = prepare(config, overrides)
        output_dir = Path(resumed.run_dir)
    spec = load_spec(config)
    check_writable(output_dir)
    check_tracking(spec.run.mlflow.tracking_uri, spec.run.mlflow.experiment)
    if spec.run.video:
        check_video()
    return ValidatedRun(spec, config, output_dir, resumed)


def run_job(cfg: DictConfig) -> int:
    """Validate ``cfg`` and train; returns the exit code (2 for bad input, before any env or MLflow run)."""
    from hydra.core.hydra_config import HydraConfig

    hydra_dir = Path(HydraConfig.get().runtime.output_dir)
    try:
        container = OmegaConf.to_container(cfg, resolve=True)
        container.pop("hydra", None)
        run = validate(container, list(HydraConfig.get().overrides.task), hydra_dir)
        lock = claim_on_root(run.output_dir, resuming=run.resumed is not None)
    except (ConfigError, OmegaConfBaseException) as exc:
        message = first_line(exc)
        label = sweep_job_label()
        if mpi.is_root():
            print(f"error: {label + ': ' if label else ''}{message}", file=sys.stderr)
            remove_unused_output_dir(hydra_dir)
        return EXIT_BAD_INPUT
    from ideas.runner import execute

    try:
        return execute(run.spec, run.config, run.output_dir, run.resumed)
    finally:
        if lock is not None:
            lock.close()


HYDRA_FILES = {".hydra", "train.log"}


def remove_unused_output_dir(directory: Path) -> None:
    """Remove the folder Hydra made for a rejected command if it holds only Hydra's own files (and its
    ``outputs/<date>`` parent and ``outputs`` if they are left empty), so bad input leaves nothing behind."""
    import shutil

    if not directory.is_dir() or not {p.name for p in directory.iterdir()} <= HYDRA_FILES:
        return
    shutil.rmtree(directory, ignore_errors=True)
    if directory.parent.parent.name in ("outputs", "multirun"):
        with contextlib.suppress(OSError):
            directory.parent.rmdir()
            directory.parent.parent.rmdir()


def sweep_job_label() -> str | None:
    """``job #N (its overrides)`` inside a Hydra sweep (``-m``), else None."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    config = HydraConfig.get()
    if config.mode != RunMode.MULTIRUN:
        return None
    return f"job #{config.job.num} ({' '.join(config.overrides.task)})"


def claim_on_root(output_dir: Path, resuming: bool) -> IO[str] | None:
    """Rank 0 claims the run directory (see :mod:`ideas.run_directory`); every rank raises its ConfigError."""
    from ideas.run_directory import claim

    lock, problem = None, None
    if mpi.is_root():
        try:
            lock = claim(output_dir, resuming)
        except ConfigError as exc:
            problem = str(exc)
    problem = mpi.broadcast(problem)
    if problem:
        raise ConfigError(problem)
    return lock


def check_tracking(uri: str, experiment: str) -> None:
    """Raise ConfigError if runs cannot be recorded in ``experiment`` at ``uri`` (rank 0 checks, every rank
    gets its answer)."""
    from ideas.tracking import experiment_problem, tracking_uri_problem

    problem = None
    if mpi.is_root():
        problem = tracking_uri_problem(uri) or experiment_problem(uri, experiment)
    problem = mpi.broadcast(problem)
    if problem:
        raise ConfigError(problem)


def check_video() -> None:
    """Raise ConfigError if ``video=true`` cannot render (no headless OpenGL library)."""
    from ideas.rendering import gl_problem

    problem = gl_problem()
    if problem:
        raise ConfigError(problem)


def check_writable(directory: Path) -> None:
    """Raise ConfigError unless files can be created in ``directory``."""

    try:
        directory.mkdir(parents=True, exist_ok=True)
        probe = directory / ".write_test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ConfigError(
            f"output directory {directory} is not writable ({exc.strerror}); choose another with hydra.run.dir=<dir>"
        ) from None


def composition_error(argv: list[str], config_dir: Path) -> str | None:
    """One line describing why Hydra cannot compose ``argv`` (unknown group option or key), else None.

    Hydra's own report of these errors spans many lines; this check composes the same overrides first (for
    a sweep, ``-m``, every swept key with its first value; each job's values are validated as it starts).
    Command lines with other flags or a changed config search path are left to Hydra.
    """
    other_flags = [a for a in argv if a.startswith("-") and a not in ("-m", "--multirun")]
    if other_flags or any(a.startswith(("hydra.searchpath", "hydra/")) for a in argv):
        return None
    from hydra import compose, initialize_config_dir
    from hydra.errors import HydraException, MissingConfigException

    try:
        argv = [first_sweep_value(a) for a in argv if not a.startswith(("-", "hydra."))]
    except HydraException as exc:
        return f"{str(exc).splitlines()[0]} Bad override syntax; `--help` lists the keys."

    try:
        with initialize_config_dir(config_dir=str(config_dir.resolve()), version_base=None):
            compose("config", overrides=argv)
    except MissingConfigException as exc:
        group, _, option = (exc.missing_cfg_file or "").partition("/")
        return f"unknown {group} '{option}'; available: {', '.join(exc.options or [])} (pass {group}=<one of them>)"
    except HydraException as exc:
        first = str(exc).splitlines()[0]
        key = re.search(r"override '([^']+)'", first)
        if key and any(a.startswith("resume=") for a in argv):
            from ideas.resume import CHANGEABLE

            changeable = ", ".join(k for k in CHANGEABLE if k != "resume")
            return (
                f"resume: {key.group(1)} may not be given: a resumed run keeps its own algorithm and env settings "
                f"(it may change only {changeable}); drop that override"
            )
        return f"{first} Unknown key or bad override syntax; `--help` lists the keys."
    return None


def first_sweep_value(override: str) -> str:
    """``key=a,b`` (a sweep) -> ``key=a``; any other override unchanged."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    (parsed,) = OverridesParser.create().parse_overrides([override])
    if not parsed.is_sweep_override():
        return override
    return f"{parsed.get_key_element()}={next(parsed.sweep_string_iterator())}"


def output_dir_problem(argv: list[str]) -> str | None:
    """One line if Hydra could not create its output directory (``hydra.run.dir`` or ``./outputs``), else None."""
    from ideas.writable import unwritable_ancestor

    target = next((Path(a.split("=", 1)[1]) for a in argv if a.startswith("hydra.run.dir=")), Path("outputs"))
    blocker = unwritable_ancestor(target)
    if blocker is None:
        return None
    fix = "choose one with hydra.run.dir=<dir>"
    return f"output directory {target} cannot be created ({blocker} is not writable); {fix}"


def help_text(argv: list[str], config_dir: Path) -> str:
    """``--help``: the config groups and every key of the configuration ``argv`` selects, with its value,
    its type and range and its help, as the settings, the plugin and the env declare them."""
    import dataclasses

    from ideas.config import spec_from_overrides
    from ideas.hyperparameters import allowed_text, declared_types, dotted

    overrides = [a for a in argv if not a.startswith(("-", "hydra"))]
    spec = spec_from_overrides(overrides, config_dir)

    def rows(instance: object, prefix: str) -> list[str]:
        lines, hints = [], declared_types(type(instance))
        for field in dataclasses.fields(instance):
            value, key = getattr(instance, field.name), dotted(prefix, field.name)
            if dataclasses.is_dataclass(value):
                lines += rows(value, key)
            else:
                shown = yaml_text(value)
                lines.append(f"  {key}={shown}  ({allowed_text(field, hints[field.name])}) {field.metadata['help']}")
        return lines

    groups = {g: sorted(p.stem for p in (config_dir / g).glob("*.yaml")) for g in ("algorithm", "env")}
    return "\n".join(
        [
            "python -m ideas.train [group=option ...] [key=value ...]   (also: experiment/train.py, ideas-train)",
            "",
            "Config groups (choose one with group=option):",
            *(f"  {group}: {', '.join(options)}" for group, options in groups.items()),
            "",
            f"Keys of algorithm={spec.algorithm_name} env={spec.env_name} (value, allowed, help); "
            "`algorithm=<name> env=<name> --help` shows another plugin's or env's:",
            *rows(spec.run, ""),
            *rows(spec.algorithm_hp, "algorithm"),
            *rows(spec.env_params, "env"),
            "",
            "Hydra: --cfg job prints the composed config, -m key=a,b sweeps, --hydra-help shows Hydra's own flags.",
        ]
    )


def yaml_text(value: object) -> str:
    """A value as it is typed on the command line: true, null, [256,256]."""
    if isinstance(value, bool) or value is None:
        return {True: "true", False: "false", None: "null"}[value]
    if isinstance(value, tuple):
        return "[" + ",".join(map(yaml_text, value)) + "]"
    return str(value)


def mpi_overrides(argv: list[str]) -> list[str]:
    """Extra Hydra overrides so all MPI ranks share rank 0's output directory and only rank 0 writes logs."""
    if mpi.world_size() == 1:
        return []
    from datetime import datetime

    extra = []
    if not any(a.startswith("hydra.run.dir=") for a in argv):
        run_dir = mpi.broadcast(datetime.now().strftime("outputs/%Y-%m-%d/%H-%M-%S-%f") if mpi.is_root() else None)
        extra.append(f"hydra.run.dir={run_dir}")
    if not mpi.is_root():
        extra += ["hydra.output_subdir=null", "hydra/job_logging=disabled", "hydra/hydra_logging=disabled"]
    return extra
