"""Linear expressions in the state names, as the vehicle declarations write them (``"x4 - x3"``):
the joint table of :mod:`models.state_map` and the bounds of :meth:`models.Vehicle.linear_bounds`."""

from __future__ import annotations

import ast


def linear_form(expr: str, names: tuple[str, ...]) -> tuple[dict[str, float], float]:
    """The coefficients of ``names`` and the constant of a linear expression such as ``"x4 - x3"``
    or ``"2*x1 - x3/4"`` (numbers, names, ``+ - * /`` and parentheses; a product or quotient
    must have a number on one side).

    Raises:
      ValueError: not such an expression, a name that is not in ``names``, or not linear.
    """

    def form(node: ast.AST) -> tuple[dict[str, float], float]:
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):
            return {}, float(node.value)
        if isinstance(node, ast.Name):
            if node.id not in names:
                raise ValueError(f"{node.id!r} is not a state (states: {', '.join(names)})")
            return {node.id: 1.0}, 0.0
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.UAdd, ast.USub)):
            terms, constant = form(node.operand)
            sign = -1.0 if isinstance(node.op, ast.USub) else 1.0
            return {k: sign * v for k, v in terms.items()}, sign * constant
        if isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Add, ast.Sub)):
            (left, a), (right, b) = form(node.left), form(node.right)
            sign = -1.0 if isinstance(node.op, ast.Sub) else 1.0
            terms = dict(left)
            for k, v in right.items():
                terms[k] = terms.get(k, 0.0) + sign * v
            return terms, a + sign * b
        if isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Mult, ast.Div)):
            (left, a), (right, b) = form(node.left), form(node.right)
            if isinstance(node.op, ast.Div):
                if right:
                    raise ValueError("a division by a state is not linear")
                if b == 0:
                    raise ValueError("a division by zero")
                return {k: v / b for k, v in left.items()}, a / b
            if left and right:
                raise ValueError("a product of states is not linear")
            terms, factor = (left, b) if left else (right, a)
            return {k: v * factor for k, v in terms.items()}, a * b
        raise ValueError("only numbers, states, + - * / and parentheses are allowed")

    try:
        tree = ast.parse(expr, mode="eval")
    except SyntaxError:
        raise ValueError("not an expression") from None
    terms, constant = form(tree.body)
    return {name: terms.get(name, 0.0) for name in names}, constant
