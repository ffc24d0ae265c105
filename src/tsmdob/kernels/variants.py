"""Compile-time dispatch on a model's kernel type.

A plant model hands the engine a named tuple whose *class* says which variant it is
(``StallPlant``, ``DynamicPlant``, ...). A hook made by :func:`variant_hook` is one
name the engine calls; numba picks the variant's implementation while compiling, so
there is no branch on a flag inside the hot loop and each variant compiles (and
caches) its own engine.
"""

from __future__ import annotations

from numba.extending import overload


def variant_hook(name: str, implementations: dict):
    """A function ``name(model, *args)`` for njit code that calls
    ``implementations[type(model)](model, *args)``, resolved at compile time.

    ``implementations`` may grow after the hook is made (a new variant registers
    itself), but not after the first compilation that uses it."""

    def hook(model, *args):
        raise NotImplementedError(f"{name} is callable from numba-compiled code only")

    hook.__name__ = hook.__qualname__ = name
    hook.implementations = implementations

    @overload(hook)
    def _typed(model, *args):
        impl = implementations.get(getattr(model, "instance_class", None))
        if impl is None:
            return None

        def call(model, *args):
            return impl(model, *args)

        return call

    return hook
