"""The training command line before Hydra sees it: its flags, the syntax of its overrides, the folders it would
write and the config it composes, every problem told in one line (Hydra's own reports span many lines, some
are tracebacks, and some mistakes it accepts: a list of algorithms merges them, an empty run directory writes
into the working directory).

Nothing here imports torch, MLflow or gymnasium, so a mistake on the command line is refused in a moment.
"""

from __future__ import annotations

import copy
import os
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ideas.hyperparameters import ConfigError
from ideas.writable import unwritable_ancestor

MULTIRUN = ("-m", "--multirun")
VALUE_FLAGS = ("--cfg", "-c", "--package", "-p")  # Hydra's flags that take a value and keep conf/ as the config
PLAIN_FLAGS = (*MULTIRUN, "--resolve", "-r", "--run")
PRINTING_FLAGS = ("--cfg", "-c")  # Hydra prints the config and exits: no run to validate
OUTPUT_DIRS = {"hydra.run.dir": "outputs", "hydra.sweep.dir": "multirun"}
SEARCHPATH = "hydra.searchpath="
JOB_NAME = "train"  # Hydra's job name: its log is <run dir>/train.log
SYNTAX_FIX = "quote a value that holds spaces or non-ASCII characters: key='value'"


@dataclass(frozen=True)
class CommandLine:
    """A training command line split into Hydra's flags and the overrides.

    Attributes:
        flags: the flags, e.g. ``["-m"]`` or ``["--cfg"]`` (their values dropped).
        overrides: the ``key=value`` overrides, in order.
        foreign: a flag or an override that changes where the config comes from or what Hydra does
            (``--config-dir``, ``--info``, ``hydra/launcher=…``, ``hydra.searchpath=…``): such a command line is
            left to Hydra.
    """

    flags: tuple[str, ...]
    overrides: tuple[str, ...]
    foreign: bool

    @classmethod
    def parse(cls, argv: list[str]) -> CommandLine:
        """Split ``argv`` (without the program name)."""
        flags, overrides, foreign = [], [], False
        args = iter(argv)
        for arg in args:
            if not arg.startswith("-"):
                overrides.append(arg)
                continue
            name = arg.split("=", 1)[0]
            flags.append(name)
            if name in VALUE_FLAGS and "=" not in arg:
                next(args, None)
            foreign = foreign or name not in VALUE_FLAGS + PLAIN_FLAGS
        foreign = foreign or any(o.startswith(("hydra/", "hydra.searchpath")) for o in overrides)
        return cls(tuple(flags), tuple(overrides), foreign)

    @property
    def multirun(self) -> bool:
        """``-m``: a sweep of jobs."""
        return any(flag in MULTIRUN for flag in self.flags)

    @property
    def printing(self) -> bool:
        """``--cfg``: Hydra prints the composed config instead of running."""
        return any(flag in PRINTING_FLAGS for flag in self.flags)

    def values(self) -> dict[str, Any]:
        """Each overridden key's value as Hydra parses it (the last override of a key wins).

        Raises:
            ConfigError: an override Hydra's grammar cannot read.
        """
        return {key: value for key, value in map(parsed, self.overrides)}


def parsed(override: str) -> tuple[str, Any]:
    """``key=value`` as Hydra reads it: the key and the value (a sweep's first value).

    Raises:
        ConfigError: Hydra's grammar cannot read the override (one line, with the fix).
    """
    element = _parse(override)
    if element.is_sweep_override():
        return element.get_key_element(), next(element.sweep_string_iterator())
    return element.get_key_element(), element.value()


def first_value(override: str) -> str:
    """``key=a,b`` (a sweep) -> ``key=a``; any other override unchanged.

    Raises:
        ConfigError: Hydra's grammar cannot read the override.
    """
    element = _parse(override)
    if not element.is_sweep_override():
        return override
    return f"{element.get_key_element()}={next(element.sweep_string_iterator())}"


def _parse(override: str) -> Any:
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    try:
        (element,) = OverridesParser.create().parse_overrides([override])
    except HydraException as exc:
        reason = str(exc).splitlines()[0]
        raise ConfigError(f"bad override syntax in '{override}' ({reason}); {SYNTAX_FIX}") from None
    return element


def command_line_problem(cmd: CommandLine, config_dir: Path) -> str | None:
    """The message of the first of :data:`COMMAND_LINE_CHECKS` that finds a problem with ``cmd``, else None: a
    command line Hydra would misread or that would write in the wrong place.

    Raises:
        ConfigError: an override Hydra's grammar cannot read.
    """
    return next((message for check in COMMAND_LINE_CHECKS if (message := check(cmd, config_dir)) is not None), None)


def output_dirs_problem(cmd: CommandLine, config_dir: Path) -> str | None:
    """One line if ``hydra.run.dir`` or ``hydra.sweep.dir`` is given and names no folder that could be created."""
    values = cmd.values()
    return next((p for key in OUTPUT_DIRS if key in values and (p := directory_problem(key, values[key]))), None)


