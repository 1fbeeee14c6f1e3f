"""The safe expression language of metrics: text of x and y compiled into a NumPy closure.

A metric given as text (``sqrt_gxx = "1 - y/63.66"``, Eq. `linear_metric`) is
parsed with :mod:`ast` and walked against a whitelist of numbers, the
variables x and y, the constants pi and e, ``+ - * / **``, unary ± and a few
functions (:data:`ALLOWED_NAMES`) into a closure f(x, y) on arrays; anything
else is refused with a :class:`~aseleaf.errors.MetricError`. The text is never
passed to ``eval``.
"""

from __future__ import annotations

import ast
import math
import warnings
from collections.abc import Callable

import numpy as np

from ..errors import MetricError

__all__ = ["ALLOWED_NAMES", "Scalar", "compile_expression", "variables_of"]

_FUNCTIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "exp": np.exp,
    "log": np.log,
    "sqrt": np.sqrt,
    "sin": np.sin,
    "cos": np.cos,
    "tan": np.tan,
    "tanh": np.tanh,
    "cosh": np.cosh,
    "sinh": np.sinh,
    "abs": np.abs,
}
_CONSTANTS = {"pi": math.pi, "e": math.e}
_VARIABLES = ("x", "y")
ALLOWED_NAMES = tuple(sorted(_VARIABLES + tuple(_CONSTANTS) + tuple(_FUNCTIONS)))
_BINARY = {
    ast.Add: np.add,
    ast.Sub: np.subtract,
    ast.Mult: np.multiply,
    ast.Div: np.divide,
    ast.Pow: np.power,
}
_MAX_CHARS = 2000
_MAX_NODES = 400

Scalar = Callable[[np.ndarray, np.ndarray], np.ndarray]


def compile_expression(text: str) -> Scalar:
    """Compile an arithmetic expression of x and y into f(x, y) on arrays.

    Allowed: numbers, ``x``, ``y``, ``pi``, ``e``, ``+ - * / **``, unary ±,
    parentheses and the functions exp, log, sqrt, sin, cos, tan, tanh, cosh,
    sinh, abs. Anything else (attributes, subscripts, other names, keyword
    arguments, ...) is refused with a :class:`MetricError`; the text is
    never passed to ``eval``.

    Parameters
    ----------
    text : str
        The expression, at most 2000 characters and 400 syntax nodes (for
        instance ``"1 - y/63.66"``, Eq. `linear_metric`).

    Returns
    -------
    Scalar
        f(x, y): NumPy arrays (material coordinates, units of a) broadcast
        together to a float array of their shape.

    Raises
    ------
    aseleaf.errors.MetricError
        If ``text`` is not a string, too long, does not parse, or uses anything
        not allowed (``^`` is refused with a hint to write ``**``).

    Examples
    --------
    >>> import numpy as np
    >>> f = compile_expression("1 + x*y")
    >>> f(np.array([1.0, 2.0]), np.array([3.0, 3.0]))
    array([4., 7.])
    >>> compile_expression("y^2")
    Traceback (most recent call last):
    ...
    aseleaf.errors.MetricError: '^' is not a power in 'y^2': use ** for powers (y**2, not y^2)
    """
    if not isinstance(text, str):
        raise MetricError(f"an expression must be a string, got {type(text).__name__}")
    if len(text) > _MAX_CHARS:
        raise MetricError(f"expression is {len(text)} characters long; at most {_MAX_CHARS}")
    try:
        with warnings.catch_warnings():  # "1if y else 2": Python's SyntaxWarning is ours to say
            warnings.simplefilter("ignore", SyntaxWarning)
            tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise MetricError(f"cannot parse expression {text!r}: {exc.msg}") from None
    n_nodes = sum(1 for _ in ast.walk(tree))
    if n_nodes > _MAX_NODES:
        raise MetricError(f"expression has {n_nodes} parts; at most {_MAX_NODES}")
    return _compile_node(tree.body, text)


def _compile_node(node: ast.AST, text: str) -> Scalar:
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, int | float):
            raise MetricError(f"in {text!r}: only numbers are allowed as constants, "
                              f"got {node.value!r}")
        value = float(node.value)
        return lambda x, y: np.full(np.broadcast(x, y).shape, value)
    if isinstance(node, ast.Name):
        if node.id == "x":
            return lambda x, y: np.broadcast_to(np.asarray(x, float), np.broadcast(x, y).shape)
        if node.id == "y":
            return lambda x, y: np.broadcast_to(np.asarray(y, float), np.broadcast(x, y).shape)
        if node.id in _CONSTANTS:
            value = _CONSTANTS[node.id]
            return lambda x, y: np.full(np.broadcast(x, y).shape, value)
        raise MetricError(f"unknown name {node.id!r} in {text!r}; allowed names are "
                          f"{', '.join(ALLOWED_NAMES)}")
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        op = _BINARY[type(node.op)]
        left, right = _compile_node(node.left, text), _compile_node(node.right, text)
        return lambda x, y: op(left(x, y), right(x, y))
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        operand = _compile_node(node.operand, text)
        if isinstance(node.op, ast.USub):
            return lambda x, y: np.negative(operand(x, y))
        return operand
    if isinstance(node, ast.Call):
        name = node.func.id if isinstance(node.func, ast.Name) else None
        if name not in _FUNCTIONS:
            shown = name if name is not None else ast.unparse(node.func)
            raise MetricError(f"unknown function {shown!r} in {text!r}; allowed functions are "
                              f"{', '.join(sorted(_FUNCTIONS))}")
        if node.keywords or len(node.args) != 1:
            raise MetricError(f"{name}() takes exactly one argument in {text!r}")
        func, arg = _FUNCTIONS[name], _compile_node(node.args[0], text)
        return lambda x, y: func(arg(x, y))
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.BitXor):
        raise MetricError(f"'^' is not a power in {text!r}: use ** for powers (y**2, not y^2)")
    raise MetricError(f"{type(node).__name__} is not allowed in a metric expression "
                      f"({text!r}); use numbers, {', '.join(ALLOWED_NAMES)}, + - * / ** "
                      "and parentheses")


def variables_of(text: str) -> set[str]:
    """The variables (x, y) an expression that compiles uses.

    Parameters
    ----------
    text : str
        An expression :func:`compile_expression` accepts (it is parsed again
        here, not checked).

    Returns
    -------
    set of str
        A subset of {"x", "y"}.

    Examples
    --------
    >>> variables_of("sqrt(1 + y**2)"), variables_of("2")
    ({'y'}, set())
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntaxWarning)
        tree = ast.parse(text.strip(), mode="eval")
    return {n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and n.id in _VARIABLES}
