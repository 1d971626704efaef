"""One declaration per node parameter (ROS-free): name, type, default, allowed range, unit and meaning.

Each Python node declares its private parameters once, as a ``ParamTable`` of ``Param`` beside its core
config; where the core has a config dataclass, the declaration takes the default from that dataclass, so no
default is written twice. From the table follow:

- reading and validation: ``table.read(raw, ConfigError)`` gives every declared key its value (the default
  when absent) or raises the node's error naming the key, the bad value and what is allowed
  (``~slop: got 0, expected a number > 0 (s)``);
- the node's documented yaml in ``config/`` (test/python/test_node_params.py checks that it holds every key
  with its declared default -- or its declared ``shipped`` value -- and a comment, and nothing else);
- the per-node parameter tables of docs/parameters.md (``markdown()``; written by
  ``python3 -m map_tracking.param_docs --write``, checked by the same test).
"""
import math
import numbers
from dataclasses import dataclass
from typing import Any, Callable, Dict, Iterable, Mapping, Optional, Sequence, Tuple, Type


class _Required:
    def __repr__(self) -> str:
        return 'REQUIRED'


REQUIRED = _Required()   # a Param without default: the node stops when it is not set

# kind -> (what the error message says a value must be, how the docs table names the type)
KINDS = {
    'float': ('a number', 'float'),
    'int': ('an integer', 'int'),
    'bool': ('true or false', 'bool'),
    'str': ('a string', 'string'),
    'str_list': ('a list of strings', 'list of strings'),
    'any': ('a value', 'structured'),
}


def _is_number(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def _bound(value) -> str:
    """A range bound: 0 rather than 0.0."""
    return f'{value:g}' if isinstance(value, float) else str(value)


def _fmt(value) -> str:
    """A value as the yaml writes it."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return value if value else '""'
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(_fmt(v) for v in value) + ']'
    if isinstance(value, float) and value.is_integer() and abs(value) >= 1e6:
        return str(int(value))
    return str(value)


@dataclass(frozen=True)
class Param:
    """One private parameter of a node.

    kind: one of KINDS. An int accepts an integral float (384.0) and gives an int; a float is finite and
    given as float. low/high bound numbers (low_open/high_open: strict); choices lists the allowed values;
    nonempty rejects "" and [] ; check is one more test of the (converted) value with `expect` naming what it
    wants. `expect` alone replaces the generated description of what is allowed."""
    name: str
    kind: str
    default: Any = REQUIRED
    doc: str = ''
    unit: str = ''
    low: Optional[float] = None
    high: Optional[float] = None
    low_open: bool = False
    high_open: bool = False
    choices: Tuple[Any, ...] = ()
    nonempty: bool = False
    check: Optional[Callable[[Any], bool]] = None
    expect: str = ''
    # The value the node's documented yaml ships where it deliberately differs from the built-in default (the
    # detector's yaml picks our own weights; without the yaml the node keeps the official configuration).
    shipped: Any = None

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f'{self.name}: unknown kind {self.kind!r}, known: {", ".join(KINDS)}')

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    @property
    def yaml_value(self):
        """What the node's yaml holds: `shipped` where set, else the default."""
        return self.default if self.shipped is None else self.shipped

    def range_text(self) -> str:
        """The allowed values without the type: '> 0', '0 .. 1', 'one of: a, b', '' when any value goes."""
        if self.choices:
            return 'one of: ' + ', '.join(_fmt(c) for c in self.choices)
        lo = None if self.low is None else f"{'>' if self.low_open else '>='} {_bound(self.low)}"
        hi = None if self.high is None else f"{'<' if self.high_open else '<='} {_bound(self.high)}"
        if lo and hi and not self.low_open and not self.high_open:
            return f'{_bound(self.low)} .. {_bound(self.high)}'
        return ' and '.join(t for t in (lo, hi) if t)

    def allowed(self) -> str:
        """What the error message says is allowed."""
        if self.expect:
            return self.expect
        if self.choices:
            return self.range_text()
        text = KINDS[self.kind][0]
        if self.nonempty:
            text = 'a non-empty ' + text[2:] if text.startswith('a ') else text
        rng = self.range_text()
        text = f'{text} {rng}' if rng else text
        return f'{text} ({self.unit})' if self.unit else text

    def validate(self, value, error: Type[Exception] = ValueError):
        """The value, converted (int / float); raises `error` naming the key, the value and what is allowed."""
        given = value
        ok, value = self._convert(value)
        if ok and self.choices:
            ok = value in self.choices
        if ok and self.low is not None:
            ok = value > self.low if self.low_open else value >= self.low
        if ok and self.high is not None:
            ok = value < self.high if self.high_open else value <= self.high
        if ok and self.nonempty:
            ok = len(value) > 0
        if ok and self.check is not None:
            ok = bool(self.check(value))
        if not ok:
            raise error(f'~{self.name}: got {given!r}, expected {self.allowed()}')
        return value

    def _convert(self, value):
        kind = self.kind
        if kind == 'float':
            return (True, float(value)) if _is_number(value) else (False, value)
        if kind == 'int':
            if _is_number(value) and float(value).is_integer():
                return True, int(value)
            return False, value
        if kind == 'bool':
            return isinstance(value, bool), value
        if kind == 'str':
            return isinstance(value, str), value
        if kind == 'str_list':
            ok = isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value)
            return ok, list(value) if ok else value
        return True, value