def chdir_problem(cmd: CommandLine, config_dir: Path) -> str | None:
    """One line for ``hydra.job.chdir=true``, which would change what relative paths mean."""
    if str(cmd.values().get("hydra.job.chdir")).lower() != "true":
        return None
    return (
        "hydra.job.chdir=true is not supported: a run writes into its run directory without changing the "
        "working directory, so relative paths (the MLflow store, resume=) mean what they say; drop it"
    )


def resumed_sweep_problem(cmd: CommandLine, config_dir: Path) -> str | None:
    """One line for ``resume=`` in a sweep."""
    if cmd.multirun and "resume" in cmd.values():
        return "resume= continues one run and cannot be part of a sweep; drop -m"
    return None


def groups_problem(cmd: CommandLine, config_dir: Path) -> str | None:
    """One line for the first config group given no single option (``null``, or a list)."""
    values = cmd.values()
    given = (group for group in config_groups(config_dir) if group in values)
    return next((p for group in given if (p := group_problem(group, values[group], config_dir))), None)


def directory_problem(key: str, value: Any) -> str | None:
    """One line if ``key`` (``hydra.run.dir`` or ``hydra.sweep.dir``) names no folder that could be created."""
    if not isinstance(value, str) or not value.strip():
        return f"{key}= is empty: it would write into the working directory; name a folder, or leave {key} out"
    path = Path(value)
    limit = os.pathconf(path.anchor or ".", "PC_NAME_MAX")
    too_long = next((part for part in path.parts if len(os.fsencode(part)) > limit), None)
    if too_long is not None:
        return (
            f"{key}={value[:60]}…: the folder name '{too_long[:30]}…' is {len(os.fsencode(too_long))} bytes long, "
            f"more than the {limit} this file system allows; choose a shorter {key}"
        )
    return None


def group_problem(group: str, value: Any, config_dir: Path) -> str | None:
    """One line if ``group=value`` selects no single option of a config group (``null``, or a list)."""
    options = ", ".join(group_options(config_dir, group))
    if value is None:
        return f"{group}=null leaves the run without an {group}; choose one of {options}"
    if isinstance(value, list):
        shown = ",".join(map(str, value))
        return (
            f"{group}=[{shown}] selects several options at once (Hydra would merge them into one config); "
            f"choose one of {options}, or run each with -m {group}={shown}"
        )
    return None


def output_dir_problem(cmd: CommandLine, config_dir: Path) -> str | None:
    """One line if Hydra could not create its output folder (``hydra.run.dir``, or ``hydra.sweep.dir`` with
    ``-m``; by default ``./outputs`` or ``./multirun``), else None."""
    key = "hydra.sweep.dir" if cmd.multirun else "hydra.run.dir"
    values = cmd.values()
    target = Path(str(values[key])) if key in values else Path(OUTPUT_DIRS[key])
    blocker = unwritable_ancestor(target)
    if blocker is None:
        return None
    return f"output directory {target} cannot be created ({blocker} is not writable); choose one with {key}=<dir>"


COMMAND_LINE_CHECKS: tuple[Callable[[CommandLine, Path], str | None], ...] = (
    output_dirs_problem,
    chdir_problem,
    resumed_sweep_problem,
    groups_problem,
    output_dir_problem,
)


def composed(cmd: CommandLine, config_dir: Path) -> dict[str, Any]:
    """The config ``cmd`` composes, as a plain dict without Hydra's node (for a sweep: every swept key with its
    first value; each job's values are validated as it starts).

    Raises:
        ConfigError: an unknown group option or key, or bad syntax; one line naming the fix.
    """
    # Hydra's own keys stay out, except the search path, which can bring config groups (a user's plugin).
    overrides = [first_value(o) for o in cmd.overrides if not o.startswith("hydra.") or o.startswith(SEARCHPATH)]
    return plain(checked_composition(config_dir, overrides))


def job_config(cmd: CommandLine, config_dir: Path, extra: list[str]) -> Any:
    """The one config of a single run: ``cmd``'s overrides and ``extra`` (Hydra keys the entry adds) composed with
    Hydra's node, as Hydra's own run would compose them; Hydra's job runs it as it is (an OmegaConf
    ``DictConfig``).

    Raises:
        ConfigError: an unknown group option or key, or bad syntax; one line naming the fix.
    """
    return checked_composition(config_dir, [*cmd.overrides, *extra], hydra_node=True)


def checked_composition(config_dir: Path, overrides: list[str], hydra_node: bool = False) -> Any:
    """:func:`compose_config`, Hydra's refusal of an override told in one line.

    Raises:
        ConfigError: an unknown group option or key, or bad syntax; one line naming the fix.
    """
    from hydra.errors import HydraException, MissingConfigException

    try:
        return compose_config(config_dir, overrides, hydra_node)
    except MissingConfigException as exc:
        from ideas.algorithm_configs import BASE

        group, _, option = (exc.missing_cfg_file or "").partition("/")
        available = [o for o in exc.options or [] if o != BASE]  # the base of other plugins' configs, not a plugin
        raise ConfigError(
            f"unknown {group} '{option}'; available: {', '.join(available)} (pass {group}=<one of them>)"
        ) from None
    except HydraException as exc:
        raise ConfigError(composition_message(str(exc).splitlines()[0], overrides, config_dir)) from None


