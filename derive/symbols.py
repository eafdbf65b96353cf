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
# Macros of <math.h> (M_PI, FP_NAN, HUGE_VALF, MATH_ERRNO, ...) and <float.h> (DBL_MAX,
# FLT_EVAL_METHOD, ...), and the generated C's own helpers (EOMGEN_ROUND, eomgen_sin, ...;
# a module named eomgen would make its functions and constants look like them).
_C_MACRO_PATTERN = re.compile(r"(M|FP|HUGE|MATH|FLT|DBL|LDBL|EOMGEN)_\w*\Z|eomgen_\w*\Z|(?i:eomgen)\Z")
# Names the generated numpy, JAX, CasADi and C code uses itself; the keywords of C (C99 to C23, and
# GNU's asm and typeof) and Python; the functions and macros of <math.h> (C99, C23 and
# glibc's GNU and POSIX extensions) and <stddef.h>, which a variable of the generated C
# would shadow or a macro would replace.
_RESERVED_NAMES = frozenset("""
pi sqrt sin cos numpy np math params q qd qdd tau out shape name n param_names
jax casadi warnings abs ArrayLike
auto break case char const continue default do double else enum extern float for
goto if inline int long register restrict return short signed sizeof static struct
switch typedef union unsigned void volatile while bool true false NULL size_t
alignas alignof constexpr nullptr static_assert thread_local typeof typeof_unqual
asm typeof complex imaginary noreturn
fabs NAN INFINITY nan inf infinity
acos asin atan atan2 cos sin tan acosh asinh atanh cosh sinh tanh exp exp2 expm1 frexp
ilogb ldexp log log10 log1p log2 logb modf scalbn scalbln cbrt hypot pow erf erfc
lgamma tgamma ceil floor nearbyint rint lrint llrint round lround llround trunc fmod
remainder remquo copysign nextafter nexttoward fdim fmax fmin fma fpclassify isfinite
isinf isnan isnormal signbit isgreater isgreaterequal isless islessequal islessgreater
isunordered float_t double_t math_errhandling errno ptrdiff_t wchar_t offsetof
max_align_t DECIMAL_DIG j0 j1 jn y0 y1 yn gamma signgam drem finite significand
MAXFLOAT iszero issubnormal issignaling iscanonical SNAN SNANF SNANL NANF NANL INFINITYF
exp10 pow10 sincos lgamma_r gamma_r scalb isinff isnanf finitef roundeven fromfp ufromfp
fmaximum fminimum fmaxmag fminmag nextup nextdown totalorder totalordermag canonicalize
getpayload setpayload setpayloadsig llogb fadd fsub fmul fdiv ffma fsqrt daddl dsubl
""".split()) | frozenset(keyword.kwlist) | frozenset(keyword.softkwlist)
# The macros that gcc and clang predefine without an underscore in their default (GNU)
# dialects, on the platforms they run on: `linux` would be `1` in the generated C.
C_PLATFORM_MACROS = frozenset("""
linux unix i386 i486 i586 i686 sun sparc mips vax m68k mc68000 mc68010 mc68020 hppa hp9000s800
hp9000s700 hp9000s300 pdp11 ultrix bsd4_2 bsd4_3 sgi host_mips MIPSEB MIPSEL ns32000
sequent pyr u3b2 tahoe interdata gcos ibm370 powerpc PPC i860 mc88000 m88k
""".split())


def is_reserved(name: str) -> bool:
    """True when `name` may not be used as a table parameter symbol."""
    return (name in _RESERVED_NAMES or name in C_PLATFORM_MACROS
            or bool(_RESERVED_PATTERN.match(name))
            or bool(_C_MACRO_PATTERN.match(name)))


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
