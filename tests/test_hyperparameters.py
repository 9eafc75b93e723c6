"""Typed hyperparameter declarations: parsing, types, ranges, choices, nesting."""

import typing
from dataclasses import dataclass, field

import pytest

from ideas.hyperparameters import ConfigError, flatten, hyper, parse


@dataclass(frozen=True)
class Inner:
    rate: float = hyper(0.5, "a rate", low=0.0, high=1.0, low_open=True)


@dataclass(frozen=True)
class Example:
    count: int = hyper(3, "a count", low=1)
    mode: str = hyper("a", "a mode", choices=("a", "b"))
    sizes: tuple[int, ...] = hyper((8, 8), "layer sizes", low=1)
    limit: float | None = hyper(None, "optional limit", low=0.0)
    flag: bool = hyper(True, "a flag")
    inner: Inner = field(default_factory=Inner)


def test_defaults_and_values_are_typed():
    cfg = parse(Example, {"count": 5, "sizes": [4, 2], "limit": 2, "inner": {"rate": 1}}, "x")
    assert cfg == Example(count=5, sizes=(4, 2), limit=2.0, inner=Inner(rate=1.0))
    assert isinstance(cfg.limit, float) and isinstance(cfg.inner.rate, float)
    assert parse(Example, {}, "x") == Example()


@pytest.mark.parametrize(
    ("values", "expected"),
    [
        ({"count": 0}, "x.count=0 is out of range: expected an integer in [1, inf)"),
        ({"count": 1.5}, "x.count=1.5 has the wrong type: expected an integer"),
        ({"count": True}, "x.count=True has the wrong type"),
        ({"mode": "c"}, "x.mode=c is not allowed: expected one of a | b"),
        ({"sizes": [4, 0]}, "x.sizes=[4,0] is out of range"),
        ({"sizes": "4"}, "x.sizes=4 has the wrong type: expected a list of integers"),
        ({"limit": -1.0}, "x.limit=-1.0 is out of range: expected a float or null in [0, inf)"),
        ({"flag": "yes"}, "x.flag=yes has the wrong type: expected a boolean (true|false)"),
        ({"inner": {"rate": 0.0}}, "x.inner.rate=0.0 is out of range: expected a float in (0, 1]"),
        ({"inner": {"rate": float("nan")}}, "x.inner.rate=nan is out of range"),
        ({"nope": 1}, "unknown key 'x.nope'; known keys: count, flag, inner, limit, mode, sizes"),
        ({"inner": 3}, "x.inner must be a group of keys"),
    ],
)
def test_bad_values_name_the_key_and_the_allowed_values(values, expected):
    with pytest.raises(ConfigError) as info:
        parse(Example, values, "x")
    message = str(info.value)
    assert message.startswith(expected)
    assert "\n" not in message


def test_flatten_uses_dotted_command_line_keys():
    flat = flatten(Example(), "algorithm")
    assert flat["algorithm.count"] == 3
    assert flat["algorithm.inner.rate"] == 0.5
    assert flatten(Inner()) == {"rate": 0.5}


def declared_numbers():
    """(class, field) of every numeric setting a run can be given: run settings, every plugin, every env."""
    import dataclasses

    from ideas import algorithms
    from ideas.envs.registry import ENVS
    from ideas.settings import RunSettings

    classes = [RunSettings, *(algorithms.load(n).Hyperparameters for n in algorithms.registered())]
    classes += [e.Parameters for e in ENVS.values()]
    found, seen = [], set()
    while classes:
        cls = classes.pop()
        for declared in dataclasses.fields(cls):
            tp = typing.get_type_hints(cls)[declared.name]
            if dataclasses.is_dataclass(tp):
                classes.append(tp)
            elif (cls, declared.name) not in seen and ({int, float} & {tp, *typing.get_args(tp)}):
                seen.add((cls, declared.name))
                found.append((cls, declared, tp))
    return found


def test_the_allowed_text_and_the_check_agree_for_every_numeric_setting():
    """What ``--help`` and the messages say is allowed is what the check allows: a closed bound is accepted,
    an open one refused, and inf is never shown as allowed (it is refused everywhere)."""
    from ideas.hyperparameters import _check, allowed_text

    def given(tp, x):
        return (x,) if typing.get_origin(tp) is tuple else x

    for cls, declared, tp in declared_numbers():
        text = allowed_text(declared, tp)
        assert "inf]" not in text and "[-inf" not in text, (cls.__name__, declared.name, text)
        meta = declared.metadata
        for bound, is_open in ((meta["low"], meta["low_open"]), (meta["high"], meta["high_open"])):
            if bound is None:
                continue
            if is_open:
                with pytest.raises(ConfigError):
                    _check(declared, tp, given(tp, bound), declared.name)
            else:
                _check(declared, tp, given(tp, bound), declared.name)
        with pytest.raises(ConfigError):
            _check(declared, tp, given(tp, float("inf")), declared.name)