def plain(config: Any) -> dict[str, Any]:
    """A composed config as a plain dict, interpolations resolved, without Hydra's node (whose run-time keys are
    set only when its job starts).

    Raises:
        ConfigError: an interpolation that cannot be resolved.
    """
    from omegaconf import OmegaConf, open_dict, read_write
    from omegaconf.errors import OmegaConfBaseException

    config = copy.deepcopy(config)
    with read_write(config), open_dict(config):
        config.pop("hydra", None)
    try:
        return OmegaConf.to_container(config, resolve=True)
    except OmegaConfBaseException as exc:
        raise ConfigError(f"{str(exc).splitlines()[0]}; check the interpolations of the overrides") from None


def compose_config(config_dir: Path, overrides: list[str], hydra_node: bool = False) -> Any:
    """Hydra's composition of ``config_dir``'s ``config.yaml`` with ``overrides``: an OmegaConf ``DictConfig``,
    with Hydra's own node if ``hydra_node``.

    Raises:
        HydraException: an override Hydra refuses.
    """
    from hydra import compose

    with hydra_initialized(config_dir):
        return compose("config", overrides=overrides, return_hydra_config=hydra_node)


def hydra_initialized(config_dir: Path) -> Any:
    """A context in which Hydra reads ``config_dir`` and names its job ``train``, as ``@hydra.main`` names it after
    the script (its log is ``<run dir>/train.log``): where a config is composed and where its job runs."""
    from hydra import initialize_config_dir

    return initialize_config_dir(config_dir=str(config_dir.resolve()), job_name=JOB_NAME, version_base=None)


def composition_message(first: str, overrides: list[str], config_dir: Path) -> str:
    """One line for Hydra's refusal ``first`` of an override: ``+key`` for a key already set, a resumed run's
    locked keys, a key of another group option (``algorithm.lam`` is a key of ``algorithm=variance_sac``), or an
    unknown key."""
    present = re.search(r"An item is already at '([^']+)'", first)
    if present:
        key = present.group(1)
        return (
            f"+{key}: the key is already set (by the env's or the algorithm's config); "
            f"give it without the leading +: {key}=<value>"
        )
    match = re.search(r"override '([^']+)'", first)
    key = match.group(1) if match else None
    if key and any(o.startswith("resume=") for o in overrides):
        from ideas.resume import CHANGEABLE

        changeable = ", ".join(k for k in CHANGEABLE if k != "resume")
        return (
            f"resume: {key} may not be given: a resumed run keeps its own algorithm and env settings "
            f"(it may change only {changeable}); drop that override"
        )
    owners = option_owners(key, overrides, config_dir) if key else []
    if owners:
        group = key.split(".", 1)[0]
        choices = " or ".join(f"{group}={o}" for o in owners)
        return f"{key} is a key of {choices}, not of the {group} chosen; add {group}={owners[0]} (or drop {key})"
    return f"{first} Unknown key or bad override syntax; `--help` lists the keys."


def option_owners(key: str, overrides: list[str], config_dir: Path) -> list[str]:
    """The options of ``key``'s config group (``algorithm``, ``env``) whose config declares ``key``."""
    from hydra.errors import HydraException
    from omegaconf import OmegaConf

    group, _, rest = key.lstrip("+~").partition(".")
    options = group_options(config_dir, group)
    if not rest or not options:
        return []
    selections = [o for o in overrides if "." not in o.split("=", 1)[0] and not o.startswith(f"{group}=")]
    owners = []
    for option in options:
        try:
            config = compose_config(config_dir, [*selections, f"{group}={option}"])
        except HydraException:
            continue
        *parents, last = key.lstrip("+~").split(".")
        node = OmegaConf.select(config, ".".join(parents), default=None)
        if node is not None and last in node:
            owners.append(option)
    return owners


def config_groups(config_dir: Path) -> list[str]:
    """The config groups a run chooses options of: the config folder's (Hydra's own aside) and ``algorithm``."""
    from ideas.algorithm_configs import GROUP

    return sorted({p.name for p in config_dir.iterdir() if p.is_dir() and p.name != "hydra"} | {GROUP})


def group_options(config_dir: Path, group: str) -> list[str]:
    """The options a run can choose in config ``group``: its YAML files and, for ``algorithm``, the built-in
    plugins (generated from their declarations, without a file)."""
    from ideas.algorithm_configs import BASE, GROUP, builtin_options

    options = {p.stem for p in (config_dir / group).glob("*.yaml")}
    if group == GROUP:
        options |= set(builtin_options()) - {BASE}
    return sorted(options)
