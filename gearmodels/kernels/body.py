"""Marking of the kernel bodies that :func:`gearmodels.kernels.model_kernels` compiles per model."""

from __future__ import annotations

#: numba options of every compiled kernel: ``fastmath={"contract"}`` only fuses multiply-adds
#: (results differ from unfused arithmetic in the last bits) and keeps NaN and infinity semantics,
#: on which the divergence test relies
KERNEL_OPTIONS = dict(cache=True, nogil=True, error_model="numpy", fastmath={"contract"})


#: numba options of the one-trajectory functions (no lanes to vectorise; IEEE arithmetic)
ORBIT_OPTIONS = dict(cache=True, nogil=True)


def kernel_body(inline: bool = False, lanes: bool = True, **options):
    """Mark a function as a kernel body: left plain here, compiled per model with the lane kernels'
    options (``lanes=False``: the one-trajectory options) updated by ``options`` (``inline``:
    inlined into its caller, as the per-tile bodies are)."""
    def mark(func):
        func.kernel_options = {**(KERNEL_OPTIONS if lanes else ORBIT_OPTIONS), **options,
                               **({"inline": "always"} if inline else {})}
        return func
    return mark
