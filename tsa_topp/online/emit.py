"""C99 from a CasADi ``SX`` function, in ``float`` or ``double``, with no library call but the square root.

The exported C's arithmetic (the model at a sample of a plan, :mod:`.export`) is written once, in
Python (:func:`tsa_topp.model.motor_state` on CasADi symbols), and this module turns the function's
instruction list into straight-line C: one ``const`` local per operation, every literal typed
(``2.0f`` in float: no double promotion), ``sqrtf``/``sqrt`` by the scalar type. CasADi's own code
generator writes double literals, ``sqrt`` and helper functions without prototypes, which a float
build cannot take (double-precision symbols, ``-Wdouble-promotion``, ``-Wmissing-prototypes``).

Divisions cost 14 cycles on a Cortex-M7 (VDIV.F32) against 1 for a multiply, so the emitter
rewrites them, exactly in real arithmetic (the rounding differs by a few ulps):

- ``x / c`` with a constant c becomes ``x * (1/c)``;
- ``x / y`` becomes ``x * recip(y)``, where recip of a product, a quotient, a square or a negation
  is built from the recips of its operands (1/(a b) = (1/a)(1/b), 1/(a/b) = b (1/a), 1/a² = (1/a)²);
- the remaining denominators ("leaves": sums, square roots, inputs) share one division:
  1/(l₁ l₂ … l_k), then 1/l_i = that times the other leaves (a leaf that itself needs a reciprocal
  gets a division of its own).

The function is built as an expression graph and written in dependency order from its outputs, so
an operation no output needs is not written. Only the operations :func:`tsa_topp.model.motor_state`
uses are supported; any other raises :class:`~tsa_topp.errors.InvalidParameterError` naming it.
"""
from __future__ import annotations

import math

from ..errors import InvalidParameterError

__all__ = ["emit_c_function", "c_literal"]


def c_literal(x: float, real: str) -> str:
    """A C literal of ``x`` in the scalar type ``real`` ("float" gets the ``f`` suffix)."""
    if not math.isfinite(x):
        raise InvalidParameterError(f"constant {x!r} is not finite: no C literal")
    text = repr(float(x))
    if "e" not in text and "." not in text:
        text += ".0"
    return text + ("f" if real == "float" else "")


