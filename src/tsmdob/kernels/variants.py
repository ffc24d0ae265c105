"""Compile-time dispatch on a model's kernel type.

A plant model hands the engine a named tuple whose *class* says which variant it is
(``StallPlant``, ``DynamicPlant``, ...). A hook made by :func:`variant_hook` is one
name the engine calls; numba picks the variant's implementation while compiling, so
there is no branch on a flag inside the hot loop and each variant compiles (and
caches) its own engine.

Hooks and their implementations are inlined into the caller at numba's IR level
(``inline="always"``). This matters for speed: numba reference-counts the arrays of a
function that calls anything compiled apart (atomic operations on every call), so the
functions called once per Newton iteration are kept free of such calls.
"""

from __future__ import annotations

from numba.extending import overload


def variant_hook(name: str, signature: str, implementations: dict):
    """A function ``name(<signature>)`` for njit code (``signature``: its argument names,
    comma-separated, the model first) that calls ``implementations[type(model)]`` with
    the same arguments, resolved at compile time.

    ``implementations`` may grow after the hook is made (a new variant registers
    itself), but not after the first compilation that uses it."""
    params = [p.strip() for p in signature.split(",")]
    args = ", ".join(params)
    scope = {}
    # written out with the hook's own argument names: numba's typing and its inliner need
    # the same explicit signature in the stub, the typing function and the implementation
    exec(f"def {name}({args}):\n    raise NotImplementedError('{name} is callable from numba-compiled code only')\n"
         f"def typed({args}):\n    return select({params[0]})\n", scope)  # noqa: S102 - names only
    hook = scope[name]
    hook.implementations = implementations

    def select(model):
        impl = implementations.get(getattr(model, "instance_class", None))
        if impl is None:
            return None
        body = {"impl": impl}
        exec(f"def call({args}):\n    return impl({args})\n", body)  # noqa: S102 - names only
        return body["call"]

    scope["select"] = select
    overload(hook, inline="always")(scope["typed"])
    return hook