class ParamTable:
    """The private parameters of one node, in the order of its yaml."""

    def __init__(self, node: str, yaml: str, params: Iterable[Param]):
        self.node, self.yaml = node, yaml   # yaml: the node's documented file, relative to the package
        self.params: Tuple[Param, ...] = tuple(params)
        self._by_name: Dict[str, Param] = {p.name: p for p in self.params}
        if len(self._by_name) != len(self.params):
            raise ValueError(f'{node}: a parameter is declared twice')

    def __iter__(self):
        return iter(self.params)

    def __contains__(self, name) -> bool:
        return name in self._by_name

    def __getitem__(self, name: str) -> Param:
        return self._by_name[name]

    @property
    def names(self) -> Tuple[str, ...]:
        return tuple(p.name for p in self.params)

    def defaults(self) -> Dict[str, Any]:
        """name -> default of every parameter that has one."""
        return {p.name: p.default for p in self.params if not p.required}

    def unknown(self, raw: Mapping) -> list:
        return sorted(k for k in raw if k not in self._by_name)

    def read(self, raw: Mapping, error: Type[Exception] = ValueError, only: Optional[Sequence[str]] = None
             ) -> Dict[str, Any]:
        """Every declared parameter (or those of `only`): its validated value from `raw` (a dict of the
        private parameters, keys without '~'), the default when absent. Keys not declared are ignored here
        (see unknown())."""
        values = {}
        for p in self.params if only is None else (self._by_name[n] for n in only):
            if p.name in raw:
                values[p.name] = p.validate(raw[p.name], error)
            elif p.required:
                raise error(f'~{p.name}: not set, expected {p.allowed()}')
            else:
                values[p.name] = p.default
        return values

    def markdown(self) -> str:
        """The docs table: one row per parameter."""
        rows = ['| parameter | type | default | allowed | unit | meaning |', '|---|---|---|---|---|---|']
        for p in self.params:
            default = 'required' if p.required else f'`{_fmt(p.default)}`'
            if p.shipped is not None:
                default += f' (the yaml: `{_fmt(p.shipped)}`)'
            allowed = (p.expect if p.expect and not p.choices else p.range_text()) or '–'
            cells = (f'`{p.name}`', KINDS[p.kind][1], default, allowed, p.unit or '–', p.doc)
            rows.append('| ' + ' | '.join(c.replace('|', '\\|') for c in cells) + ' |')
        return '\n'.join(rows)


def plain(value):
    """A value with tuples as lists (how yaml gives them), for comparing defaults with a yaml file."""
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value
