"""``--help`` of the training command: the config groups and every key of the configuration chosen, with its
value, its type and range and its help, as the settings, the plugin and the env declare them."""

from __future__ import annotations

from pathlib import Path

from ideas.command_line import group_options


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
        for declared in dataclasses.fields(instance):
            value, key = getattr(instance, declared.name), dotted(prefix, declared.name)
            if dataclasses.is_dataclass(value):
                lines += rows(value, key)
            else:
                allowed = allowed_text(declared, hints[declared.name])
                lines.append(f"  {key}={yaml_text(value)}  ({allowed}) {declared.metadata['help']}")
        return lines

    groups = {g: group_options(config_dir, g) for g in ("algorithm", "env")}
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
            *rows(spec.hierarchy, "hierarchy"),
            "  +hierarchy.algorithm.level<i>.<key>=<value>  one level's algorithm key (level0: the bottom; no + for "
            "a key the env's config brings); algorithm.* applies to every level otherwise",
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