class _Graph:
    """Hash-consed nodes: ("c", value), ("in", i), (op, a, b) for + - *, ("neg"|"sqrt", a),
    ("inv", a) a true division 1/a, ("rl", a) the reciprocal of leaf a (resolved before writing)."""

    def __init__(self):
        self.nodes: list[tuple] = []
        self.index: dict[tuple, int] = {}
        self.quotient: dict[int, tuple[int, int]] = {}  # node -> (numerator, denominator) it came from

    def node(self, key: tuple):
        if key[0] != "c":
            folded = self._fold(key)
            if folded is not None:
                return folded
        if key not in self.index:
            self.index[key] = len(self.nodes)
            self.nodes.append(key)
        return self.index[key]

    def const(self, i: int):
        key = self.nodes[i]
        return key[1] if key[0] == "c" else None

    def _scaled(self, x: int) -> tuple[float, int] | None:
        """(c, y) where node x is the product c·y of a constant and another node."""
        key = self.nodes[x]
        if key[0] == "*":
            if self.const(key[1]) is not None:
                return self.const(key[1]), key[2]
            if self.const(key[2]) is not None:
                return self.const(key[2]), key[1]
        return None

    def _fold(self, key: tuple):
        op = key[0]
        if op in ("+", "-", "*"):
            a, b = self.const(key[1]), self.const(key[2])
            if a is not None and b is not None:
                return self.node(("c", {"+": a + b, "-": a - b, "*": a * b}[op]))
        if op == "*":
            x, y = key[1], key[2]
            if x == y and self.nodes[x][0] == "sqrt":  # (√v)² = v
                return self.nodes[x][1]
            for c, other in ((self.const(x), y), (self.const(y), x)):
                # 1·y = y; a gathered constant such as r² (1/r)² is 1 up to its own rounding
                if c is not None and abs(c - 1.0) <= 4.0 * 2.0**-52:
                    return other
            # constants gathered into one factor: c1 (c2 y) = (c1 c2) y, (c1 x)(c2 y) = (c1 c2)(x y)
            cx, cy = self.const(x), self.const(y)
            sx, sy = self._scaled(x), self._scaled(y)
            if cx is not None and sy is not None:
                return self.node(("*", self.node(("c", cx * sy[0])), sy[1]))
            if cy is not None and sx is not None:
                return self.node(("*", self.node(("c", cy * sx[0])), sx[1]))
            if cx is None and cy is None and sx is not None and sy is not None:
                return self.node(("*", self.node(("c", sx[0] * sy[0])), self.node(("*", sx[1], sy[1]))))
            if cx is None and cy is None and sx is not None:
                return self.node(("*", self.node(("c", sx[0])), self.node(("*", sx[1], y))))
            if cx is None and cy is None and sy is not None:
                return self.node(("*", self.node(("c", sy[0])), self.node(("*", x, sy[1]))))
        elif op in ("neg", "sqrt", "inv"):
            a = self.const(key[1])
            if a is not None:
                return self.node(("c", {"neg": -a, "sqrt": math.sqrt(a) if a >= 0 else math.nan,
                                        "inv": 1.0 / a if a else math.nan}[op]))
        return None

    def recip(self, x: int) -> int:
        key = self.nodes[x]
        op = key[0]
        if op == "c":
            return self.node(("c", 1.0 / key[1]))
        if op == "*":
            return self.node(("*", self.recip(key[1]), self.recip(key[2])))
        if op == "neg":
            return self.node(("neg", self.recip(key[1])))
        if op == "rl":
            return key[1]
        if x in self.quotient:  # a quotient a (1/b): its reciprocal is b (1/a)
            num, den = self.quotient[x]
            return self.node(("*", den, self.recip(num)))
        return self.node(("rl", x))

    def depends_on(self, x: int, targets: set[int], memo: dict) -> bool:
        if x in memo:
            return memo[x]
        key = self.nodes[x]
        got = x in targets or (key[0] not in ("c", "in") and any(self.depends_on(a, targets, memo) for a in key[1:]))
        memo[x] = got
        return got


def _build(f, name: str) -> tuple[_Graph, list[int]]:
    import casadi as ca

    g = _Graph()
    work: dict[int, int] = {}
    outs: dict[int, int] = {}
    for k in range(f.n_instructions()):
        op, ins, res = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
        if op == ca.OP_INPUT:
            work[res[0]] = g.node(("in", ins[0]))
            continue
        if op == ca.OP_OUTPUT:
            outs[res[0]] = work[ins[0]]
            continue
        if op == ca.OP_CONST:
            work[res[0]] = g.node(("c", float(f.instruction_constant(k))))
            continue
        a = work[ins[0]]
        b = work[ins[1]] if len(ins) > 1 else None
        if op == ca.OP_ASSIGN:
            r = a
        elif op in (ca.OP_ADD, ca.OP_SUB, ca.OP_MUL):
            r = g.node(({ca.OP_ADD: "+", ca.OP_SUB: "-", ca.OP_MUL: "*"}[op], a, b))
        elif op == ca.OP_DIV:
            # a product with the denominator's reciprocal, remembered as a quotient so that its own
            # reciprocal is b (1/a) rather than a division
            r = g.node(("*", a, g.recip(b)))
            if g.nodes[r][0] != "c":
                g.quotient.setdefault(r, (a, b))
        elif op == ca.OP_INV:  # 1/a: CasADi's form of a constant over a
            r = g.recip(a)
        elif op == ca.OP_NEG:
            r = g.node(("neg", a))
        elif op == ca.OP_SQ or (op == ca.OP_CONSTPOW and g.const(b) == 2.0):
            r = g.node(("*", a, a))
        elif op == ca.OP_TWICE:
            r = g.node(("+", a, a))
        elif op == ca.OP_SQRT:
            r = g.node(("sqrt", a))
        else:
            raise InvalidParameterError(f"{name}: CasADi operation {op} is not supported by the C emitter")
        work[res[0]] = r
    return g, [outs[i] for i in range(f.n_out())]


