"""The only place where SymPy symbols are made. All are `real=True`.

Joint i (1-based in names, 0-based in Python) has
  q{i}    position (rad or m), qd{i} velocity, qdd{i} acceleration,
  s{i}, c{i}  the trigonometric atoms sin(q{i}), cos(q{i}) of a revolute joint.
Derivations work with s{i}, c{i} as plain symbols (polynomial arithmetic is far
cheaper than trigonometric); the generated code defines them once per call.
"""

from __future__ import annotations

import keyword
import re
from functools import lru_cache

import sympy as sp

# Names starting or ending with "_" are reserved: intermediates are _R1_00 in Python and
# R1_00_ in C (leading underscores before a capital are reserved in C).
_RESERVED_PATTERN = re.compile(r"(q|qd|qdd|s|c|tau|_t)\d+\Z|_.*|.*_\Z")
# Names the generated numpy and C code uses itself, plus C keywords.
_RESERVED_NAMES = frozenset("""
pi sqrt sin cos numpy np math params q qd qdd tau out shape name n param_names
auto break case char const continue default do double else enum extern float for
goto if inline int long register restrict return short signed sizeof static struct
switch typedef union unsigned void volatile while bool true false NULL size_t
fabs NAN INFINITY nan inf infinity
""".split()) | frozenset(keyword.kwlist) | frozenset(keyword.softkwlist)


def is_reserved(name: str) -> bool:
    """True when `name` may not be used as a table parameter symbol."""
    return name in _RESERVED_NAMES or bool(_RESERVED_PATTERN.match(name))


@lru_cache(maxsize=None)
def param(name: str) -> sp.Symbol:
    """A symbolic table parameter such as `m2` or `L1`."""
    return sp.Symbol(name, real=True)


@lru_cache(maxsize=None)
def joint_symbols(n: int) -> tuple[tuple[sp.Symbol, ...], ...]:
    """(q, qd, qdd): three tuples of n symbols."""
    return tuple(tuple(sp.Symbol(f"{p}{i + 1}", real=True) for i in range(n))
                 for p in ("q", "qd", "qdd"))


@lru_cache(maxsize=None)
def trig_atoms(n: int) -> tuple[tuple[sp.Symbol, ...], tuple[sp.Symbol, ...]]:
    """(s, c): sin and cos atoms of the n joint angles."""
    return (tuple(sp.Symbol(f"s{i + 1}", real=True) for i in range(n)),
            tuple(sp.Symbol(f"c{i + 1}", real=True) for i in range(n)))
