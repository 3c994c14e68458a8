"""Fixed-step ODE integrators over plain float lists.

The plant state is a short list of floats; plain Python arithmetic on it is
~20x cheaper than numpy for vectors this small, so both schemes work on lists.
``f(t, x)`` returns dx/dt as a list of the same length.

Each scheme also comes fused with a derivative (``fuse``), for the plant's hot path: the
rigid body's rates are inlined into every stage and the step runs on local floats, about
twice as fast. A fused step does the generic step's arithmetic in the same order, so it
gives the same bits (tests/sitl_plant/test_integrators.py holds them equal).
"""
from __future__ import annotations

import ast
import functools
import inspect
import linecache
import re
import textwrap
from dataclasses import dataclass
from typing import Callable, Sequence

Derivative = Callable[[float, Sequence[float]], Sequence[float]]


def rk4_step(f: Derivative, t: float, x: Sequence[float], h: float) -> list[float]:
    """Classical 4th-order Runge-Kutta step."""
    h2 = 0.5 * h
    k1 = f(t, x)
    k2 = f(t + h2, [a + h2 * b for a, b in zip(x, k1)])
    k3 = f(t + h2, [a + h2 * b for a, b in zip(x, k2)])
    k4 = f(t + h, [a + h * b for a, b in zip(x, k3)])
    h6 = h / 6.0
    return [a + h6 * (b1 + 2.0 * (b2 + b3) + b4)
            for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]


def butcher_step(f: Derivative, t: float, x: Sequence[float], h: float) -> list[float]:
    """Butcher's 5th-order Runge-Kutta step (Velosa 2011, eq. 6.15).

    x_{k+1} = x_k + (7k1 + 32k3 + 12k4 + 32k5 + 7k6)/90 with k_i = h f(...).
    The seed writes f(x, u) for an autonomous system; the stage times below are
    the standard ones of the same tableau so time-varying inputs work too.
    """
    k1 = [h * d for d in f(t, x)]
    k2 = [h * d for d in f(t + h / 4, [a + b / 4 for a, b in zip(x, k1)])]
    k3 = [h * d for d in f(t + h / 4, [a + b1 / 8 + b2 / 8 for a, b1, b2 in zip(x, k1, k2)])]
    k4 = [h * d for d in f(t + h / 2, [a - b2 / 2 + b3 for a, b2, b3 in zip(x, k2, k3)])]
    k5 = [h * d for d in f(t + 3 * h / 4,
                           [a + 3 * b1 / 16 + 9 * b4 / 16 for a, b1, b4 in zip(x, k1, k4)])]
    k6 = [h * d for d in f(t + h, [a + (-3 * b1 + 2 * b2 + 12 * b3 - 12 * b4 + 8 * b5) / 7
                                   for a, b1, b2, b3, b4, b5 in zip(x, k1, k2, k3, k4, k5)])]
    return [a + (7 * b1 + 32 * b3 + 12 * b4 + 32 * b5 + 7 * b6) / 90
            for a, b1, b3, b4, b5, b6 in zip(x, k1, k3, k4, k5, k6)]


@dataclass(frozen=True)
class Scheme:
    """An explicit Runge-Kutta step written per state variable, the form ``fuse`` inlines.

    ``stages[j]`` is the point stage j+1 evaluates f at, ``out`` the step's result; in both,
    ``{x}`` is the variable and ``{k1}``.. the earlier stages' values for it, where
    k_i = f(...) or, with ``k_is_h_f``, h f(...) (Butcher's eq. 6.15 form). Each template is
    the expression of the list-based step above, character for character, so the bits agree.
    """
    setup: str
    stages: tuple[str, ...]
    out: str
    k_is_h_f: bool = False


SCHEMES = {
    "rk4": Scheme("h2 = 0.5 * h\nh6 = h / 6.0",
                  ("{x}", "{x} + h2 * {k1}", "{x} + h2 * {k2}", "{x} + h * {k3}"),
                  "{x} + h6 * ({k1} + 2.0 * ({k2} + {k3}) + {k4})"),
    "butcher": Scheme("", ("{x}", "{x} + {k1} / 4", "{x} + {k1} / 8 + {k2} / 8", "{x} - {k2} / 2 + {k3}",
                           "{x} + 3 * {k1} / 16 + 9 * {k4} / 16",
                           "{x} + (-3 * {k1} + 2 * {k2} + 12 * {k3} - 12 * {k4} + 8 * {k5}) / 7"),
                      "{x} + (7 * {k1} + 32 * {k3} + 12 * {k4} + 32 * {k5} + 7 * {k6}) / 90", k_is_h_f=True),
}


FusedStep = Callable[[Sequence[float], float, tuple], list[float]]