def emit_c_function(f, name: str, real: str, arg_names: tuple[str, ...], out_names: tuple[str, ...],
                    reciprocals: dict[str, str] | None = None) -> str:
    """The C text of ``static void name(real arg..., real *out...)`` computing CasADi function ``f``.

    Parameters
    ----------
    f : casadi.Function — an ``SX`` function of scalar inputs and outputs
    name : str — the C function's name
    real : str — "float" or "double"
    arg_names, out_names : the C names of the inputs (by value) and outputs (pointers)
    reciprocals : dict, optional — input name -> the name of one more (by-value) parameter, after
        the inputs, that holds its reciprocal: every division by that input becomes a product with
        it (the caller computed it once, e.g. once per sample of a path judged at several durations)
    """
    reciprocals = dict(reciprocals or {})
    if f.n_in() != len(arg_names) or f.n_out() != len(out_names):
        raise InvalidParameterError(f"{name}: {f.n_in()} inputs and {f.n_out()} outputs, not "
                                    f"{len(arg_names)} and {len(out_names)}")
    unknown = sorted(set(reciprocals) - set(arg_names))
    if unknown:
        raise InvalidParameterError(f"{name}: reciprocals of {', '.join(unknown)}, which are not inputs "
                                    f"({', '.join(arg_names)})")
    g, outputs = _build(f, name)
    names_in = list(arg_names) + list(reciprocals.values())
    # the leaves to invert, reachable from the outputs
    leaves: list[int] = []
    seen: set[int] = set()

    def collect(x: int) -> None:
        if x in seen:
            return
        seen.add(x)
        key = g.nodes[x]
        if key[0] == "rl" and key[1] not in leaves:
            leaves.append(key[1])
        if key[0] not in ("c", "in"):
            for a in key[1:]:
                collect(a)

    for o in outputs:
        collect(o)
    value_of: dict[int, int] = {}  # rl node -> the node that computes it
    for k, arg in enumerate(reciprocals):  # the reciprocals the caller passes in
        leaf = g.index.get(("in", arg_names.index(arg)))
        if leaf in leaves:
            leaves.remove(leaf)
            value_of[g.index[("rl", leaf)]] = g.node(("in", len(arg_names) + k))
    rl_nodes = {g.index[("rl", leaf)] for leaf in leaves}
    shared = [leaf for leaf in leaves if not g.depends_on(leaf, rl_nodes, {})]
    if len(shared) > 1:
        prod = shared[0]
        for leaf in shared[1:]:
            prod = g.node(("*", prod, leaf))
        inv = g.node(("inv", prod))
        for leaf in shared:
            r = inv
            for other in shared:
                if other != leaf:
                    r = g.node(("*", r, other))
            value_of[g.index[("rl", leaf)]] = r
    for leaf in leaves:
        value_of.setdefault(g.index[("rl", leaf)], g.node(("inv", leaf)))

    lines: list[str] = []
    names: dict[int, str] = {}
    used: set[int] = set()

    def ref(x: int) -> str:
        key = g.nodes[x]
        if key[0] == "c":
            return c_literal(key[1], real)
        if key[0] == "in":
            used.add(key[1])
            return names_in[key[1]]
        if key[0] == "rl":
            return ref(value_of[x])
        if x in names:
            return names[x]
        args = [ref(a) for a in key[1:]]
        op = key[0]
        if op in ("+", "-", "*"):
            expr = f"{args[0]} {op} {args[1]}"
        elif op == "neg":
            expr = f"-{args[0]}"
        elif op == "sqrt":
            expr = f"{'sqrtf' if real == 'float' else 'sqrt'}({args[0]})"
        elif op == "inv":
            expr = f"{c_literal(1.0, real)} / {args[0]}"
        else:  # pragma: no cover — every node was resolved above
            raise InvalidParameterError(f"{name}: unresolved node {key}")
        names[x] = f"w{len(names)}"
        lines.append(f"    const {real} {names[x]} = {expr};")
        return names[x]

    out_lines = [f"    *{o} = {ref(x)};" for o, x in zip(out_names, outputs)]
    # an input no output needs (the function is constant in it) is named, for -Wunused-parameter
    unused = [f"    (void){a};" for i, a in enumerate(names_in) if i not in used]
    params = ", ".join([f"{real} {a}" for a in names_in] + [f"{real} *{o}" for o in out_names])
    return f"static void {name}({params})\n{{\n" + "\n".join(unused + lines + out_lines) + "\n}\n"
