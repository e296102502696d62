"""Numeric literals used inside the physics functions.

The physics functions write their literals through these names instead of bare numbers so that
one source compiles to exact float32 code: for ``precision: float32`` both backends rebind these
names, and every other float constant of a physics module, to float32 values
(:func:`single_precision`; a bare ``0.5`` would promote every float32 expression to float64).
For float64 they are Python floats.
"""

import numpy as np


ZERO = 0.0
ONE = 1.0
TWO = 2.0
THREE = 3.0
FOUR = 4.0
FIVE = 5.0
HALF = 0.5

SEVENTH = 1.0 / 7.0


def single_precision(namespace: dict) -> dict:
    """The float values of ``namespace`` (a module's globals) as float32 scalars, to bind in
    the globals of a float32 copy of its functions."""
    return {name: np.float32(v) for name, v in namespace.items() if type(v) is float}


def typed_literals(precision: str) -> dict:
    """The literal names above in ``precision``, for the per-particle functions' globals."""
    names = {name: v for name, v in globals().items() if type(v) is float}
    return single_precision(names) if precision == "float32" else names