@functools.lru_cache(maxsize=None)
def fuse(name: str, rates: Callable[..., tuple], n_fixed: int) -> FusedStep:
    """Integrator ``name`` fused with ``rates``: ``step(x, h, held) -> x_next``.

    ``rates(*x[n_fixed:], *held)`` is dx/dt of the whole state (a tuple), so the first
    ``n_fixed`` states (position, for the rigid body) and time do not feed back, and ``held``
    (the inputs, constant over the step) are its last arguments. ``rates`` must be one
    ``return (...)`` of a tuple after plain assignments. Its body is inlined into every stage,
    as straight-line code on local floats: no calls, no lists, no closures, the same arithmetic
    in the same order as ``INTEGRATORS[name](lambda t, x: rates(*x[n_fixed:], *held), t, x, h)``.
    The generated source is kept as ``step.source``; its names: ``_x<i>`` the state, ``_y<i>``
    a stage's point, ``_k<j>_<i>`` stage j's k for state i, ``_v_<name>`` a local of ``rates``.
    """
    scheme = SCHEMES[name]
    fn = ast.parse(textwrap.dedent(inspect.getsource(rates))).body[0]
    params = [a.arg for a in fn.args.args]
    *assigns, ret = [st for st in fn.body if not (isinstance(st, ast.Expr)       # docstring
                                                  and isinstance(st.value, ast.Constant))]
    if not (isinstance(ret, ast.Return) and isinstance(ret.value, ast.Tuple)
            and all(isinstance(a, ast.Assign) for a in assigns)):
        raise ValueError(f"{rates.__name__}: expected plain assignments and one return of a tuple")
    n = len(ret.value.elts)
    states, held = params[:n - n_fixed], params[n - n_fixed:]
    local = {t.id for a in assigns for t in a.targets if isinstance(t, ast.Name)}
    reserved = {"x", "h", "held", *(line.split("=")[0].strip() for line in scheme.setup.splitlines())}
    if any(name.startswith("_") or "__" in name or name in reserved for name in (*params, *local)):
        raise ValueError(f"{rates.__name__}: names starting with '_' or holding '__', and "
                         f"{sorted(reserved)}, are the generated code's")

    # the body as text once, every name marked ``__N_<name>__``; each stage substitutes its own
    class Mark(ast.NodeTransformer):
        def visit_Name(self, node):
            return ast.copy_location(ast.Name(f"__N_{node.id}__", node.ctx), node)
    fn = Mark().visit(fn)
    assign_text = [ast.unparse(a) for a in assigns]
    rate_text = [ast.unparse(elt) for elt in ret.value.elts]
    marked = re.compile(r"__N_(\w+?)__")

    def inline(j: int, at: list[str]) -> list[str]:
        """Stage j: the rates at the points ``at`` (one name per state that feeds back)."""
        rename = {**dict(zip(states, at)), **{name: f"_v_{name}" for name in local}}

        def sub(text: str) -> str:
            return marked.sub(lambda m: rename.get(m[1], m[1]), text)
        lines = [sub(a) for a in assign_text]
        for i, expr in enumerate(rate_text):
            lines.append(f"_k{j}_{i} = h * ({sub(expr)})" if scheme.k_is_h_f else f"_k{j}_{i} = {sub(expr)}")
        return lines

    def per_state(template: str, i: int, n_stages: int) -> str:
        return template.format(x=f"_x{i}", **{f"k{s}": f"_k{s}_{i}" for s in range(1, n_stages + 1)})

    xs = [f"_x{i}" for i in range(n)]
    body = [f"{', '.join(xs)}, = x", f"{', '.join(held)}, = held", *scheme.setup.splitlines()]
    for j, stage in enumerate(scheme.stages, 1):
        if stage == "{x}":
            at = xs[n_fixed:]
        else:
            at = [f"_y{i}" for i in range(n_fixed, n)]
            body += [f"_y{i} = " + per_state(stage, i, j - 1) for i in range(n_fixed, n)]
        body += inline(j, at)
    body.append("return [" + ", ".join(per_state(scheme.out, i, len(scheme.stages)) for i in range(n)) + "]")
    source = "def step(x, h, held):\n" + "".join(f"    {line}\n" for line in body)
    filename = f"<{name} fused with {rates.__module__}.{rates.__qualname__}>"
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
    namespace = dict(rates.__globals__)
    exec(compile(source, filename, "exec"), namespace)
    step = namespace["step"]
    step.source = source
    return step


INTEGRATORS = {"rk4": rk4_step, "butcher": butcher_step}


def get_integrator(name: str):
    try:
        return INTEGRATORS[name]
    except KeyError:
        raise ValueError(f"unknown integrator {name!r}; choose one of {sorted(INTEGRATORS)}") from None
